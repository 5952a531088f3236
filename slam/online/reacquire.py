"""The head's orientation found again after the IMU was silent for longer than a motion
prior can bridge (a second of a fast sweep turns the head by a radian or more).

The first second of samples after the IMU is back: the gyro gives the rotation of every
ray relative to the first sample, the specific force (less the turn about the neck)
gives the tilt, the head still turns about its pivot in the world. What is left is
the yaw: searched over the whole turn against the known planes (the rays' distance to
the nearest one, truncated), the nearest to the last known yaw among the equally good
ones (a room can look alike turned by half a turn), then roll, pitch and yaw refined
on the rays within the gate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation, Slerp

from slam.paper import integrate_gyro, lever_arm_acceleration
from slam.walk import Calibration

F64 = NDArray[np.float64]
YAW_STEPS = 720
SEARCH_RAYS = 250  # of the second's rays, for the search (all of them for the refinement)
GATE_M = 0.10  # a ray this far from every plane is no evidence
INLIER_M = 0.05
MIN_RAYS = 100
MIN_INLIER_SHARE = 0.5
# Yaws whose cost is within this share of the best are alike; the nearest to the last
# known yaw is taken among them.
ALIKE = 0.15


@dataclass
class Reacquired:
    rotation: F64  # world <- IMU at the first IMU sample
    inlier_share: float
    rays: int


def _rz(yaw: F64) -> F64:
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((len(yaw), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def _residuals(points: F64, planes: F64) -> F64:
    """Distance of each point (..., 3) to its nearest plane."""
    return np.abs(points @ planes[:, :3].T + planes[:, 3]).min(axis=-1)


def reacquire(
    imu_t: F64,
    rate: F64,
    force: F64,
    ray_t: F64,
    ranges: F64,
    calibration: Calibration,
    planes: F64,
    pivot_world: F64,
    pivot_in_imu: F64,
    yaw_hint: float,
) -> Reacquired | None:
    """``rate``, ``force``: bias-free IMU samples (N, 3) at ``imu_t``; ``ray_t``,
    ``ranges``: the OK rays in the same span; ``planes``: (M, 4) unit-normal models in
    the world. None when the rays do not settle the orientation."""
    inside = (ray_t >= imu_t[0]) & (ray_t <= imu_t[-1])
    ray_t, ranges = ray_t[inside], ranges[inside]
    if len(ray_t) < MIN_RAYS or not len(planes) or len(imu_t) < 8:
        return None
    relative = integrate_gyro(imu_t, rate, np.eye(3))  # first IMU frame <- IMU frame
    at_rays = Slerp(imu_t, Rotation.from_matrix(relative))(ray_t).as_matrix()
    # Each ray's point, less the pivot's world position, in the first IMU frame.
    arm = calibration.lidar_translation - pivot_in_imu
    q = np.einsum("nij,nj->ni", at_rays, arm + ranges[:, None] * calibration.beam_in_imu())
    gravity = np.einsum("nij,nj->i", relative, force - lever_arm_acceleration(imu_t, rate, pivot_in_imu))
    tilt, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [gravity])
    u = tilt.apply(q)
    yaws = np.linspace(-np.pi, np.pi, YAW_STEPS, endpoint=False)
    few = u[:: max(1, len(u) // SEARCH_RAYS)]
    points = pivot_world + np.einsum("kij,nj->kni", _rz(yaws), few)
    cost = (np.minimum(_residuals(points, planes), GATE_M) ** 2).mean(axis=1)
    best = float(cost.min())
    alike = np.flatnonzero(cost <= best + ALIKE * (GATE_M**2 - best))
    off = np.abs(np.angle(np.exp(1j * (yaws[alike] - yaw_hint))))
    yaw = float(yaws[alike[np.argmin(off)]])
    start = (Rotation.from_euler("z", yaw) * tilt).as_rotvec()

    def residual(rotvec: F64, keep: NDArray[np.bool_]) -> F64:
        return _residuals(pivot_world + Rotation.from_rotvec(rotvec).apply(q[keep]), planes)

    keep = residual(start, np.ones(len(q), dtype=bool)) < GATE_M
    if keep.sum() < MIN_RAYS // 2:
        return None
    fit = least_squares(residual, start, args=(keep,), loss="soft_l1", f_scale=0.02)
    share = float(np.mean(residual(fit.x, np.ones(len(q), dtype=bool)) < INLIER_M))
    if share < MIN_INLIER_SHARE:
        return None
    return Reacquired(Rotation.from_rotvec(fit.x).as_matrix(), share, len(q))
