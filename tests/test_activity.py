"""Walking told from standing head sweeps (slam.activity) on simulated sweeps and walks
and on a real head's slow walk (the Aria replay)."""

from __future__ import annotations

import numpy as np
import pytest

from slam.activity import (
    MOVING_RESIDUAL_RMS_M_S2,
    moving_mask,
    standing_intervals,
    step_band_rms,
    turning_acceleration,
)
from slam.datasets import find_data_dir
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.walk import ImuSamples

needs_data = pytest.mark.skipif(
    find_data_dir() is None, reason="the real-data folder is absent (HULIDAR_DATA)"
)


def test_fast_pitch_sweeps_are_standing_once_the_turn_about_the_neck_is_out() -> None:
    imu = simulate(load_scenario("sweep_pitch_stair")).walk.imu
    raw = ImuSamples(imu.t, np.zeros_like(imu.gyro), imu.accel)  # no turn taken out
    # the sweeps' own step-band shake is as strong as a slow walk's ...
    assert step_band_rms(raw).max() > 2 * MOVING_RESIDUAL_RMS_M_S2
    # ... and is the turn about the pivot: without it, far below the threshold
    assert step_band_rms(imu).max() < 0.5 * MOVING_RESIDUAL_RMS_M_S2
    assert standing_intervals(imu) == [(imu.t[0], imu.t[-1])]


def test_turning_acceleration_is_the_pivot_model() -> None:
    t = np.linspace(0.0, 2.0, 801)
    w = np.column_stack([np.zeros_like(t), np.zeros_like(t), 2.0 * np.ones_like(t)])  # 2 rad/s yaw
    imu = ImuSamples(t, w, np.zeros((len(t), 3)))
    a = turning_acceleration(imu, np.array([-0.1, 0.0, 0.0]))
    # 10 cm ahead of the pivot, turning steadily: centripetal 0.4 m/s^2 towards it
    np.testing.assert_allclose(a[10:-10], np.tile([-0.4, 0.0, 0.0], (len(t) - 20, 1)), atol=1e-9)


def test_a_walk_is_moving_until_it_slows_to_a_stop() -> None:
    sim = simulate(load_scenario("walk_stair_down"))
    moving = moving_mask(sim.walk.imu)
    speed = np.hypot(sim.velocity[:, 0], sim.velocity[:, 1])
    assert moving[speed > 0.5].all()
    assert not moving[sim.walk.imu.t < 1.0].any()  # the still start


@needs_data
def test_a_real_slow_walk_is_walking() -> None:
    # 0.73 m/s, steps at 1.6 Hz, 0.5-1 m/s^2 in the step band: read as standing before
    imu = simulate(load_scenario("walk_aria")).walk.imu
    moving = moving_mask(imu)
    walking = (imu.t > 2.5) & (imu.t < 11.5)
    assert moving[walking].all()
    assert moving.mean() > 0.7
