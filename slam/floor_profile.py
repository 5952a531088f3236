"""The floor under the beam, as a height profile along the path, and its segmentation.

Footprints: every OK ray pitched down whose point lies well below the beam origin is a
sample of the floor height ``z`` at its footprint. Its position along the path is ``s``:
the arc length of the head's smoothed horizontal track at the ray's time plus the
footprint's horizontal reach along that track's direction. So a head nodding back and
forth over one edge puts every crossing at the same ``s`` (the arc length of the
footprint's own track would grow with every nod), and ``s`` orders the floor as the
wearer meets it.

Segmentation: the floor is piecewise linear in ``s`` (level floor, treads, ramps), with
a jump at every step. Optimal partitioning by PELT (Killick et al. 2012) on weighted
least-squares line fits, with the chi-square cost of each segment at the known noise
(the lidar's sigma projected on z, inflated by the scatter the data actually shows) and
a BIC-like penalty per change (three parameters: the change's place, a level, a slope,
each worth log n). The footprints are first gathered in bins of ``bin_m`` along ``s``
(sufficient statistics, exact for the fits), so the dynamic programme runs over bins.
A change is a step only when the jump between the two segments' fits at their boundary
is above a minimum height and significant against its own standard error; a change of
slope without a jump (the ends of a ramp) is not. Rays far off their segment's fit
(outliers, the riser of a step up) are dropped and the profile segmented again.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d, median_filter

from slam.config import StepSettings
from slam.mapper import RayPoints
from slam.trajectory import Trajectory

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_PATH_SMOOTH_S = 1.0  # the head's track smoothed over the sway and bob (one stride)
_MOVING_M_S = 0.2  # slower than this, the track's direction is held from before
_FLOOR_WINDOW = 101  # rays in the running median that finds the floor level
_MAD_TO_SIGMA = 1.4826
_ROUNDS = 3  # segmentations: on the running floor level, then twice on the fits
_MAX_RISER_RUN_M = 0.3  # a steeper stretch between two floors this short is a riser
_LOCAL_M = 1.5  # a step's height from the floor this near its edge on either side
_WALL_REACH = 1  # segments either side a wall is compared with (a stair is two risers in two)


@dataclass(frozen=True)
class Footprints:
    """Floor samples ordered by ``s``; ``ray`` indexes the RayPoints they came from."""

    ray: I64
    t: F64
    origin: F64  # (N, 3) beam origin
    direction: F64  # (N, 3) unit beam direction
    xy: F64  # (N, 2) footprint
    z: F64  # floor height: the measured point's z, m
    s: F64  # along the path, m
    sigma: F64  # noise of z from the lidar alone, m

    def __len__(self) -> int:
        return len(self.t)

    def subset(self, keep: NDArray[np.bool_] | I64) -> Footprints:
        f = (self.ray, self.t, self.origin, self.direction, self.xy, self.z, self.s, self.sigma)
        return Footprints(*(a[keep] for a in f))

    def placed(self, level: F64, path: Path) -> Footprints:
        """The footprints placed where each beam meets the floor ``level`` near it, and
        ordered again. Range noise moves a point along its beam, i.e. along the path as
        much as up or down, which tilts every cluster of footprints into a false slope;
        the height keeps the measured point's z."""
        reach = (level - self.origin[:, 2]) / self.direction[:, 2]
        xy = self.origin[:, :2] + reach[:, None] * self.direction[:, :2]
        s = path.coordinate(self.t, xy)
        moved = Footprints(self.ray, self.t, self.origin, self.direction, xy, self.z, s, self.sigma)
        return moved.subset(np.argsort(s, kind="stable"))


