"""Surfaces are found, not given: planes segmented from a cloud, and rays tied to them.

Planes are ``[a, b, c, d]`` rows with unit normals, ``n.x + d = 0`` (Open3D's
``segment_plane`` model, GTSAM's OrientedPlane3). A ray belongs to the plane whose
expected range is nearest its measured one, within the gate, provided the beam meets
that plane in front of the sensor and not at grazing incidence; rays near no plane
(clutter, outliers) belong to none (-1). Gating on the range, not on the point's
distance to the plane, keeps the rays of a wall out of a floor they end near: their
beams would meet the floor metres further on.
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
# A plane whose inliers spread less than this across their main direction, within the
# plane, is a straight run of points (many planes hold a line), not a surface. A curved
# sweep line does fix its plane; a band of sweeps on a far wall spreads 0.15 m.
MIN_SPREAD_M = 0.08
# RANSAC draws per plane: enough to hit one of the large planes (each removal raises
# the share of the rest); which one comes first does not matter, the loop takes all.
RANSAC_ITERATIONS = 200
RANSAC_SAMPLE = 15000
# Least-squares refits of a RANSAC plane to its inliers, at most.
REFITS = 5
# Candidates rejected (corner slices, sweep lines) before the search gives up.
MAX_REJECTED_PLANES = 10
# A beam meeting a plane more obliquely than this is not associated (no reliable return).
MAX_INCIDENCE_DEG = 84.0


def find_planes(
    origin: F64,
    direction: F64,
    ranges: F64,
    distance_m: float,
    min_points: int,
    max_planes: int = 30,
    seed: int = 0,
) -> F64:
    """Repeated RANSAC (``ransac_plane``) on the rays' points, largest plane first,
    until no plane has ``min_points`` inliers; level or plumb, spread-out planes whose
    inliers' beams really end on them (range within ``2 distance_m``) only. The inliers
    leave the pool either way. RANSAC draws its model from at most ``RANSAC_SAMPLE`` of
    the points (the inliers are then taken from all of them). Returns (P, 4) plane rows."""
    rng = np.random.default_rng(seed)
    remaining = np.arange(len(ranges))
    points = origin + ranges[:, None] * direction
    planes: list[F64] = []
    for _ in range(max_planes + MAX_REJECTED_PLANES):
        if len(planes) >= max_planes or len(remaining) < min_points:
            break
        share = min(1.0, RANSAC_SAMPLE / len(remaining))
        sample = remaining if share == 1.0 else rng.choice(remaining, RANSAC_SAMPLE, replace=False)
        model = ransac_plane(points[sample], distance_m, RANSAC_ITERATIONS, rng)
        if model is None:  # no plane fits (e.g. collinear points)
            break
        inliers = remaining[np.abs(points[remaining] @ model[:3] + model[3]) <= distance_m]
        if len(inliers) < min_points:
            break
        r, _ = expected_ranges(origin[inliers], direction[inliers], model[None])
        on_plane = np.abs(r[:, 0] - ranges[inliers]) <= 2.0 * distance_m
        if np.sum(on_plane) >= max(min_points, 0.5 * len(inliers)) and _is_landmark(
            model, points[inliers[on_plane]]
        ):
            planes.append(model)
        remaining = np.setdiff1d(remaining, inliers, assume_unique=True)
    return np.array(planes).reshape(-1, 4)


def ransac_plane(points: F64, distance_m: float, iterations: int, rng: np.random.Generator) -> F64 | None:
    """The plane through three of ``points`` with the most inliers (within
    ``distance_m``) over ``iterations`` draws, refitted to its inliers by least squares
    until they settle. Numpy's seeded draws, not Open3D's ``segment_plane``, whose
    planes changed with the thread count and from run to run. All draws at once.
    (MSAC's capped squared distances instead of the count lost the online mode its
    planes: 4.5 cm map error in tests/test_online_accuracy.py, 0.6 with the count.)"""
    if len(points) < 3:
        return None
    triple = points[rng.integers(0, len(points), (iterations, 3))]
    normal = np.cross(triple[:, 1] - triple[:, 0], triple[:, 2] - triple[:, 0])
    norm = np.linalg.norm(normal, axis=1)
    valid = norm > 1e-12
    if not np.any(valid):
        return None
    normal = normal[valid] / norm[valid, None]
    offset = -np.einsum("ij,ij->i", normal, triple[valid, 0])
    count = np.sum(np.abs(points @ normal.T + offset) <= distance_m, axis=0)
    best = int(np.argmax(count))
    return refit_plane(points, np.append(normal[best], offset[best]), distance_m)


def refit_plane(points: F64, model: F64, distance_m: float) -> F64 | None:
    """``model`` refitted by least squares to the ``points`` within ``distance_m`` of
    it, then to those within it of the new fit, until the inliers settle: a plane drawn
    through three points of a face leans a few degrees, its inliers are cut by the lean,
    and one fit to them keeps part of it. None: fewer than 3 inliers."""
    inside: NDArray[np.bool_] | None = None
    for _ in range(REFITS):
        near = np.abs(points @ model[:3] + model[3]) <= distance_m
        if np.sum(near) < 3:
            return None if inside is None else model
        if inside is not None and np.array_equal(near, inside):
            break
        inside = near
        centre = points[near].mean(axis=0)
        n = np.linalg.svd(points[near] - centre, full_matrices=False)[2][2]
        model = np.append(n, -n @ centre)
    return model


def tilt_deg(planes: F64) -> F64:
    """Each plane's angle from the nearest of level and plumb."""
    angle = np.degrees(np.arccos(np.clip(np.abs(np.atleast_2d(planes)[:, 2]), 0.0, 1.0)))
    return np.minimum(angle, 90.0 - angle)


