"""The smoother's map: each ray's label from its plane, and isolated outliers out.

A ray on a plane takes the plane's label (floor, wall, ceiling; tilted or unclassified
planes and rays on none are "other"). A ray on no plane whose point has fewer than
``ISOLATED_NEIGHBOURS`` others within ``ISOLATED_RADIUS_M`` belongs to no structure (a
sweep line on clutter has neighbours every few mm): an outlier, dropped from the map.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from slam.result import Label
from slam.surfaces import classify, expected_ranges

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

ISOLATED_RADIUS_M = 0.05
ISOLATED_NEIGHBOURS = 2


def range_residuals(origin: F64, direction: F64, ranges: F64, plane_of: I64, planes: F64) -> F64:
    """Each ray's range residual (m), measured less expected, NaN when on no plane."""
    out = np.full(len(ranges), np.nan)
    for j in range(len(planes)):
        mine = plane_of == j
        r, _ = expected_ranges(origin[mine], direction[mine], planes[j : j + 1])
        out[mine] = ranges[mine] - r[:, 0]
    return out


def label_map(
    points: F64, point_index: I64, ray_index: I64, plane_of: I64, planes: F64, eye_z: float
) -> tuple[NDArray[np.int32], NDArray[np.bool_], NDArray[np.int32]]:
    """Per map point (``point_index`` into the walk's lidar samples) its label and
    whether it stays; per plane its label. ``ray_index``, ``plane_of``: the associated
    rays; ``eye_z``: the sensor's typical height."""
    on_plane = np.full(len(points), -1, dtype=np.int64)
    on_plane[np.searchsorted(point_index, ray_index)] = plane_of
    heights = np.array(
        [np.median(points[on_plane == j, 2]) if np.any(on_plane == j) else 0.0 for j in range(len(planes))]
    )
    plane_labels = classify(planes, heights, eye_z)
    labels = np.where(on_plane >= 0, plane_labels[np.maximum(on_plane, 0)], Label.OTHER).astype(np.int32)
    keep = ~isolated(points, on_plane < 0)
    return labels, keep, plane_labels


def isolated(points: F64, candidates: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Which of the ``candidates`` among ``points`` have fewer than
    ``ISOLATED_NEIGHBOURS`` others within ``ISOLATED_RADIUS_M``."""
    out = np.zeros(len(points), dtype=bool)
    loose = np.flatnonzero(candidates)
    if len(loose):
        counts = cKDTree(points).query_ball_point(points[loose], ISOLATED_RADIUS_M, return_length=True)
        out[loose[counts - 1 < ISOLATED_NEIGHBOURS]] = True
    return out
