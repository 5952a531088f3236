"""Which planes are landmarks, and which rays belong to them, round after round.

The policy on top of slam.surfaces: planes that stopped being level or plumb, that
duplicate another, that too few rays support or whose rays scatter beyond the lidar's
noise are dropped; planes are searched again among the rays no plane explains; and the
change between two associations is counted to tell when they settle.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from slam.surfaces import (
    LANDMARK_TILT_DEG,
    MAX_INCIDENCE_DEG,
    associate,
    expected_ranges,
    find_planes,
    merge_planes,
    same_plane,
    tilt_deg,
)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# RANSAC tolerance on the first cloud (drift blurs it) and on later ones; the fewest rays
# a plane landmark needs.
SEGMENT_DISTANCE_M = (0.06, 0.05)
MIN_PLANE_RAYS = 150
# A plane whose rays' RMS range residual exceeds this many sigmas is no surface.
MAX_PLANE_SCATTER = 1.3
# Rays of a surface no landmark models (a wall's end, a jamb, the next wall at a
# corner) come within the gate of a plane in runs along the sweep, several cm off it;
# one ray is no evidence (the noise is 2 cm), a run is: consecutive rays of a plane
# (OFF_SURFACE_RUN of them) whose mean whitened residual exceeds OFF_SURFACE_MEAN are
# another surface. Left in, on noise-free data they turned the gyro's scale 0.3 % off.
OFF_SURFACE_RUN = 16
OFF_SURFACE_MEAN = 1.0
# A wall landmark's rays spread at least this wide along the horizontal, or over most
# (SEEN_FRACTION) of where the beams reach its plane. A narrower face with the room seen
# past its ends (a pillar's, 0.4 m; a return a metre wide) holds its azimuth only through
# the rays that stray onto it from the faces beside it: sweep_office seed 1 fitted a
# pillar's face 5.4 deg off and sweep_willow seed 8 a 0.96 m return, which bent the gyro's
# z scale (+1.19 % for +0.72 %, 1.257 x the noise floor). 0.7 m left sweep_willow as it
# was; 1.5 m dropped real walls of sweep_t and demo (tools/sweep_seeds.py, seeds 1-8). A
# far wall seen only through a narrow nod spans what was seen and stays (sweep_pitch_stair
# seed 6: 0.95 m, final yaw 0.46 deg without it, 0.12 with it).
MIN_WALL_WIDTH_M = 1.0
SEEN_FRACTION = 0.8
# A ray of a plane with no other ray of that plane within this distance is no evidence
# of the surface: a landmark is an unbounded plane, and an outlier's random range falls
# within the gate of its extension metres from any of its rays (sweep_office_clutter
# seed 21: 6 outliers kept as wall 1.5 to 22 m off the walls, 5.7 % of the map error,
# 1.158 x the noise floor; 1.034 with them off their plane). Along a sweep the rays are
# 0.24 deg apart at most (120 deg/s, 500 Hz): 17 cm at the lidar's 40 m.
LONE_RADIUS_M = 0.3


def initial_planes(origin: F64, direction: F64, ranges: F64) -> F64:
    return find_planes(origin, direction, ranges, SEGMENT_DISTANCE_M[0], MIN_PLANE_RAYS)


def refine_association(
    origin: F64, direction: F64, ranges: F64, sigma: F64, planes: F64, gate_m: float, check_fit: bool = False
) -> tuple[I64, F64]:
    """Rays to planes (-1: none) and the planes kept: duplicate planes merged, planes
    with too few rays, no longer level or plumb, or walls too narrow, dropped; with ``check_fit`` (planes
    and poses solved together) also planes whose rays scatter well beyond the lidar's
    noise: a real surface fits its rays to their sigma, RANSAC's slice through a corner
    or through clutter does not."""
    planes = planes[tilt_deg(planes) <= LANDMARK_TILT_DEG]
    plane_of, _ = associate(origin, direction, ranges, planes, gate_m)
    support = np.bincount(plane_of[plane_of >= 0], minlength=len(planes))
    target = merge_planes(origin, direction, ranges, planes, plane_of, gate_m)
    keep = np.flatnonzero(
        (target == np.arange(len(planes)))
        & (np.bincount(target, weights=support, minlength=len(planes)) >= MIN_PLANE_RAYS)
    )
    planes = planes[keep]
    plane_of, residual = associate(origin, direction, ranges, planes, gate_m)
    support = np.bincount(plane_of[plane_of >= 0], minlength=len(planes))
    good = (support >= MIN_PLANE_RAYS) & ~narrow_walls(origin, direction, ranges, plane_of, planes, gate_m)
    if check_fit:
        on = plane_of >= 0
        scatter = np.bincount(plane_of[on], weights=(residual[on] / sigma[on]) ** 2, minlength=len(planes))
        good &= np.sqrt(scatter / np.maximum(support, 1)) <= MAX_PLANE_SCATTER
        if not np.all(good[support >= MIN_PLANE_RAYS]):
            plane_of, residual = associate(origin, direction, ranges, planes[good], gate_m)
            planes = planes[good]
            support = np.bincount(plane_of[plane_of >= 0], minlength=len(planes))
            good = support >= MIN_PLANE_RAYS
        plane_of = off_surface_runs(plane_of, residual / sigma)
    plane_of = np.where(lone_rays(origin + ranges[:, None] * direction, plane_of), -1, plane_of)
    keep = np.flatnonzero(good)
    remap = np.full(len(planes) + 1, -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    return remap[plane_of], planes[keep]


def narrow_walls(
    origin: F64, direction: F64, ranges: F64, plane_of: I64, planes: F64, gate_m: float
) -> NDArray[np.bool_]:
    """Per plane, whether it is a wall narrower than MIN_WALL_WIDTH_M whose rays cover
    less than SEEN_FRACTION of where the beams reach its plane: its 5th to 95th
    percentile along the horizontal against that of the beams that reach the plane
    (not stopped short of it, within its heights and twice its ranges). A far wall
    seen through a narrow sweep spans what was seen; a pillar's face spans a slice."""
    out = np.zeros(len(planes), dtype=bool)
    points = origin + ranges[:, None] * direction
    for j, plane in enumerate(planes):
        mine = plane_of == j
        if abs(plane[2]) > 0.5 or np.sum(mine) < 2:
            continue
        along = np.array([-plane[1], plane[0], 0.0]) / np.hypot(plane[0], plane[1])
        lo, hi = np.percentile(points[mine] @ along, [5, 95])
        if hi - lo >= MIN_WALL_WIDTH_M:
            continue
        r, incidence = expected_ranges(origin, direction, plane[None])
        r, incidence = r[:, 0], incidence[:, 0]
        z_lo, z_hi = np.percentile(points[mine, 2], [5, 95])
        meet = origin + np.where(np.isfinite(r), r, 0.0)[:, None] * direction
        reach = (
            (r > 0)
            & (r <= 2.0 * np.percentile(ranges[mine], 95))
            & (incidence > np.cos(np.radians(MAX_INCIDENCE_DEG)))
            & (ranges >= r - gate_m)
            & (meet[:, 2] >= z_lo)
            & (meet[:, 2] <= z_hi)
        )
        seen_lo, seen_hi = np.percentile(meet[reach] @ along, [5, 95])
        out[j] = hi - lo < SEEN_FRACTION * (seen_hi - seen_lo)
    return out


