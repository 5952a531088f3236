"""The true steps a walk crosses: where the beam's footprint passes a riser."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.floorplan import FloorPlan, Hit
from slam.result import Step

F64 = NDArray[np.float64]

MIN_HEIGHT_M = 1e-3  # smaller height changes (a ramp's facets) are no step
SAME_EDGE_GAP_S = 1.5  # re-crossings of one edge within this time are one step (a nod)


def _edge_point(p: F64, q: F64, plan: FloorPlan) -> tuple[F64, float]:
    """Where the footprint's move p -> q crosses the nearest riser (xy, fraction)."""
    faces = plan.surfaces().vertical
    risers = faces.ends[faces.kind == Hit.RISER]
    a, b = risers[:, 0], risers[:, 1]
    mid = (p + q) / 2
    e = b - a
    s = np.clip(np.einsum("ij,ij->i", mid - a, e) / np.einsum("ij,ij->i", e, e), 0, 1)
    k = int(np.argmin(np.linalg.norm(a + s[:, None] * e - mid, axis=1)))
    d, ek = q - p, e[k]
    denom = d[0] * ek[1] - d[1] * ek[0]
    if abs(denom) < 1e-12:
        return mid, 0.5
    f = float(np.clip(((a[k] - p)[0] * ek[1] - (a[k] - p)[1] * ek[0]) / denom, 0.0, 1.0))
    return p + f * d, f


def true_steps(plan: FloorPlan, t: F64, hit: F64, kind: NDArray[np.int8]) -> list[Step]:
    """Steps in the plan's frame from the true footprints (rays that hit the floor)."""
    on_floor = kind == Hit.FLOOR
    tt, pts = t[on_floor], hit[on_floor]
    if len(tt) < 2 or not np.any(plan.surfaces().vertical.kind == Hit.RISER):
        return []
    region = plan.region_index(pts[:, :2])
    z = plan.floor_z(pts[:, :2])
    cross = np.flatnonzero((region[1:] != region[:-1]) & (np.abs(z[1:] - z[:-1]) > MIN_HEIGHT_M))
    steps: list[Step] = []
    last_seen: dict[tuple[int, int], float] = {}
    for i in cross:
        pair = (int(min(region[i], region[i + 1])), int(max(region[i], region[i + 1])))
        xy, f = _edge_point(pts[i, :2], pts[i + 1, :2], plan)
        t_cross = float(tt[i] + f * (tt[i + 1] - tt[i]))
        previous = last_seen.get(pair)
        last_seen[pair] = t_cross
        if previous is not None and t_cross - previous < SAME_EDGE_GAP_S:
            continue
        lo, hi = plan.floors[region[i]], plan.floors[region[i + 1]]
        z_here, z_there = float(lo.height(xy)), float(hi.height(xy))
        steps.append(
            Step(
                t=t_cross,
                x=float(xy[0]),
                y=float(xy[1]),
                z=max(z_here, z_there),
                height_m=abs(z_there - z_here),
                direction="up" if z_there > z_here else "down",
            )
        )
    return steps
