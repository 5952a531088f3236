"""Start-up: gravity, biases and the world-frame rule from the still start."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_imu import sweep_imu

from slam.config import load_config
from slam.init import GRAVITY, level_rotation, roll_pitch, start_up
from slam.walk import ImuSamples

CONFIG = load_config()
BIAS = np.radians([0.5, -0.3, 0.4])


def test_still_start_gives_gravity_and_biases() -> None:
    imu, truth = sweep_imu(CONFIG, 6.0, BIAS, seed=3)
    s = start_up(imu, CONFIG)
    assert s.source == "still start" and s.still[0] == pytest.approx(0.0, abs=0.01)
    # The mean of ~0.8 s of gyro at 2.6e-4 rad/s/sqrt(Hz): within 4 sigma of the bias.
    sigma = CONFIG.imu_profile.gyro_noise_density / np.sqrt(0.75)
    np.testing.assert_allclose(s.gyro_bias, BIAS, atol=4 * sigma)
    # Roll and pitch: off by no more than the accelerometer bias across gravity.
    up = truth.rotation[0].T @ np.array([0.0, 0.0, 1.0])
    across = np.linalg.norm(truth.accel_bias - (truth.accel_bias @ up) * up) / GRAVITY
    err = np.abs(roll_pitch(s.rotation) - roll_pitch(truth.rotation[0]))
    assert np.all(err < 1.5 * across + 1e-3)
    # Only the bias along gravity is observable at rest, and it is what start-up reports.
    assert s.accel_bias @ up == pytest.approx(truth.accel_bias @ up, abs=0.01)
    assert np.linalg.norm(s.accel_bias - (s.accel_bias @ up) * up) < 1e-3
    assert s.accel_bias_cov @ up @ up < 1e-4 < np.trace(s.accel_bias_cov)


def test_world_frame_has_yaw_zero_and_z_against_gravity() -> None:
    up_in_body = np.array([0.2, -0.1, 0.97])
    R = level_rotation(up_in_body)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ (up_in_body / np.linalg.norm(up_in_body)), [0, 0, 1], atol=1e-12)
    assert R[1, 0] == pytest.approx(0.0, abs=1e-12)  # the IMU's x has no world-y part
    assert R[0, 0] > 0


def test_without_still_start_priors_are_used_and_said() -> None:
    imu, _ = sweep_imu(CONFIG, 12.0, BIAS, seed=4)
    moving = imu.t >= 3.0
    late = ImuSamples(imu.t[moving] - 3.0, imu.gyro[moving], imu.accel[moving])
    s = start_up(late, CONFIG)
    assert s.source == "priors" and s.still is None
    np.testing.assert_array_equal(s.gyro_bias, np.zeros(3))
    assert np.diag(s.gyro_bias_cov) == pytest.approx([CONFIG.imu_profile.gyro_bias_initial**2] * 3)
    assert s.describe()["source"] == "priors"
