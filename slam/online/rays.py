"""The rays of one keyframe interval, placed in the body frame of the keyframe that
starts it (as slam.factors.range expects them) with the IMU's own motion inside the
interval: the gyro's rotation since the keyframe, and the keyframe's velocity.

Over one interval (tens of ms) the rotation is small, so the rotation vectors of the
samples add up (the commutation error is of second order in the angle) and the
translation is the velocity times the elapsed time (the acceleration adds well under a
millimetre).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.walk import Calibration

F64 = NDArray[np.float64]


def exp_so3(phi: F64) -> F64:
    """(M, 3, 3) rotations of (M, 3) rotation vectors (Rodrigues)."""
    angle = np.linalg.norm(phi, axis=1)
    small = angle < 1e-9
    safe = np.where(small, 1.0, angle)
    k = phi / safe[:, None]
    K = np.zeros((len(phi), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s = np.where(small, 0.0, np.sin(angle))[:, None, None]
    c = np.where(small, 0.0, 1.0 - np.cos(angle))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


def beams_in_keyframe(
    ray_t: F64,
    imu_t: F64,
    gyro: F64,
    gyro_bias: F64,
    velocity_body: F64,
    calibration: Calibration,
) -> tuple[F64, F64]:
    """Beam origins and unit directions (M, 3) in the body frame of the keyframe at
    ``imu_t[0]``. ``imu_t``, ``gyro``: the interval's IMU samples (sample i's rate holds
    until sample i + 1); ``velocity_body``: the keyframe's velocity in its body frame."""
    dt = np.diff(imu_t)
    steps = (gyro[:-1] - gyro_bias) * dt[:, None]
    cum = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    tau = ray_t - imu_t[0]
    phi = np.column_stack([np.interp(ray_t, imu_t, cum[:, i]) for i in range(3)])
    R = exp_so3(phi)
    lever = np.asarray(calibration.lidar_translation, dtype=np.float64)
    origin = tau[:, None] * velocity_body + R @ lever
    direction = R @ calibration.beam_in_imu()
    return origin, direction
