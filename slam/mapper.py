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
# beyond this angle from a plane's normal, a ray grazes it (the lidar gives no return)
_MAX_INCIDENCE_DEG = 80.0
# labels of points on the floor, steps included
FLOOR_LABELS = (Label.FLOOR, Label.STEP_UP, Label.STEP_DOWN)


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
    directions: F64 | None = None,
    eye_z: float | None = None,
    distance_m: float = 0.05,
    min_points: int = 100,
    max_planes: int = 12,
    floor_band_m: float = 0.5,
    seed: int = 0,
) -> NDArray[np.int32]:
    """Labels floor / wall / ceiling / other by repeated RANSAC planes (Open3D).

    Planes are taken largest first until fewer than ``min_points`` points (or 2 % of
    the cloud) fit one. With the rays' ``directions``, a ray counts on a plane only if
    it meets it at no more than ``_MAX_INCIDENCE_DEG``: a single beam swept at one
    height traces a level ring on the walls that RANSAC would take for a floor or a
    ceiling, and its rays graze that "plane"; a plane that keeps too few rays so is
    dropped. A horizontal plane within ``floor_band_m`` of the lowest one is floor
    (steps and treads included), within it of the highest one ceiling; ``eye_z`` (the
    sensor's height) tells which when only one horizontal plane is seen. A vertical
    plane is wall. Points on no plane, or on a tilted one, are other.
    """
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64)
    labels = np.full(len(points), Label.OTHER, dtype=np.int32)
    if len(points) < 3:
        return labels
    o3d.utility.random.seed(seed)
    threshold = max(min_points, int(0.02 * len(points)))

    def on_plane(idx: NDArray[np.int64], model: F64) -> NDArray[np.bool_]:
        if directions is None:
            return np.ones(len(idx), dtype=bool)
        normal = model[:3] / np.linalg.norm(model[:3])
        return np.abs(directions[idx] @ normal) > np.cos(np.radians(_MAX_INCIDENCE_DEG))

    pool = np.arange(len(points))
    models: list[F64] = []
    for _ in range(2 * max_planes):
        if len(models) >= max_planes or len(pool) < threshold:
            break
        cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(points[pool]))
        model, inliers = cloud.segment_plane(distance_m, 3, 1000)
        inliers = inliers.numpy()
        if len(inliers) < threshold:
            break
        model = model.numpy()
        if np.count_nonzero(on_plane(pool[inliers], model)) >= threshold:
            models.append(model)
        pool = np.delete(pool, inliers)

    # every point to the nearest plane it lies on (near a corner, RANSAC's order says
    # nothing about which surface a point belongs to)
    plane_of = np.full(len(points), -1)
    best = np.full(len(points), distance_m)
    everyone = np.arange(len(points))
    for k, model in enumerate(models):
        dist = np.abs(points @ model[:3] + model[3]) / np.linalg.norm(model[:3])
        closer = (dist < best) & on_plane(everyone, model)
        plane_of[closer] = k
        best[closer] = dist[closer]

    horizontal = [
        (k, float(np.median(points[plane_of == k, 2]))) for k, m in enumerate(models) if _is_horizontal(m)
    ]
    if horizontal:
        heights = np.array([z for _, z in horizontal])
        low, high = heights.min(), heights.max()
        # without the sensor's height, one horizontal plane alone is taken for the floor
        split = eye_z if eye_z is not None else (0.5 * (low + high) if high > low else np.inf)
        for k, z in horizontal:
            if z <= low + floor_band_m and z < split:
                labels[plane_of == k] = Label.FLOOR
            elif z >= high - floor_band_m and z > split:
                labels[plane_of == k] = Label.CEILING
    for k, model in enumerate(models):
        if _is_vertical(model):
            labels[plane_of == k] = Label.WALL
    return labels


def _is_horizontal(model: F64) -> bool:
    return abs(model[2]) / np.linalg.norm(model[:3]) > np.cos(np.radians(_TILT_DEG))


def _is_vertical(model: F64) -> bool:
    return abs(model[2]) / np.linalg.norm(model[:3]) < np.sin(np.radians(_TILT_DEG))
