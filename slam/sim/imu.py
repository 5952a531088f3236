"""What the IMU reads, given the true angular velocity and specific force (ImuProfile).

Errors, each from the profile: per-axis scale errors, an initial bias plus a bias
random walk, white noise of the continuous-time density (sigma = ND * sqrt(rate)),
saturation at the range, quantisation to the LSB, and jitter of the stamps (the samples
themselves are taken at the true times).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.config import ImuProfile
from slam.sim.scenario import ImuOptions

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class ImuReadings:
    stamps: F64  # (N,) s, the sample times as stamped
    gyro: F64  # (N, 3)
    accel: F64  # (N, 3)
    gyro_bias: F64  # (N, 3) true bias at each sample
    accel_bias: F64  # (N, 3)
    gyro_scale: F64  # (3,) factor (1 + error)
    accel_scale: F64  # (3,)


def _initial_bias(rng: np.random.Generator, sigma: float, norm: float | None) -> F64:
    """Per-axis N(0, sigma), or a random direction of the given norm."""
    if norm is None:
        return rng.normal(0.0, sigma, 3)
    v = rng.standard_normal(3)
    return v * (norm / np.linalg.norm(v))


def _random_walk(rng: np.random.Generator, start: F64, density: float, dt: float, n: int) -> F64:
    steps = rng.normal(0.0, density * np.sqrt(dt), (n, 3))
    steps[0] = 0.0
    return start + np.cumsum(steps, axis=0)


def read_imu(
    t: F64,
    omega: F64,
    specific_force: F64,
    profile: ImuProfile,
    options: ImuOptions,
    rng: np.random.Generator,
    ideal: bool = False,
) -> ImuReadings:
    n = len(t)
    if ideal:
        zero = np.zeros((n, 3))
        return ImuReadings(
            t.copy(), omega.copy(), specific_force.copy(), zero, zero.copy(), np.ones(3), np.ones(3)
        )
    dt = 1.0 / profile.rate_hz
    gyro_norm = None if options.gyro_bias_initial_dps is None else np.radians(options.gyro_bias_initial_dps)
    bg = _random_walk(
        rng, _initial_bias(rng, profile.gyro_bias_initial, gyro_norm), profile.gyro_bias_random_walk, dt, n
    )
    ba = _random_walk(
        rng,
        _initial_bias(rng, profile.accel_bias_initial, options.accel_bias_initial),
        profile.accel_bias_random_walk,
        dt,
        n,
    )
    sg = 1.0 + rng.normal(0.0, profile.gyro_scale_error, 3)
    sa = 1.0 + rng.normal(0.0, profile.accel_scale_error, 3)
    root_rate = np.sqrt(profile.rate_hz)
    gyro = sg * omega + bg + rng.normal(0.0, profile.gyro_noise_density * root_rate, (n, 3))
    accel = sa * specific_force + ba + rng.normal(0.0, profile.accel_noise_density * root_rate, (n, 3))
    gyro_max = np.radians(profile.gyro_range_dps)
    accel_max = profile.accel_range_g * 9.80665
    gyro = np.round(np.clip(gyro, -gyro_max, gyro_max) / profile.gyro_lsb) * profile.gyro_lsb
    accel = np.round(np.clip(accel, -accel_max, accel_max) / profile.accel_lsb) * profile.accel_lsb
    # jitter is kept below half a period, so the stamps stay in order
    jitter = np.clip(rng.normal(0.0, profile.timestamp_jitter_s, n), -0.45 * dt, 0.45 * dt)
    return ImuReadings(t + jitter, gyro, accel, bg, ba, sg, sa)
