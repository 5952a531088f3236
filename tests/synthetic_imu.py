"""A small, exact IMU for unit tests: a head sweeping about a neck pivot after a still
start, with the sensor profile's noise and a chosen gyro bias (no lidar)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.config import Config
from slam.dead_reckoning import GRAVITY
from slam.walk import ImuSamples

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Truth:
    t: F64
    rotation: F64  # (N, 3, 3) world <- IMU
    position: F64  # (N, 3)
    gyro_bias: F64
    accel_bias: F64


def _euler(yaw: F64, pitch: F64, roll: F64) -> F64:
    cy, cp, cr, sy, sp, sr = (
        np.cos(yaw),
        np.cos(pitch),
        np.cos(roll),
        np.sin(yaw),
        np.sin(pitch),
        np.sin(roll),
    )
    return np.stack(
        [
            np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
            np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
            np.stack([-sp, cp * sr, cp * cr], -1),
        ],
        -2,
    )


def _attitude(t: F64) -> F64:
    ramp = np.clip(t - 1.0, 0.0, 1.0)
    env = ramp * ramp * (3 - 2 * ramp)  # still for 1 s, then the sweep grows in
    yaw = env * (1.0 * np.sin(2 * np.pi * 0.25 * (t - 1.0)) + 0.3 * np.sin(2 * np.pi * 0.11 * t))
    pitch = 0.1 + env * 0.3 * np.sin(2 * np.pi * 0.17 * (t - 1.0))
    roll = 0.02 + env * 0.05 * np.sin(2 * np.pi * 0.31 * t)
    return _euler(yaw, pitch, roll)


def sweep_imu(
    config: Config, duration_s: float, gyro_bias: F64, seed: int = 0, noise: bool = True
) -> tuple[ImuSamples, Truth]:
    rate = config.imu_profile.rate_hz
    t = np.arange(0.0, duration_s, 1.0 / rate)
    pivot_in_imu = np.array(config.head.pivot_in_imu) + np.array([0.01, 0.0, -0.01])
    h = 1e-4

    def position(tt: F64) -> F64:
        return -np.einsum("nij,j->ni", _attitude(tt), pivot_in_imu) + _attitude(np.zeros(1))[0] @ pivot_in_imu

    R = _attitude(t)
    Rdot = (_attitude(t + h) - _attitude(t - h)) / (2 * h)
    W = np.einsum("nji,njk->nik", R, Rdot)
    omega = np.column_stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]])
    acc_world = (position(t + h) - 2 * position(t) + position(t - h)) / h**2
    specific = np.einsum("nji,nj->ni", R, acc_world + np.array([0.0, 0.0, GRAVITY]))
    rng = np.random.default_rng(seed)
    p = config.imu_profile
    accel_bias = np.array([0.05, -0.03, 0.08])
    gyro = omega + gyro_bias
    accel = specific + accel_bias
    if noise:
        gyro = gyro + rng.normal(0, p.gyro_noise_density * np.sqrt(rate), gyro.shape)
        gyro = gyro + np.cumsum(rng.normal(0, p.gyro_bias_random_walk / np.sqrt(rate), gyro.shape), axis=0)
        accel = accel + rng.normal(0, p.accel_noise_density * np.sqrt(rate), accel.shape)
    return ImuSamples(t, gyro, accel), Truth(t, R, position(t), np.asarray(gyro_bias), accel_bias)