def lone_rays(points: F64, plane_of: I64) -> NDArray[np.bool_]:
    """Per ray, whether it is on a plane with no other ray of that plane within
    LONE_RADIUS_M (see there); ``points`` are the rays' end points."""
    out = np.zeros(len(points), dtype=bool)
    for j in range(int(plane_of.max(initial=-1)) + 1):
        mine = np.flatnonzero(plane_of == j)
        if len(mine) < 2:
            out[mine] = True
            continue
        nearest, _ = cKDTree(points[mine]).query(points[mine], k=2, distance_upper_bound=LONE_RADIUS_M)
        out[mine[np.isinf(nearest[:, 1])]] = True
    return out


def off_surface_runs(plane_of: I64, whitened: F64) -> I64:
    """``plane_of`` with the runs of rays that sit off their plane (see OFF_SURFACE_RUN)
    on no plane; the rays in time order, ``whitened`` each ray's residual in sigmas."""
    out = plane_of.copy()
    for j in range(int(plane_of.max(initial=-1)) + 1):
        rays = np.flatnonzero(plane_of == j)
        n = len(rays)
        if n < OFF_SURFACE_RUN:
            continue
        total = np.concatenate([[0.0], np.cumsum(whitened[rays])])
        lo = np.clip(np.arange(n) - OFF_SURFACE_RUN // 2, 0, n - OFF_SURFACE_RUN)
        mean = (total[lo + OFF_SURFACE_RUN] - total[lo]) / OFF_SURFACE_RUN
        out[rays[np.abs(mean) > OFF_SURFACE_MEAN]] = -1
    return out


def changed_rays(old_planes: F64, old_of: I64, new_planes: F64, new_of: I64) -> int:
    """Rays whose surface differs between two associations (planes matched by shape)."""
    same = same_plane(new_planes, old_planes)
    match = (
        np.where(same.any(axis=1), np.argmax(same, axis=1), -2)
        if len(old_planes)
        else np.full(len(new_planes), -2)
    )
    as_old = np.where(new_of >= 0, np.append(match, -1)[new_of], -1)
    return int(np.sum(as_old != old_of))


def more_planes(origin: F64, direction: F64, ranges: F64, planes: F64, gate_m: float) -> F64:
    """Planes among the rays no plane explains (missed in the blurred first cloud)."""
    known, _ = associate(origin, direction, ranges, planes, gate_m)
    free = known < 0
    if np.sum(free) < MIN_PLANE_RAYS:
        return planes
    found = find_planes(origin[free], direction[free], ranges[free], SEGMENT_DISTANCE_M[1], MIN_PLANE_RAYS)
    return np.vstack([planes, found]) if len(found) else planes
