"""A floor plan (INTERFACE.md) and its geometry: surfaces, ray casting, point distances.

The same model drives the simulator (rays against the world) and the evaluation (the
distance of map points to the nearest surface). Everything is vectorised over rays or
points and over faces; plans have tens to hundreds of faces.

The plan format is extended compatibly: a floor region may carry ``"slope": [dzdx, dzdy]``
(a ramp); its ``z`` is then the height at the region's first polygon vertex and the floor
is the plane through it with that gradient. Regions without ``slope`` are level.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.errors import InputError

F64 = NDArray[np.float64]
I8 = NDArray[np.int8]

_EPS = 1e-9
_CHUNK = 16384  # rays or points per broadcast block (rays x faces arrays stay small)


class Hit(IntEnum):
    """What a ray or a point met (the `kind` arrays)."""

    NONE = 0
    FLOOR = 1
    WALL = 2
    CEILING = 3
    RISER = 6
    OBJECT = 7


@dataclass(frozen=True)
class FloorRegion:
    """A floor region: height ``z`` at ``polygon[0]`` and the gradient ``slope``."""

    z: float
    polygon: F64  # (K, 2)
    slope: tuple[float, float] = (0.0, 0.0)

    def height(self, xy: F64) -> F64:
        d = np.asarray(xy, dtype=np.float64) - self.polygon[0]
        return self.z + d[..., 0] * self.slope[0] + d[..., 1] * self.slope[1]


@dataclass(frozen=True)
class Box:
    """A piece of clutter: a box of ``size`` about ``center``, turned by ``yaw_deg`` about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw_deg: float = 0.0

    @classmethod
    def from_corners(cls, lo: Sequence[float], hi: Sequence[float]) -> Box:
        lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        return cls(tuple((lo_a + hi_a) / 2), tuple(np.abs(hi_a - lo_a)))  # type: ignore[arg-type]


@dataclass(frozen=True)
class VerticalFaces:
    """Vertical rectangles: the segment ``ends`` (F, 2, 2) swept from ``z_lo`` to ``z_hi``."""

    ends: F64
    z_lo: F64
    z_hi: F64
    kind: I8


@dataclass(frozen=True)
class PlanarFace:
    """A horizontal (or, for a ramp, gently sloped) polygon: floor region or ceiling."""

    region: FloorRegion
    kind: Hit


@dataclass(frozen=True)
class Surfaces:
    vertical: VerticalFaces
    planar: list[PlanarFace]


