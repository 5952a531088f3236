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
from online_replays import replayed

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
    sim, session = replayed("walk_stair_down")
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
    pace holds the position along each. Measured: online 6.0 cm against the batch's
    7.4 cm (0.81x; 8.2 cm, 1.11x, with the turns' velocity held to the head's heading as
    a straight's; 12.5 cm, 1.69x, with the gait at the pace whatever the step band's
    power); 38.5 cm (5.2x) when a turn still moved the pace (the whole window slid 2.7 m
    along the corridor behind) and the pace was learned in the speeding up."""
    sim = simulate(load_scenario("walk_flat_100m"), seed=3)
    write_sim(sim, tmp_path)
    truth = load_truth(tmp_path, sim.walk.t0_ns)
    config = load_config()
    session = LiveSession(ReplaySource(sim.walk, None), config)
    session.run()
    online = evaluate_result(session.result(), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    batch = evaluate_result(smoother.run(sim.walk, config), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    assert online <= 1.0 * batch, (online, batch)
    assert session.online_report()["recoveries"] == 0


@pytest.mark.slow
def test_a_walk_on_after_a_slow_corner_keeps_the_pace_it_had(tmp_path: Path) -> None:
    """walk_flat_100m seed 1: at 48-50 s the wearer slows to 0.3 m/s at a corner, the
    standing detector ends the walking stretch, and the next one starts at the last one's
    pace (1.10 m/s, the true speed) rather than learning one afresh from the IMU's speeding
    up (0.97 m/s there: the head fell 2.3 m behind along the next corridor by 76 s).
    Measured: map 19.5 cm (the batch 11.1 cm), 24.1 cm with a fresh pace per stretch."""
    sim = simulate(load_scenario("walk_flat_100m"), seed=1)
    write_sim(sim, tmp_path)
    truth = load_truth(tmp_path, sim.walk.t0_ns)
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    online = evaluate_result(session.result(), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    assert online < 21.5, online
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


STOP_SCENARIO = """\
description: 14 m down a corridor with only the floor in the beam, then a stop
plan: loop_corridor
seed: 2
config:
  imu_profile: icm20948
  lidar_profile: {sigma: 0.02}
  mounting: {lidar_rpy_deg: [0.0, 25.0, 0.0]}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 1.0
  end_still_s: 2.0
  phases:
    - kind: walk
      waypoints: [[31.0, 1.0], [31.0, 15.0]]
      speed_m_s: 1.1
      pitch_down_deg: 12
"""


@pytest.mark.slow
def test_a_walk_that_ends_in_a_stop_online_slows_with_the_wearer(tmp_path: Path) -> None:
    """The gait expects the speed the step band's power tells, as a share of the pace.
    Measured: the head at most 0.40 m off along the corridor while the wearer slows under
    0.6 m/s; 0.97 m held at the pace (the estimate walks on into the stop, and the window
    slides on with it; sweep_then_walk seed 4: 1.58 m, 0.44 m now)."""
    path = tmp_path / "stop.yaml"
    path.write_text(STOP_SCENARIO)
    sim = simulate(load_scenario(path))
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    traj = session.result().trajectory
    _, truth = sim.truth.at(traj.t)
    speed = np.hypot(*np.gradient(truth[:, :2], traj.t, axis=0).T)
    stopping = (traj.t > traj.t[np.argmax(speed > 1.0)] + 3.0) & (speed < 0.6)
    along = np.abs(traj.position[:, 1] - truth[:, 1])
    assert stopping.sum() > 20 and along[stopping].max() < 0.6, along[stopping].max()
    assert session.online_report()["recoveries"] == 0


@pytest.mark.slow
def test_a_corridor_after_a_stop_at_its_corner_keeps_the_head_near_the_wearer(tmp_path: Path) -> None:
    """sweep_then_walk seed 4: the wearer walks to a door, slows to 0.3 m/s turning into
    the corridor and walks on. In the turn the held speed follows the step band's power,
    and the corridor's gait starts at once (no second left to the IMU after the stop).
    Measured over the corridor's last 3 s before the stop at its end: the head at most
    0.50 m off (1.10 m held at the pace through the turn, the gait 1 s after the stop: the
    pace 1.16 m/s against 1.02). From the door to the corner (36-40.5 s) the head at most
    0.10 m off: held 0.16-0.24 m behind by a pace learned low (0.36 m at main 349a811),
    the rays on the wall the sweep mapped are tied to it once they agree on their offset
    (PlaneMap.agree), and the corridor's far wall, mapped by no sweep, is a plane of its
    own (AHEAD_FIT_S; the agreement alone: 0.44 m, the head run on into the corner's
    stop). The map 1.69 cm (1.91 with those two alone, 2.23 cm at 349a811, 2.93 with the
    agreement alone; the batch 1.47 cm)."""
    sim = simulate(load_scenario("sweep_then_walk"))
    write_sim(sim, tmp_path)
    truth = load_truth(tmp_path, sim.walk.t0_ns)
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    traj = session.result().trajectory
    _, true_position = sim.truth.at(traj.t)
    speed = np.hypot(*np.gradient(true_position[:, :2], traj.t, axis=0).T)
    end = traj.t[len(speed) - 1 - np.argmax(speed[::-1] > 0.9)]
    corridor = (traj.t > end - 3.0) & (traj.t <= end)
    off = np.hypot(*(traj.position[corridor, :2] - true_position[corridor, :2]).T)
    assert corridor.sum() > 20 and off.max() < 0.7, off.max()
    door = (traj.t >= 36.0) & (traj.t < 40.5)
    off = np.hypot(*(traj.position[door, :2] - true_position[door, :2]).T)
    assert off.max() < 0.15, off.max()
    online = evaluate_result(session.result(), truth, sim.walk)[0]["map"]["all"]["mean_cm"]
    assert online < 2.05, online
