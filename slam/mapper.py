"""From a trajectory and the ranges to map points, and the points' surface labels.

Shared by every method: whoever estimates the IMU's poses, a ray's point is the beam
origin (the lidar, placed on the IMU by the calibration) plus the range along the beam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam.result import Label
from slam.trajectory import Trajectory
from slam.walk import Walk

F64 = NDArray[np.float64]

# A plane whose normal is within this angle of vertical is horizontal (floor, ceiling,
# tread), within this angle of horizontal it is a wall; anything between is "other".
_TILT_DEG = 20.0


@dataclass(frozen=True)
class RayPoints:
    """The OK rays of a walk placed in the world (one row per ray)."""

    index: NDArray[np.int64]  # (N,) index into walk.lidar
    t: F64  # (N,) s, relative to the walk's t0
    range: F64  # (N,) m
    origin: F64  # (N, 3) beam origin, world frame
    direction: F64  # (N, 3) unit beam direction, world frame
    point: F64  # (N, 3) origin + range * direction

    def __len__(self) -> int:
        return len(self.t)


def ray_points(walk: Walk, trajectory: Trajectory) -> RayPoints:
    """Every OK ray of ``walk`` placed with ``trajectory`` interpolated at its time."""
    index = np.flatnonzero(walk.lidar.ok)
    t = walk.lidar.t[index]
    rng = walk.lidar.range[index]
    rot, pos = trajectory.at(t)
    cal = walk.calibration
    origin = pos + rot @ np.asarray(cal.lidar_translation, dtype=np.float64)
    direction = rot @ cal.beam_in_imu()
    point = origin + rng[:, None] * direction
    return RayPoints(index, t, rng, origin, direction, point)


def label_points(
    points: F64,
    eye_z: float | None = None,
    distance_m: float = 0.05,
    min_points: int = 100,
    max_planes: int = 12,
    floor_band_m: float = 0.5,
    seed: int = 0,
) -> NDArray[np.int32]:
    """Labels floor / wall / ceiling / other by repeated RANSAC planes (Open3D).

    Planes are taken largest first until fewer than ``min_points`` points (or 2 % of
    the cloud) fit one. A horizontal plane within ``floor_band_m`` of the lowest one is
    floor (steps and treads included), within it of the highest one ceiling; ``eye_z``
    (the sensor's height) tells which when only one horizontal plane is seen. A vertical
    plane is wall. Points on no plane, or on a tilted one, are other.
    """
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64)
    labels = np.full(len(points), Label.OTHER, dtype=np.int32)
    if len(points) < 3:
        return labels
    o3d.utility.random.seed(seed)
    threshold = max(min_points, int(0.02 * len(points)))
    remaining = np.arange(len(points))
    planes: list[tuple[NDArray[np.int64], F64]] = []
    while len(planes) < max_planes and len(remaining) >= threshold:
        cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(points[remaining]))
        model, inliers = cloud.segment_plane(distance_m, 3, 1000)
        inliers = inliers.numpy()
        if len(inliers) < threshold:
            break
        planes.append((remaining[inliers], model.numpy()))
        remaining = np.delete(remaining, inliers)

    horizontal = [(idx, float(np.median(points[idx, 2]))) for idx, m in planes if _is_horizontal(m)]
    if horizontal:
        heights = np.array([z for _, z in horizontal])
        low, high = heights.min(), heights.max()
        # without the sensor's height, one horizontal plane alone is taken for the floor
        split = eye_z if eye_z is not None else (0.5 * (low + high) if high > low else np.inf)
        for idx, z in horizontal:
            if z <= low + floor_band_m and z < split:
                labels[idx] = Label.FLOOR
            elif z >= high - floor_band_m and z > split:
                labels[idx] = Label.CEILING
    for idx, m in planes:
        if _is_vertical(m):
            labels[idx] = Label.WALL
    return labels


def _is_horizontal(model: F64) -> bool:
    return abs(model[2]) / np.linalg.norm(model[:3]) > np.cos(np.radians(_TILT_DEG))


def _is_vertical(model: F64) -> bool:
    return abs(model[2]) / np.linalg.norm(model[:3]) < np.sin(np.radians(_TILT_DEG))
