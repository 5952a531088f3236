"""Online walking holds together: a walk down a stair replayed through the live session
(the standing detector, the robust pivot, the forward gait, the head's height over the
floor under the wearer). Measured (walk_stair_down, its own seed): position error mean
0.81 m, max 1.9 m; height error mean 1.3 cm, max 3.5 cm, the head 0.27 m down at the foot
of the 0.30 m stair (seeds 1, 2: height max 6.8 and 1.1 cm). Before the head height over
the floor: max 7.1 cm here, 4.3 and 58 cm on seeds 1, 2 (0.87 m down at the end). The
position bounds are what it holds today with some room, not the goal (a metre)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam import smoother
from slam.config import load_config
from slam.evaluate import evaluate_result, load_truth
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.sim.writer import write_sim


@pytest.mark.slow
def test_walking_down_a_stair_online_stays_within_metres_of_the_truth_and_follows_it_down() -> None:
    sim = simulate(load_scenario("walk_stair_down"))
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    traj = session.result().trajectory
    _, truth = sim.truth.at(traj.t)
    error = np.linalg.norm(traj.position - truth, axis=1)
    assert error.mean() < 1.5, error.mean()
    assert error.max() < 3.0, error.max()
    # the head's height follows the wearer down the stair
    assert np.abs(traj.position[:, 2] - truth[:, 2]).max() < 0.1
    assert traj.position[-1, 2] < truth[0, 2] - 0.2
    assert session.online_report()["recoveries"] == 0


@pytest.mark.slow
def test_a_loop_of_corridors_online_keeps_its_map_near_the_batch_smoothers(tmp_path: Path) -> None:
    """walk_flat_100m seed 3: four corridors with only the floor in the beam, where the
    pace holds the position along each. Measured: online 12.5 cm against the batch's
    7.4 cm (1.69x; 9.1 cm before a tread beside a known floor was held level at once,
    which here holds a false second floor 3.5 cm under the first); 38.5 cm (5.2x) when a
    turn still moved the pace (the whole window slid 2.7 m along the corridor behind) and
    the pace was learned in the speeding up."""
    sim = simulate(load_scenario("walk_flat_100m"), seed=3)
    write_sim(sim, tmp_path)
    truth = load_truth(tmp_path, sim.walk.t0_ns)
    config = load_config()
    session = LiveSession(ReplaySource(sim.walk, None), config)
    session.run()
    online = evaluate_result(session.result(), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    batch = evaluate_result(smoother.run(sim.walk, config), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    assert online <= 2.0 * batch, (online, batch)
    assert session.online_report()["recoveries"] == 0


@pytest.mark.slow
def test_a_step_corridor_online_keeps_each_tread_level_and_its_map_near_the_truth(tmp_path: Path) -> None:
    """walk_steps seed 5 (the bundled seed): treads 1-10 cm up and down every 3 m. A tread
    found beside the floor before it is held level at once: free, the one after the 1.5 cm
    step down tilted 1.6-1.9 deg within half a second, its rays tied the head's along-path
    position to that slope, and the head slid 1 m ahead in 2.5 s; the end wall was then
    placed 1.8 m off. Measured: map 9.4 cm (25.7 cm free; the batch 7.1 cm); with no
    ramp made of the walk's start (slam.online.floor_slope) 10.1 cm, a tread at 0.53 deg."""
    sim = simulate(load_scenario("walk_steps"), seed=5)
    write_sim(sim, tmp_path)
    truth = load_truth(tmp_path, sim.walk.t0_ns)
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    floors = [tr for tr in session.estimator.planes.tracks if tr.level]
    tilt = [np.degrees(np.arccos(min(1.0, abs(tr.model[2])))) for tr in floors[1:] if tr.support > 300]
    assert len(tilt) >= 3 and max(tilt) < 0.6, tilt
    online = evaluate_result(session.result(), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    assert online < 13.0, online
    assert session.online_report()["recoveries"] == 0