@dataclass(frozen=True)
class Path:
    """The head's horizontal track, smoothed over a stride: arc length and direction of
    travel at the trajectory's times."""

    t: F64
    arc: F64
    xy: F64
    direction: F64  # (N, 2) unit, held while standing

    @classmethod
    def of(cls, trajectory: Trajectory) -> Path:
        tt = trajectory.t
        if len(tt) < 2:
            return cls(tt, np.zeros(len(tt)), trajectory.position[:, :2], np.tile([1.0, 0.0], (len(tt), 1)))
        dt = float(np.median(np.diff(tt)))
        xy = gaussian_filter1d(
            trajectory.position[:, :2], _PATH_SMOOTH_S / max(dt, 1e-6), axis=0, mode="nearest"
        )
        step = np.diff(xy, axis=0)
        length = np.hypot(step[:, 0], step[:, 1])
        arc = np.concatenate([[0.0], np.cumsum(length)])
        direction = _held_direction(step, length, dt, trajectory)
        return cls(tt, arc, xy, np.vstack([direction, direction[-1:]]))

    def direction_at(self, t: F64) -> F64:
        u = np.column_stack([np.interp(t, self.t, self.direction[:, k]) for k in range(2)])
        return u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)

    def coordinate(self, t: F64, xy: F64) -> F64:
        """Along-path position of points ``xy`` seen at times ``t``: the head track's arc
        length then, plus their reach along the track's direction."""
        head = np.column_stack([np.interp(t, self.t, self.xy[:, k]) for k in range(2)])
        reach = np.einsum("ij,ij->i", xy - head, self.direction_at(t))
        return np.interp(t, self.t, self.arc) + reach


def _held_direction(step: F64, length: F64, dt: float, trajectory: Trajectory) -> F64:
    """Unit direction of travel per track interval; while (nearly) still, the last
    direction of travel, and before any travel the IMU's heading."""
    moving = length > _MOVING_M_S * dt
    yaw = trajectory.yaw()[1:]
    heading = np.column_stack([np.cos(yaw), np.sin(yaw)])
    unit = np.where(moving[:, None], step / np.maximum(length, 1e-12)[:, None], heading)
    if not moving.any():
        return unit
    last = np.maximum.accumulate(np.where(moving, np.arange(len(moving)), -1))
    held = last >= 0
    unit[held] = unit[last[held]]
    return unit


def floor_footprints(
    rays: RayPoints, path: Path, sigma_m: float, sigma_per_m: float, settings: StepSettings
) -> Footprints:
    """The floor samples among ``rays``: pointing down by ``min_depression_deg`` and
    ahead, within ``max_heading_deg`` of the direction of travel (a head sweeping
    sideways while standing looks at floor off the path), hitting at least
    ``min_drop_m`` below the beam origin and within ``max_riser_m`` of the running floor
    level (a wall ahead is not floor). ``sigma_m + sigma_per_m * range``: the lidar's noise."""
    st = settings
    down = rays.direction[:, 2] < -np.sin(np.radians(st.min_depression_deg))
    keep = down & (rays.origin[:, 2] - rays.point[:, 2] > st.min_drop_m)
    beam = rays.direction[:, :2] / np.maximum(
        np.linalg.norm(rays.direction[:, :2], axis=1, keepdims=True), 1e-12
    )
    ahead = np.einsum("ij,ij->i", beam, path.direction_at(rays.t))
    keep &= ahead > np.cos(np.radians(st.max_heading_deg))
    idx = np.flatnonzero(keep)
    sigma = (sigma_m + sigma_per_m * rays.range[idx]) * np.abs(rays.direction[idx, 2])
    xy = rays.point[idx, :2]
    fp = Footprints(
        idx,
        rays.t[idx],
        rays.origin[idx],
        rays.direction[idx],
        xy,
        rays.point[idx, 2],
        path.coordinate(rays.t[idx], xy),
        sigma,
    )
    if len(fp) < 3:
        return fp.subset(np.argsort(fp.s, kind="stable"))
    # The floor level nearby, a running median over rays in time order (rays in time
    # are in order: ``idx`` ascends): far from it is a wall ahead or an outlier, not
    # floor. Neighbours in s would not do: their range noise, which spreads them along
    # s, is what they share.
    level = median_filter(fp.z, size=min(_FLOOR_WINDOW, len(fp)), mode="nearest")
    near = np.abs(fp.z - level) < st.max_riser_m
    return fp.subset(near).placed(level[near], path)


@dataclass(frozen=True)
class Segment:
    """A stretch of floor ``s0 <= s < s1``: z = level + slope (s - centre)."""

    s0: float
    s1: float
    centre: float  # weighted mean s of its footprints
    level: float  # fitted z at the centre
    slope: float  # dz/ds (0 when not significant)
    var_level: float  # variances of level and slope (m², -)
    var_slope: float
    n: int
    n_above: int = 0  # rays set aside within its span that lie well above it
    wall: bool = False  # higher than a riser over the floor next to it: a wall ahead

    def is_floor(self, max_slope: float) -> bool:
        """Floor: not too steep, not a wall, and fewer of the rays in its span well above
        it than on it (where a wall ahead meets the floor, the few rays near the wall's
        foot fit a level, the many above them do not)."""
        return abs(self.slope) <= max_slope and self.n_above <= self.n and not self.wall

    def at(self, s: float | F64) -> float | F64:
        return self.level + self.slope * (np.asarray(s) - self.centre)

    def var_at(self, s: float) -> float:
        return self.var_level + self.var_slope * (s - self.centre) ** 2