@dataclass(frozen=True)
class FloorPlan:
    walls: F64  # (W, 2, 2) segments
    floors: list[FloorRegion]
    ceiling_z: float = 2.6
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, yaw_deg

    def __post_init__(self) -> None:
        walls = np.asarray(self.walls, dtype=np.float64).reshape(-1, 2, 2)
        object.__setattr__(self, "walls", walls)
        if not self.floors:
            raise ValueError("a floor plan needs at least one floor region")

    def surfaces(self) -> Surfaces:
        """Walls (lowest floor to ceiling), risers, floor regions and the ceiling."""
        return self._surfaces

    @cached_property
    def _surfaces(self) -> Surfaces:
        return _build_surfaces(self)

    def floor_z(self, xy: F64) -> F64:
        """Height of the floor under each point (N, 2); NaN outside every region (the
        highest region wins where regions overlap)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        out = np.full(len(xy), -np.inf)
        for region in self.floors:
            inside = points_in_polygon(xy, region.polygon)
            out[inside] = np.maximum(out[inside], region.height(xy[inside]))
        out[np.isneginf(out)] = np.nan
        return out

    def region_index(self, xy: F64) -> NDArray[np.int64]:
        """Index into ``floors`` of the region under each point, -1 outside all."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        idx = np.full(len(xy), -1, dtype=np.int64)
        best = np.full(len(xy), -np.inf)
        for i, region in enumerate(self.floors):
            inside = points_in_polygon(xy, region.polygon)
            z = np.where(inside, region.height(xy), -np.inf)
            take = inside & (z > best)
            idx[take], best[take] = i, z[take]
        return idx

    def transformed(self, yaw_rad: float, translation: Sequence[float]) -> FloorPlan:
        """The plan moved rigidly: turned by ``yaw_rad`` about z, then shifted."""
        c, s = np.cos(yaw_rad), np.sin(yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        tx, ty, tz = (float(v) for v in translation)

        def move(xy: F64) -> F64:
            return np.asarray(xy) @ rot.T + (tx, ty)

        floors = [
            FloorRegion(r.z + tz, move(r.polygon), tuple(rot @ np.asarray(r.slope)))  # type: ignore[arg-type]
            for r in self.floors
        ]
        sx, sy = move(np.array(self.start[:2]))
        return FloorPlan(
            move(self.walls.reshape(-1, 2)).reshape(-1, 2, 2),
            floors,
            self.ceiling_z + tz,
            (float(sx), float(sy), self.start[2] + float(np.degrees(yaw_rad))),
        )

    def to_json(self) -> dict:
        floors = []
        for r in self.floors:
            entry: dict = {"z": r.z, "polygon": r.polygon.tolist()}
            if r.slope != (0.0, 0.0):
                entry["slope"] = list(r.slope)
            floors.append(entry)
        x, y, yaw = self.start
        return {
            "walls": self.walls.tolist(),
            "floor": floors,
            "ceiling_z": self.ceiling_z,
            "start": {"x": x, "y": y, "yaw_deg": yaw},
        }


def plan_from_json(data: object, where: str = "floor plan") -> FloorPlan:
    """A FloorPlan from the INTERFACE.md JSON structure (already parsed)."""
    try:
        assert isinstance(data, dict), "expected a JSON object"
        walls = np.asarray(data["walls"], dtype=np.float64).reshape(-1, 2, 2)
        floors = []
        for entry in data["floor"]:
            poly = np.asarray(entry["polygon"], dtype=np.float64)
            if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
                raise ValueError("a floor polygon needs at least 3 [x, y] points")
            slope = tuple(float(v) for v in entry.get("slope", (0.0, 0.0)))
            if len(slope) != 2:
                raise ValueError("slope is [dzdx, dzdy]")
            floors.append(FloorRegion(float(entry["z"]), poly, slope))  # type: ignore[arg-type]
        start = data.get("start", {})
        return FloorPlan(
            walls,
            floors,
            float(data["ceiling_z"]),
            (float(start.get("x", 0.0)), float(start.get("y", 0.0)), float(start.get("yaw_deg", 0.0))),
        )
    except KeyError as exc:
        raise InputError(f"{where}: missing key {exc}") from None
    except (AssertionError, TypeError, ValueError) as exc:
        raise InputError(f"{where}: not a valid floor plan ({exc})") from None


def load_floorplan(path: str | Path) -> FloorPlan:
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such floor plan") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    return plan_from_json(data, str(path))


def save_floorplan(plan: FloorPlan, path: str | Path) -> None:
    Path(path).write_text(json.dumps(plan.to_json(), indent=1) + "\n")


def boxes_to_json(boxes: Sequence[Box]) -> dict:
    return {"boxes": [{"center": list(b.center), "size": list(b.size), "yaw_deg": b.yaw_deg} for b in boxes]}


def load_clutter(path: str | Path) -> list[Box]:
    """Boxes from a clutter.json (``{"boxes": [{"center", "size", "yaw_deg"}]}``)."""
    try:
        data = json.loads(Path(path).read_text())
        return [
            Box(tuple(b["center"]), tuple(b["size"]), float(b.get("yaw_deg", 0.0))) for b in data["boxes"]
        ]
    except FileNotFoundError:
        raise InputError(f"{path}: no such clutter file") from None
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a valid clutter file ({exc})") from None


# --- polygons ------------------------------------------------------------------------


def points_in_polygon(xy: F64, polygon: F64) -> NDArray[np.bool_]:
    """Crossing-number test; half-open, so a point on an edge shared by two regions
    belongs to exactly one of them."""
    x, y = xy[:, :1], xy[:, 1:]
    x1, y1 = polygon[:, 0], polygon[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    straddle = (y1 > y) != (y2 > y)
    dy = np.where(y2 == y1, 1.0, y2 - y1)
    x_cross = x1 + (y - y1) * (x2 - x1) / dy
    return (np.count_nonzero(straddle & (x < x_cross), axis=1) % 2) == 1


def _segment_distance_sq(xy: F64, a: F64, b: F64) -> F64:
    """Squared distance (N, S) from points (N, 2) to segments a->b (S, 2)."""
    ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    L2 = np.maximum(ex * ex + ey * ey, _EPS)
    rx, ry = xy[:, :1] - a[:, 0], xy[:, 1:] - a[:, 1]
    s = np.clip((rx * ex + ry * ey) / L2, 0.0, 1.0)
    dx, dy = rx - s * ex, ry - s * ey
    return dx * dx + dy * dy


# --- surfaces --------------------------------------------------------------------------


def _edges(poly: F64) -> tuple[F64, F64]:
    return poly, np.roll(poly, -1, axis=0)


def _risers(floors: list[FloorRegion]) -> list[tuple[F64, float, float]]:
    """Vertical faces where two regions of different height share a stretch of edge."""
    out = []
    for i, ri in enumerate(floors):
        for rj in floors[i + 1 :]:
            for p, q in zip(*_edges(ri.polygon), strict=True):
                d = q - p
                L = float(np.hypot(*d))
                if L < 1e-9:
                    continue
                u = d / L
                for r, s in zip(*_edges(rj.polygon), strict=True):
                    off = np.array([r - p, s - p])
                    if np.max(np.abs(off[:, 0] * u[1] - off[:, 1] * u[0])) > 1e-6:
                        continue  # not on the same line
                    tr, ts = off @ u
                    lo, hi = max(0.0, min(tr, ts)), min(L, max(tr, ts))
                    if hi - lo < 1e-6:
                        continue
                    ends = np.array([p + lo * u, p + hi * u])
                    zi, zj = ri.height(ends), rj.height(ends)
                    if np.max(np.abs(zi - zj)) < 1e-4:
                        continue
                    both = np.concatenate([zi, zj])
                    out.append((ends, float(both.min()), float(both.max())))
    return out


def _build_surfaces(plan: FloorPlan) -> Surfaces:
    z_floor = min(min(r.z, float(r.height(r.polygon).min())) for r in plan.floors)
    risers = _risers(plan.floors)
    ends = [plan.walls] + [e[None] for e, _, _ in risers]
    vertical = VerticalFaces(
        np.concatenate(ends).reshape(-1, 2, 2),
        np.array([z_floor] * len(plan.walls) + [lo for _, lo, _ in risers]),
        np.array([plan.ceiling_z] * len(plan.walls) + [hi for _, _, hi in risers]),
        np.array([Hit.WALL] * len(plan.walls) + [Hit.RISER] * len(risers), dtype=np.int8),
    )
    planar = [PlanarFace(r, Hit.FLOOR) for r in plan.floors]
    planar += [PlanarFace(FloorRegion(plan.ceiling_z, r.polygon), Hit.CEILING) for r in plan.floors]
    return Surfaces(vertical, planar)


# --- ray casting -----------------------------------------------------------------------


def _cast_vertical(faces: VerticalFaces, o: F64, d: F64) -> tuple[F64, F64]:
    """Nearest hit (range, face index) of rays against vertical rectangles."""
    a = faces.ends[:, 0]
    e = faces.ends[:, 1] - a
    denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    rel = a[None] - o[:, None, :2]
    safe = np.where(np.abs(denom) < _EPS, np.inf, denom)
    t = (rel[..., 0] * e[None, :, 1] - rel[..., 1] * e[None, :, 0]) / safe
    s = (rel[..., 0] * d[:, None, 1] - rel[..., 1] * d[:, None, 0]) / safe
    z = o[:, None, 2] + t * d[:, None, 2]
    ok = (t > _EPS) & (s >= 0) & (s <= 1) & (z >= faces.z_lo) & (z <= faces.z_hi)
    t = np.where(ok, t, np.inf)
    idx = np.argmin(t, axis=1) if t.shape[1] else np.zeros(len(o), dtype=np.int64)
    rng = t[np.arange(len(o)), idx] if t.shape[1] else np.full(len(o), np.inf)
    return rng, idx


def _cast_planar(face: PlanarFace, o: F64, d: F64) -> F64:
    r = face.region
    gx, gy = r.slope
    z_at_o = r.height(o[:, :2])
    denom = d[:, 2] - gx * d[:, 0] - gy * d[:, 1]
    safe = np.where(np.abs(denom) < _EPS, np.inf, denom)
    t = (z_at_o - o[:, 2]) / safe
    hit = t > _EPS
    xy = o[:, :2] + np.where(hit, t, 0.0)[:, None] * d[:, :2]
    hit &= points_in_polygon(xy, r.polygon)
    return np.where(hit, t, np.inf)


def _cast_boxes(boxes: Sequence[Box], o: F64, d: F64) -> tuple[F64, F64]:
    """Nearest hit (range, world normal) on oriented boxes (slab method in each box frame)."""
    best = np.full(len(o), np.inf)
    normal = np.zeros((len(o), 3))
    for box in boxes:
        c, s = np.cos(np.radians(box.yaw_deg)), np.sin(np.radians(box.yaw_deg))
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # box frame -> world
        ol = (o - np.asarray(box.center)) @ rot
        dl = d @ rot
        half = np.asarray(box.size) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / dl
            t1, t2 = (-half - ol) * inv, (half - ol) * inv
        t1 = np.where(np.isnan(t1), -np.inf, t1)
        t2 = np.where(np.isnan(t2), np.inf, t2)
        near, far = np.minimum(t1, t2), np.maximum(t1, t2)
        t_in, axis = near.max(axis=1), near.argmax(axis=1)
        ok = (t_in <= far.min(axis=1)) & (t_in > _EPS) & (t_in < best)
        n_local = np.zeros((len(o), 3))
        n_local[np.arange(len(o)), axis] = -np.sign(dl[np.arange(len(o)), axis])
        best = np.where(ok, t_in, best)
        normal[ok] = n_local[ok] @ rot.T
    return best, normal


def raycast(
    plan: FloorPlan, origins: F64, dirs: F64, objects: Sequence[Box] | None = None
) -> tuple[F64, F64, I8]:
    """First surface along each ray: range (inf where nothing is hit), the unit normal
    facing the ray, and the kind (Hit values). ``dirs`` must be unit vectors."""
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    dirs = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    n = len(origins)
    rng = np.full(n, np.inf)
    normal = np.zeros((n, 3))
    kind = np.zeros(n, dtype=np.int8)
    surf = plan.surfaces()
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, min(n, lo + _CHUNK))
        o, d = origins[sl], dirs[sl]
        r_best, idx = _cast_vertical(surf.vertical, o, d)
        e = surf.vertical.ends[idx, 1] - surf.vertical.ends[idx, 0]
        n_best = np.column_stack([e[:, 1], -e[:, 0], np.zeros(len(o))])
        k_best = np.where(np.isfinite(r_best), surf.vertical.kind[idx], Hit.NONE).astype(np.int8)
        for face in surf.planar:
            r = _cast_planar(face, o, d)
            take = r < r_best
            gx, gy = face.region.slope
            r_best = np.where(take, r, r_best)
            n_best[take] = (-gx, -gy, 1.0)
            k_best[take] = face.kind
        if objects:
            r, nb = _cast_boxes(objects, o, d)
            take = r < r_best
            r_best = np.where(take, r, r_best)
            n_best[take] = nb[take]
            k_best[take] = Hit.OBJECT
        n_best /= np.maximum(np.linalg.norm(n_best, axis=1, keepdims=True), _EPS)
        flip = np.einsum("ij,ij->i", n_best, d) > 0
        n_best[flip] *= -1
        rng[sl], normal[sl], kind[sl] = r_best, n_best, k_best
    return rng, normal, kind


# --- distances -------------------------------------------------------------------------


def _distance_vertical(faces: VerticalFaces, p: F64) -> tuple[F64, NDArray[np.int64]]:
    dxy_sq = _segment_distance_sq(p[:, :2], faces.ends[:, 0], faces.ends[:, 1])
    dz = np.maximum(np.maximum(faces.z_lo - p[:, 2:3], p[:, 2:3] - faces.z_hi), 0.0)
    dist_sq = dxy_sq + dz * dz
    idx = np.argmin(dist_sq, axis=1)
    return np.sqrt(dist_sq[np.arange(len(p)), idx]), idx


def _distance_planar(face: PlanarFace, p: F64) -> F64:
    """Perpendicular distance inside the polygon; to its nearest boundary point outside."""
    r = face.region
    poly = r.polygon
    dz = p[:, 2] - r.height(p[:, :2])
    inside = points_in_polygon(p[:, :2], poly)
    perp = np.abs(dz) / np.sqrt(1.0 + r.slope[0] ** 2 + r.slope[1] ** 2)
    edge_sq = _segment_distance_sq(p[:, :2], *_edges(poly)).min(axis=1)
    return np.where(inside, perp, np.sqrt(edge_sq + dz * dz))


def _distance_boxes(boxes: Sequence[Box], p: F64) -> F64:
    best = np.full(len(p), np.inf)
    for box in boxes:
        c, s = np.cos(np.radians(box.yaw_deg)), np.sin(np.radians(box.yaw_deg))
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        q = np.abs((p - np.asarray(box.center)) @ rot) - np.asarray(box.size) / 2
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        best = np.minimum(best, outside + np.abs(inside))
    return best


def distance(plan: FloorPlan, points: F64, objects: Sequence[Box] | None = None) -> tuple[F64, I8]:
    """Unsigned distance (m) from each point (N, 3) to the nearest surface, and its kind."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(points)
    dist = np.full(n, np.inf)
    kind = np.zeros(n, dtype=np.int8)
    surf = plan.surfaces()
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, min(n, lo + _CHUNK))
        p = points[sl]
        d_best, idx = _distance_vertical(surf.vertical, p)
        k_best = surf.vertical.kind[idx].astype(np.int8)
        candidates = [(_distance_planar(f, p), f.kind) for f in surf.planar]
        if objects:
            candidates.append((_distance_boxes(objects, p), Hit.OBJECT))
        for d, k in candidates:
            take = d < d_best
            d_best = np.where(take, d, d_best)
            k_best[take] = k
        dist[sl], kind[sl] = d_best, k_best
    return dist, kind
