"""The true steps a walk crosses: where the beam's footprint passes a riser."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.floorplan import FloorPlan, Hit
from slam.result import Step

F64 = NDArray[np.float64]

MIN_HEIGHT_M = 1e-3  # smaller height changes are no step
# Re-crossings of one edge are the same step (a nod, a sweep over it) when they come
# soon after, or while the wearer has not walked away and back.
SAME_EDGE_GAP_S = 1.5
SAME_EDGE_MOVE_M = 1.0


def _cross(u: F64, v: F64) -> F64:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _crossings(plan: FloorPlan, p: F64, q: F64) -> tuple[F64, F64, F64]:
    """Where the footprint moves p -> q (C, 2) cross a riser: the move's index, the
    fraction along it and the riser's index, in the order they happen."""
    faces = plan.surfaces().vertical
    risers = faces.ends[faces.kind == Hit.RISER]
    a, e = risers[None, :, 0], (risers[:, 1] - risers[:, 0])[None]
    d = (q - p)[:, None]
    denom = _cross(d, e)
    safe = np.where(np.abs(denom) < 1e-12, np.inf, denom)
    f = _cross(a - p[:, None], e) / safe
    s = _cross(a - p[:, None], d) / safe
    move, riser = np.nonzero((f >= 0) & (f <= 1) & (s >= 0) & (s <= 1))
    frac = f[move, riser]
    order = np.lexsort((frac, move))
    return move[order], frac[order], riser[order]


def true_steps(plan: FloorPlan, t: F64, hit: F64, kind: NDArray[np.int8], head: F64) -> list[Step]:
    """Steps in the plan's frame from the true footprints (rays that hit the floor);
    ``head`` is the sensor's position at each ray."""
    on_floor = kind == Hit.FLOOR
    tt, pts, head = t[on_floor], hit[on_floor, :2], head[on_floor, :2]
    if len(tt) < 2 or not np.any(plan.surfaces().vertical.kind == Hit.RISER):
        return []
    region = plan.region_index(pts)
    moves = np.flatnonzero(region[1:] != region[:-1])
    p, q = pts[moves], pts[moves + 1]
    move, frac, riser = _crossings(plan, p, q)
    step = q[move] - p[move]
    xy = p[move] + frac[:, None] * step
    nudge = 1e-6 * step / np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-12)
    before, after = plan.region_index(xy - nudge), plan.region_index(xy + nudge)
    steps: list[Step] = []
    last_seen: dict[int, tuple[float, F64]] = {}
    for k in range(len(move)):
        i, b, a = moves[move[k]], int(before[k]), int(after[k])
        if b < 0 or a < 0:
            continue
        z_before, z_after = float(plan.floors[b].height(xy[k])), float(plan.floors[a].height(xy[k]))
        if abs(z_after - z_before) <= MIN_HEIGHT_M:
            continue
        t_cross = float(tt[i] + frac[k] * (tt[i + 1] - tt[i]))
        previous = last_seen.get(int(riser[k]))
        last_seen[int(riser[k])] = (t_cross, head[i])
        if previous is not None and (
            t_cross - previous[0] < SAME_EDGE_GAP_S or np.hypot(*(head[i] - previous[1])) < SAME_EDGE_MOVE_M
        ):
            continue
        steps.append(
            Step(
                t=t_cross,
                x=float(xy[k, 0]),
                y=float(xy[k, 1]),
                z=max(z_before, z_after),
                height_m=abs(z_after - z_before),
                direction="up" if z_after > z_before else "down",
            )
        )
    return steps