def _is_landmark(model: F64, inliers: F64) -> bool:
    if tilt_deg(model)[0] > LANDMARK_TILT_DEG:
        return False
    spread = np.linalg.svd(inliers - inliers.mean(axis=0), compute_uv=False) / np.sqrt(len(inliers))
    return bool(spread[1] >= MIN_SPREAD_M)


def merge_planes(origin: F64, direction: F64, ranges: F64, planes: F64, plane_of: I64, gate_m: float) -> I64:
    """For each plane, the index of the plane it duplicates (itself when it stands on its
    own): when most of its rays' ranges are within the gate of planes with more rays, it
    adds nothing. That is a duplicate (the association splits a surface's rays between
    its copies) or RANSAC's slice through a corner, whose rays the two walls explain."""
    support = np.bincount(plane_of[plane_of >= 0], minlength=len(planes))
    keep_of = np.arange(len(planes))
    kept: list[int] = []
    for i in np.argsort(-support, kind="stable"):
        mine = plane_of == i
        if kept and np.any(mine):
            r, _ = expected_ranges(origin[mine], direction[mine], planes[kept])
            near = np.abs(r - ranges[mine][:, None]) <= gate_m
            if np.mean(near.any(axis=1)) >= 0.5:
                keep_of[i] = kept[int(np.argmax(near.mean(axis=0)))]
                continue
        kept.append(int(i))
    return keep_of


def same_plane(a: F64, b: F64, angle_deg: float = 3.0, offset_m: float = 0.05) -> NDArray[np.bool_]:
    """(A, B): whether plane rows of ``a`` and ``b`` are the same surface (either sign)."""
    dot = a[:, :3] @ b[:, :3].T
    offset = np.abs(a[:, 3:4] - np.sign(dot) * b[:, 3][None, :])
    return (np.abs(dot) >= np.cos(np.radians(angle_deg))) & (offset <= offset_m)


def expected_ranges(origin: F64, direction: F64, planes: F64) -> tuple[F64, F64]:
    """(M, P) expected ranges of every ray against every plane, and the cosines of
    incidence |n.u|."""
    nu = direction @ planes[:, :3].T
    npd = origin @ planes[:, :3].T + planes[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = -npd / nu
    return r, np.abs(nu)


def associate(
    origin: F64,
    direction: F64,
    ranges: F64,
    planes: F64,
    gate_m: float,
    allowed: NDArray[np.bool_] | None = None,
) -> tuple[I64, F64]:
    """Per ray, the plane it belongs to (-1: none) and its range residual, measured less
    expected (NaN when none); ``allowed`` (rays x planes): the planes each ray may meet."""
    m = len(ranges)
    if not len(planes) or not m:
        return np.full(m, -1, dtype=np.int64), np.full(m, np.nan)
    r, incidence = expected_ranges(origin, direction, planes)
    residual = ranges[:, None] - r
    ok = (r > 0) & (incidence > np.cos(np.radians(MAX_INCIDENCE_DEG))) & (np.abs(residual) <= gate_m)
    if allowed is not None:
        ok &= allowed
    score = np.where(ok, np.abs(residual), np.inf)
    best = np.argmin(score, axis=1)
    found = np.isfinite(score[np.arange(m), best])
    plane = np.where(found, best, -1).astype(np.int64)
    signed = np.where(found, residual[np.arange(m), best], np.nan)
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