@dataclass(frozen=True)
class Change:
    """The floor's change between floor segments ``before`` and ``after``: neighbours,
    or either side of a short stretch too steep for floor (the rays on a riser's face).
    ``s`` is the edge: where the floor before it ends (the lower floor at a riser's
    foot, the higher one before the shadow beyond a step down)."""

    before: int
    after: int
    s: float
    jump: float  # z after minus z before, m
    se: float  # standard error of the jump, m
    is_step: bool


_LocalFit = Callable[[int, float], "Segment"]


@dataclass(frozen=True)
class Profile:
    footprints: Footprints  # those kept (outliers dropped)
    segment_of: I64  # per footprint
    segments: list[Segment]
    changes: list[Change]
    noise_scale: float  # scatter of the data over the lidar's own sigma
    outliers: Footprints  # footprints dropped as off their segment (risers among them)

    @property
    def steps(self) -> list[Change]:
        return [c for c in self.changes if c.is_step]


def _sums(bins: I64, nbins: int, w: F64, x: F64, y: F64) -> F64:
    """Cumulative weighted sums (nbins + 1, 6): W, Sx, Sy, Sxx, Sxy, Syy, plus counts."""
    cols = [w, w * x, w * y, w * x * x, w * x * y, w * y * y, np.ones_like(w)]
    table = np.column_stack([np.bincount(bins, c, minlength=nbins) for c in cols])
    return np.vstack([np.zeros((1, table.shape[1])), np.cumsum(table, axis=0)])


def _line_cost(S: F64) -> F64:
    """Weighted residual sum of squares of the line fit of each row of sums."""
    W, Sx, Sy, Sxx, Sxy, Syy = (S[..., k] for k in range(6))
    Wp = np.maximum(W, 1e-300)
    cxx = Sxx - Sx * Sx / Wp
    cxy = Sxy - Sx * Sy / Wp
    cyy = Syy - Sy * Sy / Wp
    slope_part = np.where(cxx > 1e-12 * np.maximum(Sxx, 1e-300), cxy * cxy / np.maximum(cxx, 1e-300), 0.0)
    return np.maximum(cyy - slope_part, 0.0)


def pelt(cum: F64, min_bins: int, min_count: int, penalty: float) -> I64:
    """Optimal partition of the bins (PELT, pruned exactly): the start bin of every
    segment after the first. ``cum`` holds the cumulative sums of ``_sums``."""
    nb = len(cum) - 1
    best = np.full(nb + 1, np.inf)
    best[0] = -penalty
    prev = np.zeros(nb + 1, dtype=np.int64)
    candidates = np.array([0], dtype=np.int64)
    for end in range(min_bins, nb + 1):
        seg = cum[end] - cum[candidates]
        ok = (end - candidates >= min_bins) & (seg[:, 6] >= min_count)
        total = best[candidates] + _line_cost(seg) + penalty
        total = np.where(ok, total, np.inf)
        j = int(np.argmin(total))
        if np.isfinite(total[j]):
            best[end], prev[end] = total[j], candidates[j]
        # prune: a start that already costs more than the best split here never wins
        reachable = np.isfinite(best[candidates])
        keep = reachable & (~ok | (best[candidates] + _line_cost(seg) <= best[end]))
        candidates = np.append(candidates[keep], end - min_bins + 1)
    if not np.isfinite(best[nb]):
        return np.zeros(0, dtype=np.int64)
    cuts = []
    k = nb
    while k > 0:
        k = int(prev[k])
        if k > 0:
            cuts.append(k)
    return np.array(cuts[::-1], dtype=np.int64)


