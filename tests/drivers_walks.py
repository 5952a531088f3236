"""Small walks made with numpy for the driver tests: known values to serve and compare."""

from __future__ import annotations

import numpy as np

from slam.walk import ImuSamples, LidarSamples, MagSamples, PressureSamples, Walk


def turning_walk(seconds: float = 2.0, imu_hz: float = 375.0, lidar_hz: float = 100.0, seed: int = 1) -> Walk:
    """A head turning slowly: smooth gyro and accel, a field turning with it, ranges from
    0.5 to 4 m with a few no-returns and invalid readings, a slow pressure change."""
    rng = np.random.default_rng(seed)
    ti = np.arange(0.0, seconds, 1.0 / imu_hz)
    phase = 2 * np.pi * 0.5 * ti
    gyro = np.stack([0.3 * np.sin(phase), -0.2 * np.cos(phase), 0.5 * np.sin(0.5 * phase)], axis=1)
    accel = np.stack([0.8 * np.cos(phase), 0.5 * np.sin(phase), 9.80665 + 0.3 * np.sin(2 * phase)], axis=1)
    tm = np.arange(0.0, seconds, 0.01)
    field = np.stack([20e-6 * np.cos(tm), 20e-6 * np.sin(tm), -40e-6 + 0 * tm], axis=1)
    tl = np.arange(0.0, seconds, 1.0 / lidar_hz)
    ranges = np.round(2.25 + 1.75 * np.sin(2 * np.pi * 0.3 * tl), 2)
    status = np.zeros(len(tl), dtype=np.uint8)
    status[rng.choice(len(tl), size=max(1, len(tl) // 20), replace=False)] = 1
    status[rng.choice(len(tl), size=max(1, len(tl) // 50), replace=False)] = 3
    tp = np.arange(0.0, seconds, 0.08)
    return Walk(
        imu=ImuSamples(ti, gyro, accel),
        lidar=LidarSamples(tl, np.where(status == 0, ranges, np.nan), status),
        mag=MagSamples(tm, field),
        pressure=PressureSamples(tp, 101325.0 - 12.0 * tp),
    )
