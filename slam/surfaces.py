"""Surfaces are found, not given: planes segmented from a cloud, and rays tied to them.

Planes are ``[a, b, c, d]`` rows with unit normals, ``n.x + d = 0`` (Open3D's
``segment_plane`` model, GTSAM's OrientedPlane3). A ray belongs to the plane its point
lies nearest to, within the gate, provided the beam meets that plane in front of the
sensor and not at grazing incidence; rays near no plane (clutter, outliers) belong to
none (-1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.result import Label

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# Within this angle of vertical a normal is a floor's or ceiling's, within it of
# horizontal a wall's; anything between is "other".
TILT_DEG = 20.0
# Landmarks are level or plumb planes, within this angle: RANSAC on a sparse cloud also
# finds planes slicing through corners, and buildings are built of level floors and
# plumb walls (a 5 % ramp is 2.9 degrees). Tilted surfaces stay in the map as "other".
LANDMARK_TILT_DEG = 10.0
# A plane whose inliers spread less than this across their main direction is one sweep
# line (a curve has many planes through it), not a surface.
MIN_SPREAD_M = 0.15
# A beam meeting a plane more obliquely than this is not associated (no reliable return).
MAX_INCIDENCE_DEG = 84.0


def find_planes(
    points: F64,
    distance_m: float,
    min_points: int,
    max_planes: int = 30,
    seed: int = 0,
) -> F64:
    """Repeated RANSAC (Open3D tensor ``segment_plane``), largest plane first, until no
    plane has ``min_points`` inliers; level or plumb, spread-out planes only (their
    inliers leave the pool either way). Returns (P, 4) plane rows."""
    import open3d as o3d

    o3d.utility.random.seed(seed)
    remaining = np.asarray(points, dtype=np.float64)
    planes: list[F64] = []
    while len(planes) < max_planes and len(remaining) >= min_points:
        cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(remaining))
        model, inliers = cloud.segment_plane(distance_m, 3, 500)
        inliers = inliers.numpy()
        if len(inliers) < min_points:
            break
        model = model.numpy().astype(np.float64)
        model /= np.linalg.norm(model[:3])
        if _is_landmark(model, remaining[inliers]):
            planes.append(model)
        keep = np.ones(len(remaining), dtype=bool)
        keep[inliers] = False
        remaining = remaining[keep]
    return np.array(planes).reshape(-1, 4)


def tilt_deg(planes: F64) -> F64:
    """Each plane's angle from the nearest of level and plumb."""
    angle = np.degrees(np.arccos(np.clip(np.abs(np.atleast_2d(planes)[:, 2]), 0.0, 1.0)))
    return np.minimum(angle, 90.0 - angle)


def _is_landmark(model: F64, inliers: F64) -> bool:
    if tilt_deg(model)[0] > LANDMARK_TILT_DEG:
        return False
    spread = np.linalg.svd(inliers - inliers.mean(axis=0), compute_uv=False) / np.sqrt(len(inliers))
    return bool(spread[1] >= MIN_SPREAD_M)


def merge_planes(planes: F64, support: I64, angle_deg: float = 3.0, offset_m: float = 0.05) -> I64:
    """For each plane, the index of the plane it duplicates (itself when unique): normals
    within ``angle_deg`` (either sign) and offsets within ``offset_m``. Planes with more
    ``support`` win."""
    keep_of = np.arange(len(planes))
    order = np.argsort(-np.asarray(support), kind="stable")
    kept: list[int] = []
    cos_tol = np.cos(np.radians(angle_deg))
    for i in order:
        for j in kept:
            dot = float(planes[i, :3] @ planes[j, :3])
            if abs(dot) >= cos_tol and abs(planes[i, 3] - np.sign(dot) * planes[j, 3]) <= offset_m:
                keep_of[i] = j
                break
        else:
            kept.append(int(i))
    return keep_of


def expected_ranges(origin: F64, direction: F64, planes: F64) -> tuple[F64, F64]:
    """(M, P) expected ranges of every ray against every plane, and the cosines of
    incidence |n.u|."""
    nu = direction @ planes[:, :3].T
    npd = origin @ planes[:, :3].T + planes[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = -npd / nu
    return r, np.abs(nu)


def associate(origin: F64, direction: F64, ranges: F64, planes: F64, gate_m: float) -> tuple[I64, F64]:
    """Per ray, the plane it belongs to (-1: none) and its point's signed distance to it
    (NaN when none)."""
    m = len(ranges)
    if not len(planes) or not m:
        return np.full(m, -1, dtype=np.int64), np.full(m, np.nan)
    r, incidence = expected_ranges(origin, direction, planes)
    points = origin + ranges[:, None] * direction
    dist = points @ planes[:, :3].T + planes[:, 3]
    ok = (r > 0) & (incidence > np.cos(np.radians(MAX_INCIDENCE_DEG))) & (np.abs(dist) <= gate_m)
    score = np.where(ok, np.abs(dist), np.inf)
    best = np.argmin(score, axis=1)
    found = np.isfinite(score[np.arange(m), best])
    plane = np.where(found, best, -1).astype(np.int64)
    signed = np.where(found, dist[np.arange(m), best], np.nan)
    return plane, signed


def classify(planes: F64, heights: F64, eye_z: float) -> NDArray[np.int32]:
    """Label per plane: a horizontal plane below the sensor is floor, above it ceiling; a
    vertical one wall; a tilted one other. ``heights``: the median height of each plane's
    points, ``eye_z``: the sensor's typical height."""
    nz = np.abs(planes[:, 2])
    labels = np.full(len(planes), Label.OTHER, dtype=np.int32)
    horizontal = nz > np.cos(np.radians(TILT_DEG))
    labels[horizontal & (heights < eye_z)] = Label.FLOOR
    labels[horizontal & (heights >= eye_z)] = Label.CEILING
    labels[nz < np.sin(np.radians(TILT_DEG))] = Label.WALL
    return labels
