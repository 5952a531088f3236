"""Start-up: where gravity points, and the IMU biases, from the still stretch at the start.

At rest the accelerometer measures ``f = R^T g_up + b_a``. Its direction gives roll and
pitch (yaw is 0 by the world-frame rule of INTERFACE.md: x along the IMU's x projected
on the horizontal); only the part of ``b_a`` along gravity, ``|f| - g``, is observable,
since a bias across gravity looks exactly like a tilt. The mean gyro is the gyro bias.
Without a still start, roll and pitch come from the mean specific force of the first
half second, the biases from the sensor profile's priors, and the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.config import Config
from slam.stationary import intervals_of, stationary_mask
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
GRAVITY = 9.80665
# A still stretch counts as the start when it begins this close to the first sample.
START_SLACK_S = 1.0
# The detector's windows reach a little into the motion that ends a still stretch: its
# last part (this fraction, at most END_TRIM_S) is left out of the averages.
END_TRIM_FRACTION = 0.25
END_TRIM_S = 0.25
# Without a still start, gravity is averaged over this long.
PRIOR_GRAVITY_WINDOW_S = 0.5


@dataclass(frozen=True)
class StartUp:
    rotation: F64  # (3, 3) world <- IMU at the first sample
    gyro_bias: F64  # (3,) rad/s
    accel_bias: F64  # (3,) m/s^2 (along gravity only)
    gyro_bias_cov: F64  # (3, 3)
    accel_bias_cov: F64  # (3, 3)
    still: tuple[float, float] | None  # the still stretch used, or None: priors

    @property
    def source(self) -> str:
        return "still start" if self.still is not None else "priors"

    def describe(self) -> dict[str, object]:
        return {
            "source": self.source,
            "still_s": list(self.still) if self.still else None,
            "roll_pitch_deg": np.degrees(roll_pitch(self.rotation)).round(4).tolist(),
            "gyro_bias_rad_s": self.gyro_bias.round(6).tolist(),
            "accel_bias_m_s2": self.accel_bias.round(5).tolist(),
        }


def roll_pitch(rotation: F64) -> F64:
    """ZYX roll and pitch (rad) of a world <- body rotation."""
    return np.array([np.arctan2(rotation[2, 1], rotation[2, 2]), -np.arcsin(np.clip(rotation[2, 0], -1, 1))])


def level_rotation(up_in_body: F64) -> F64:
    """World <- body rotation whose z is ``up_in_body`` and whose x is the body's x
    projected on the horizontal (yaw 0)."""
    z = up_in_body / np.linalg.norm(up_in_body)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:  # x straight up or down: take y for the heading
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    return np.vstack([x, np.cross(z, x), z])  # rows: world axes in the body frame


def start_up(imu: ImuSamples, config: Config) -> StartUp:
    s = config.smoother
    profile = config.imu_profile
    mask = stationary_mask(imu, s.stationary_gyro_rad_s, min_duration_s=s.stationary_min_s)
    first = next(iter(intervals_of(imu.t, mask)), None)
    if first is not None and first[0] - imu.t[0] <= START_SLACK_S:
        end = first[1] - min(END_TRIM_S, END_TRIM_FRACTION * (first[1] - first[0]))
        sel = (imu.t >= first[0]) & (imu.t <= end)
        f = imu.accel[sel].mean(axis=0)
        up = f / np.linalg.norm(f)
        duration = max(end - first[0], 1e-3)
        # The mean's noise over the stretch, and the bias's walk since (over a minute).
        gyro_var = profile.gyro_noise_density**2 / duration + profile.gyro_bias_random_walk**2 * 60.0
        accel_along = profile.accel_noise_density**2 / duration + profile.accel_bias_random_walk**2 * 60.0
        across = np.eye(3) - np.outer(up, up)
        return StartUp(
            rotation=level_rotation(up),
            gyro_bias=imu.gyro[sel].mean(axis=0),
            accel_bias=(np.linalg.norm(f) - GRAVITY) * up,
            gyro_bias_cov=gyro_var * np.eye(3),
            accel_bias_cov=accel_along * np.outer(up, up) + profile.accel_bias_initial**2 * across,
            still=first,
        )
    sel = imu.t <= imu.t[0] + PRIOR_GRAVITY_WINDOW_S
    return StartUp(
        rotation=level_rotation(imu.accel[sel].mean(axis=0)),
        gyro_bias=np.zeros(3),
        accel_bias=np.zeros(3),
        gyro_bias_cov=profile.gyro_bias_initial**2 * np.eye(3),
        accel_bias_cov=profile.accel_bias_initial**2 * np.eye(3),
        still=None,
    )
