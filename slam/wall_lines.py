"""Wall segments from 2-D points of a building (occupied cells of a map, laser hits).

Lines are found one after the other with a Hough transform: the most voted line is
refitted to its points by total least squares, cut where its points leave gaps, and the
runs long and dense enough become wall segments; its points leave the set and the next
line is voted on what remains. Segments near the building's dominant directions are
then squared to them (mapping leaves walls a degree or two off), and ends that stop
short of a crossing wall (its line took the corner's points) are joined to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class LineSettings:
    tol_m: float = 0.10  # points this near a line are on it
    angle_step_deg: float = 0.5
    min_points: int = 10  # a segment holds at least this many points
    min_length_m: float = 0.6
    max_gap_m: float = 0.45  # a wider gap between a line's points ends a segment
    snap_deg: float = 3.0  # segments this near a dominant direction are squared to it
    join_m: float = 0.3  # an end this near a crossing wall is moved onto it


def _refit(xy: F64) -> tuple[F64, F64]:
    """Centroid and unit direction of the total-least-squares line through xy."""
    c = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - c, full_matrices=False)
    return c, vt[0]


def _runs(t: F64, max_gap: float) -> list[tuple[int, int]]:
    """Index ranges [a, b) of sorted ``t`` without a gap wider than max_gap."""
    cut = np.flatnonzero(np.diff(t) > max_gap) + 1
    bounds = np.concatenate([[0], cut, [len(t)]])
    return [(int(a), int(b)) for a, b in pairwise(bounds)]


def _votes(xy: F64, cos: F64, sin: F64, tol: float, lo: float) -> NDArray[np.int64]:
    rho = np.floor((np.outer(xy[:, 0], cos) + np.outer(xy[:, 1], sin) - lo) / tol).astype(np.int64)
    width = int(rho.max()) + 1
    flat = rho + width * np.arange(len(cos))[None, :]
    return np.bincount(flat.ravel(), minlength=width * len(cos)).reshape(len(cos), width)


def wall_segments(xy: F64, settings: LineSettings | None = None) -> F64:
    """Segments (K, 2, 2) through the points (N, 2), longest walls first."""
    s = settings or LineSettings()
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    theta = np.radians(np.arange(0.0, 180.0, s.angle_step_deg))
    cos, sin = np.cos(theta), np.sin(theta)
    lo = -float(np.abs(pts).sum(axis=1).max()) - s.tol_m if len(pts) else 0.0
    found: list[F64] = []
    while len(pts) >= s.min_points:
        votes = _votes(pts, cos, sin, s.tol_m, lo)
        k, r = np.unravel_index(int(np.argmax(votes)), votes.shape)
        if votes[k, r] < s.min_points:
            break
        normal = np.array([cos[k], sin[k]])
        rho = lo + (r + 0.5) * s.tol_m
        near = np.abs(pts @ normal - rho) <= s.tol_m
        centre, direction = _refit(pts[near])
        normal = np.array([-direction[1], direction[0]])
        near = np.abs((pts - centre) @ normal) <= s.tol_m
        idx = np.flatnonzero(near)
        along = (pts[idx] - centre) @ direction
        order = np.argsort(along)
        for a, b in _runs(along[order], s.max_gap_m):
            run = pts[idx[order[a:b]]]
            if b - a < s.min_points:
                continue
            c, d = _refit(run)
            u = (run - c) @ d
            if u.max() - u.min() >= s.min_length_m:
                found.append(np.array([c + u.min() * d, c + u.max() * d]))
        pts = pts[~near]
    segments = np.array(found).reshape(-1, 2, 2)
    if s.snap_deg > 0:
        segments = square_to_dominant(segments, s.snap_deg)
    return join_corners(segments, s.join_m) if s.join_m > 0 else segments


def _point_segment_distance(p: F64, a: F64, b: F64) -> F64:
    ab = b - a
    u = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + u[..., None] * ab), axis=-1)


def join_corners(segments: F64, reach_m: float, min_angle_deg: float = 30.0) -> F64:
    """Each end moved to where its line crosses another segment's line, when that point
    lies within ``reach_m`` of the end and of the other segment (the nearest such)."""
    if len(segments) < 2:
        return segments
    a, b = segments[:, 0], segments[:, 1]
    d = b - a
    cross = d[:, None, 0] * d[None, :, 1] - d[:, None, 1] * d[None, :, 0]  # (K, K)
    sin = np.abs(cross) / np.maximum(np.outer(np.hypot(*d.T), np.hypot(*d.T)), 1e-12)
    ok = sin > np.sin(np.radians(min_angle_deg))
    w = a[None, :, :] - a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[..., 0] * d[None, :, 1] - w[..., 1] * d[None, :, 0]) / cross  # along segment i
    x = a[:, None, :] + s[..., None] * d[:, None, :]  # crossing of lines i and j
    out = segments.copy()
    for end in (0, 1):
        gap = np.linalg.norm(x - segments[:, None, end], axis=2)
        near = ok & (gap <= reach_m) & (_point_segment_distance(x, a[None], b[None]) <= reach_m)
        np.fill_diagonal(near, False)
        gap = np.where(near, gap, np.inf)
        j = np.argmin(gap, axis=1)
        take = np.isfinite(gap[np.arange(len(j)), j])
        out[take, end] = x[take, j[take]]
    return out


def dominant_direction(segments: F64) -> float:
    """The building's main direction (rad, modulo 90 deg), weighted by wall length."""
    d = segments[:, 1] - segments[:, 0]
    length = np.hypot(d[:, 0], d[:, 1])
    quad = 4.0 * np.arctan2(d[:, 1], d[:, 0])  # modulo 90 deg as a full turn
    return float(np.angle(np.sum(length * np.exp(1j * quad))) / 4.0)


def square_to_dominant(segments: F64, snap_deg: float) -> F64:
    """Segments within snap_deg of the dominant directions turned onto them about their
    midpoints (lengths kept)."""
    if not len(segments):
        return segments
    base = dominant_direction(segments)
    d = segments[:, 1] - segments[:, 0]
    angle = np.arctan2(d[:, 1], d[:, 0])
    quarter = np.pi / 2
    target = base + np.round((angle - base) / quarter) * quarter
    snap = np.abs(angle - target) <= np.radians(snap_deg)
    new_angle = np.where(snap, target, angle)
    mid, half = segments.mean(axis=1), np.hypot(d[:, 0], d[:, 1]) / 2
    u = np.column_stack([np.cos(new_angle), np.sin(new_angle)]) * half[:, None]
    return np.stack([mid - u, mid + u], axis=1)
