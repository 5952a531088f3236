"""Online walking holds together: a walk down a stair replayed through the live session
(the standing detector, the robust pivot, the forward gait). Measured (walk_stair_down,
seed 2): position error mean 0.60 m, max 1.7 m, height 0.14 m over 22 s and 11 m of walking; before
the walk was told apart in time and the gait signed, hundreds of metres on walk_steps.
The bounds below are what it holds today with some room, not the goal (a metre)."""

from __future__ import annotations

import numpy as np
import pytest

from slam.config import load_config
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario


@pytest.mark.slow
def test_walking_down_a_stair_online_stays_within_metres_of_the_truth() -> None:
    sim = simulate(load_scenario("walk_stair_down"))
    session = LiveSession(ReplaySource(sim.walk, None), load_config())
    session.run()
    traj = session.result().trajectory
    _, truth = sim.truth.at(traj.t)
    error = np.linalg.norm(traj.position - truth, axis=1)
    assert error.mean() < 1.5, error.mean()
    assert error.max() < 3.0, error.max()
    # the head's height holds: no drift through the floor
    assert np.abs(traj.position[:, 2] - truth[:, 2]).max() < 0.3
    assert session.online_report()["recoveries"] == 0