def _fit(s: F64, z: F64, w: F64, scale2: float, slope_t: float, s0: float, s1: float) -> Segment:
    W = w.sum()
    c = float((w * s).sum() / W)
    level = float((w * z).sum() / W)
    sxx = float((w * (s - c) ** 2).sum())
    slope, var_slope = 0.0, 0.0
    if sxx > 0:
        b = float((w * (s - c) * (z - level)).sum() / sxx)
        if abs(b) > slope_t * np.sqrt(scale2 / sxx):
            slope, var_slope = b, scale2 / sxx
    return Segment(s0, s1, c, level, slope, scale2 / W, var_slope, len(s))


def _noise_scale(fp: Footprints) -> float:
    """Scatter of neighbouring footprints over their lidar sigma (>= 1): trajectory
    errors and anything else the lidar's own sigma leaves out."""
    if len(fp) < 10:
        return 1.0
    d = np.diff(fp.z) / np.hypot(fp.sigma[1:], fp.sigma[:-1])
    return max(1.0, _MAD_TO_SIGMA * float(np.median(np.abs(d - np.median(d)))))


def _partition(fp: Footprints, scale: float, st: StepSettings) -> tuple[I64, list[Segment]]:
    s0 = fp.s[0]
    nbins = int((fp.s[-1] - s0) // st.bin_m) + 1
    bins = np.minimum(((fp.s - s0) // st.bin_m).astype(np.int64), nbins - 1)
    w = 1.0 / (scale * fp.sigma) ** 2
    cum = _sums(bins, nbins, w, fp.s - s0, fp.z - np.median(fp.z))
    penalty = st.penalty_scale * 3.0 * np.log(max(len(fp), 2))
    min_bins = max(1, round(st.min_segment_m / st.bin_m))
    cuts = pelt(cum, min_bins, st.min_segment_rays, penalty)
    starts = np.concatenate([[0], np.searchsorted(bins, cuts, side="left"), [len(fp)]])
    segment_of = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    inner = starts[1:-1]
    # a boundary lies halfway between the last footprint before it and the first after
    edges = np.concatenate([[fp.s[0]], 0.5 * (fp.s[inner - 1] + fp.s[inner]), [fp.s[-1]]])
    w = 1.0 / fp.sigma**2
    segments = [
        _fit(fp.s[a:b], fp.z[a:b], w[a:b], scale**2, st.slope_significance, edges[k], edges[k + 1])
        for k, (a, b) in enumerate(itertools.pairwise(starts))
    ]
    return segment_of, segments


def _changes(segments: list[Segment], st: StepSettings, local: _LocalFit | None = None) -> list[Change]:
    """The jump between each two floor segments in a row. A kink (two fits that meet
    within ``kink_m`` of the edge, as at the ends of a ramp, whose boundary PELT places
    only roughly) is no step: the smallest gap between the fits near the edge is what
    is tested. With ``local``, each side is fitted again on its footprints within
    ``_LOCAL_M`` of the edge: a long segment's slope (the trajectory's drift of a few mm
    over metres) extrapolated to the edge would make or hide a centimetre there."""
    floor = [k for k, g in enumerate(segments) if g.is_floor(st.max_slope)]
    floor = [k for i, k in enumerate(floor) if not _on_edge(segments, floor, i)]
    out = []
    for i, j in itertools.pairwise(floor):
        a, b = segments[i], segments[j]
        if b.s0 - a.s1 > _MAX_RISER_RUN_M:
            continue  # floor on either side of something else (a wall, a gap): no edge
        s = a.s1
        if local is not None:
            a, b = local(i, s), local(j, s)
        jump = float(b.at(s) - a.at(s))
        se = float(np.sqrt(a.var_at(s) + b.var_at(s)))
        near = np.array([s - st.kink_m, s + st.kink_m])
        gaps = b.at(near) - a.at(near)
        gap = 0.0 if gaps[0] * gaps[1] <= 0 else float(np.min(np.abs(gaps)))
        out.append(Change(i, j, s, jump, se, gap >= st.min_step_m and gap >= st.significance * se))
    return out


def _on_edge(segments: list[Segment], floor: list[int], i: int) -> bool:
    """Whether floor segment ``floor[i]`` is a short stretch (under ``_MAX_RISER_RUN_M``)
    between two floor segments and between their heights: the footprints at an edge (the
    top of a riser, the first of the lower floor past a step's shadow), which would split
    one step into two smaller ones."""
    if i == 0 or i == len(floor) - 1:
        return False
    a, g, b = segments[floor[i - 1]], segments[floor[i]], segments[floor[i + 1]]
    if g.s1 - g.s0 >= _MAX_RISER_RUN_M:
        return False
    before, after = g.level - a.at(g.s0), b.at(g.s1) - g.level
    return bool(before * after > 0)


def _fitted(segments: list[Segment], segment_of: I64, s: F64) -> F64:
    level, slope, centre = (np.array([getattr(g, f) for g in segments]) for f in ("level", "slope", "centre"))
    return level[segment_of] + slope[segment_of] * (s - centre[segment_of])


def segment_profile(fp: Footprints, path: Path | Trajectory, settings: StepSettings) -> Profile:
    """Segments and changes of the floor profile (footprints ordered by ``s``). Each
    round places the footprints on the previous round's fits, sets aside the rays far
    off them and those of segments too steep to be floor (a riser's face, a wall ahead),
    and segments the rest again."""
    st = settings
    path = path if isinstance(path, Path) else Path.of(path)
    dropped = [fp.subset(np.zeros(len(fp), dtype=bool))]
    scale = 1.0
    segment_of, segments = np.zeros(len(fp), dtype=np.int64), []
    for round_ in range(_ROUNDS):
        if round_:
            fp = fp.placed(_nearest_fit(segments, fp), path)
            k = segment_index(segments, fp.s)
            steep = np.array([not g.is_floor(st.max_slope) for g in segments])[k]
            off = steep | (np.abs(fp.z - _fitted(segments, k, fp.s)) > st.outlier_sigmas * scale * fp.sigma)
            if np.count_nonzero(~off) < 2 * st.min_segment_rays:
                break
            dropped.append(fp.subset(off))
            fp = fp.subset(~off)
        if len(fp) < 2 * st.min_segment_rays:
            break
        scale = _noise_scale(fp)
        segment_of, segments = _partition(fp, scale, st)
    outliers = _concat(dropped)
    if segments:
        k = segment_index(segments, outliers.s)
        above = outliers.z - _fitted(segments, k, outliers.s) > st.outlier_sigmas * scale * outliers.sigma
        n_above = np.bincount(k[above], minlength=len(segments))
        wall = _walls(segments, st.max_riser_m)
        segments = [
            replace(g, n_above=int(n), wall=bool(w)) for g, n, w in zip(segments, n_above, wall, strict=True)
        ]

    def local(k: int, edge: float) -> Segment:
        g = segments[k]
        mine = (segment_of == k) & (np.abs(fp.s - edge) < _LOCAL_M)
        if np.count_nonzero(mine) < st.min_segment_rays:
            return g
        w = 1.0 / fp.sigma[mine] ** 2
        return _fit(fp.s[mine], fp.z[mine], w, scale**2, st.slope_significance, g.s0, g.s1)

    return Profile(fp, segment_of, segments, _changes(segments, st, local), scale, outliers)


def _walls(segments: list[Segment], max_riser_m: float) -> NDArray[np.bool_]:
    """Segments higher than a riser over the lowest within ``_WALL_REACH`` segments on
    either side: a wall ahead the beam met for a second or more, which the running floor
    level followed (at the end of a corridor, before a turn)."""
    level = np.array([g.level for g in segments])
    pad = np.pad(level, _WALL_REACH, mode="edge")
    lowest = np.min([pad[k : k + len(level)] for k in range(2 * _WALL_REACH + 1)], axis=0)
    return level - lowest > max_riser_m


def _nearest_fit(segments: list[Segment], fp: Footprints) -> F64:
    """Per footprint, the fit of its segment or of a neighbour, whichever is nearest its
    z: near an edge the noise along the beam may have put it on the wrong side."""
    k = segment_index(segments, fp.s)
    last = len(segments) - 1
    fits = np.stack([_fitted(segments, np.clip(k + d, 0, last), fp.s) for d in (-1, 0, 1)])
    return fits[np.argmin(np.abs(fits - fp.z), axis=0), np.arange(len(fp))]


def segment_index(segments: list[Segment], s: F64) -> I64:
    """The segment each along-path position ``s`` falls in (the first or last beyond them)."""
    bounds = np.array([g.s0 for g in segments[1:]])
    return np.searchsorted(bounds, s, side="right").astype(np.int64)


def _concat(parts: list[Footprints]) -> Footprints:
    fields = ("ray", "t", "origin", "direction", "xy", "z", "s", "sigma")
    return Footprints(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields))
