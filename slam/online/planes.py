"""The surfaces seen so far, as they are found, grown, merged and retired while a walk
goes on.

Rays near no known plane collect in a bounded pool; every so often the pool is segmented
(slam.surfaces.find_planes: level or plumb planes spanning an area) and a plane that the
beams meet head-on enough (not the plane the beam itself sweeps) becomes a new landmark.
A level head sweep draws each wall as a band at eye height, too thin for a plane (and
the sweep's own plane holds every beam): the level beams' points seen from above make
lines (slam.wall_lines), each a plumb wall, held plumb from the start.
A plane's extent (the box of its points, with a margin) limits which rays may be tied to
it, so that two collinear walls far apart stay apart. Planes unseen for a
while are retired (the smoother marginalises them) and come back as a new landmark with
a prior at their last estimate when rays meet them again; two landmarks that converge
onto one plane are merged (the one with less support retires and points to the other).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from slam.online.floor_slope import FloorAhead
from slam.surfaces import associate, classify, find_planes, same_plane, tilt_deg
from slam.wall_lines import LineSettings, wall_segments

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
# A plane this near level is a floor (or a ceiling): the same one all along the path,
# its extent's margin wide enough to reach round a corner (its height tells it from a
# step's).
LEVEL_NORMAL_Z = 0.9
# Two level floors closer than this are one (a step is higher); a floor found in the
# pool missed every known one by the association gate, so it is a new one even nearer
# than same_plane's 5 cm (walk_steps' 10 cm step up read 3.6 cm there, and was merged).
FLOOR_SAME_M = 0.008
# A ramp is one plane with another floor or ramp only when they slope this alike.
RAMP_SAME_DEG = 0.5
# A plane found with this share of its points or more within same_plane's offset of a
# known one is that one's rays, pooled before it was found and placed a few centimetres
# off, not a surface: demo seed 7's wall, its copy turned 6 deg (88 % of its points 3-5
# cm off the wall) took the gyro's z scale to 2.6 % (true -0.04 %), the map 1.62x the batch's.
KNOWN_SHARE = 0.5
KNOWN_NEAR_M = 0.05


def _upward(model: F64) -> F64:
    """A mostly horizontal plane with its normal up: a floor's height over it is then
    ``n.p + d`` (slam.factors.walking.HeadHeightPriors)."""
    return -model if model[2] < -0.5 else model.copy()


@dataclass
class PlaneSettings:
    gate_m: float = 0.10  # association gate (point to plane)
    extent_margin_m: float = 0.75
    # A level plane's: the beam lands 2-3 m ahead, beside the corridor just walked after a
    # turn; unbounded, the floor above a stair took rays at the foot of a far wall at its
    # height, and the head rose 0.35 m (walk_stair_down seed 1).
    level_margin_m: float = 3.0
    fit_distance_m: float = 0.03
    min_points: int = 150
    min_spread_m: float = 0.15
    min_incidence_cos: float = 0.3  # median |n.u| of the beams that found it
    # A plane of the pool's RANSAC: its points in the longest run along it without a gap
    # over max_gap_m (_longest_run: a slice's run is one stripe, too narrow to be a wall;
    # a wall beside a wide doorway keeps one side), and within max_tilt_deg of level or
    # plumb (slam.surfaces allows 10 deg over a whole walk). A pitch sweep at one yaw
    # draws a plumb stripe on each surface it meets, and a plumb plane through stripes on
    # two walls meeting at a corner was a wall (sweep_then_walk seed 4's first, 38 deg
    # off the room's, found at 4.1 s with 1287 points in two clusters 3.6 m apart;
    # sweep_t seed 1's at 4.1 s, two clusters 2.0 m apart): it took the gyro's z scale to
    # -4.2 per mille at 5 s (true +4.9), and sweep_t seed 1's to +28 (true -1.3), whose
    # map came out 2.7x the batch's. Walls found whole leave gaps of 0.02-0.2 m. Without
    # the tilt bound, sweep_u seed 1 took a slice 8.7 deg from plumb at 11.3 s instead
    # (the map 1.02 -> 2.21x the batch's); sweep_t seed 1's slices leaned 3.3-6.4 deg.
    max_gap_m: float = 1.0
    max_tilt_deg: float = 3.0
    pool_size: int = 4000
    keep_s: float = 15.0  # unseen this long: retired
    # Walking sees the floor as a strip along the path, too narrow for find_planes: a
    # level floor is taken from the floor-like rays' heights alone (beams this far down,
    # points this far below the beam origin, spread this far along the path).
    floor_depression_deg: float = 5.0
    floor_drop_m: float = 0.5
    # The first floor, with none known yet to find it beside, this far below the beam
    # origin (an eye height less a crouch): a head sweep's beams meet a wall at one
    # height for seconds, and that band, 0.6-0.9 m down, was taken for the floor
    # (sweep_then_walk seed 1), its eye height 0.8 m.
    first_floor_drop_m: float = 1.0
    floor_span_m: float = 0.5
    # ... among the pool's rays of the last floor_recent_s (older ones were placed at an
    # older estimate, and a floor found in them mixed the walk's heights), and within
    # floor_riser_m of the floor under the wearer (higher is a wall ahead, not floor).
    floor_recent_s: float = 1.0
    floor_riser_m: float = 0.3
    # A level plane's rays: within this range residual (3 cm in height at the walks'
    # 37 deg): the foot of a riser within the wider gate, tied to the floor below, lifted
    # it and the head with it under the level prior (a false step down on walk_steps).
    floor_gate_m: float = 0.05
    # While walking, the rays of the last agree_s that met no plane, or a settled wall,
    # tie this interval's free rays to that wall when at least agree_rays of them over
    # agree_span_s lie within agree_max_m of it and agree on their offset (its median
    # absolute deviation within agree_mad_m; each ray within agree_tol_m of the median):
    # the head that trails its true position along the path by 0.2 m puts one wall's rays
    # all 0.2 m short of it, beyond the gate (sweep_then_walk seed 4 at 36-37 s), where a
    # wider gate took single rays that were on no wall.
    agree_s: float = 0.2
    agree_span_s: float = 0.1
    agree_rays: int = 30
    agree_max_m: float = 0.4
    agree_mad_m: float = 0.02
    agree_tol_m: float = 0.05
    # A level sweep's walls: lines among the points of beams this near level and this
    # near the beam's height (not a ceiling far down a corridor), from a sample of this
    # many of them (the Hough transform's cost grows with the points). seed 3's sweeps
    # are level for their first 10-14 s: no plane of an area until then.
    wall_beam_deg: float = 10.0
    wall_band_m: float = 0.3
    wall_sample: int = 1500
    wall_line: LineSettings = field(
        default_factory=lambda: LineSettings(
            tol_m=0.03,
            angle_step_deg=1.0,
            min_points=150,
            min_length_m=1.0,
            max_gap_m=0.3,
            snap_deg=0.0,
            join_m=0.0,
        )
    )


@dataclass
class PlaneTrack:
    ident: int  # stable: the index among all tracks (labels refer to it)
    key: int  # the landmark key now in the smoother (a new one after each return)
    model: F64  # (4,) latest estimate, unit normal
    lo: F64
    hi: F64
    support: int = 0
    z_sum: float = 0.0
    eye_sum: float = 0.0
    last_seen: float = 0.0
    active: bool = True
    alias: int = -1  # merged into this track
    leveled: bool = False  # its current landmark has its level (or plumb) prior
    dropped: bool = False  # smoothed away from level and plumb: no landmark after all
    plumb: bool = False  # a wall from a level sweep's line: its tilt is the prior's alone
    level: bool = False  # a floor from the floor rays' heights: level from the start
    ramp: bool = False  # a floor sloped along the path (slam.online.floor_slope): never level
    # Where a floor ends, the floor found ahead of it begins: no point beyond ``end_at``
    # along ``end_along`` is on it (else the rays up a ramp stay on the floor before it).
    end_along: F64 = field(default_factory=lambda: np.zeros(2))
    end_at: float = np.inf
    found: F64 | None = None  # the pool's points that found it, until its landmark holds them
    # The beam origins of its rays: how many more were in front of it (n.o + d > 0) than
    # behind. A wall has two faces a thickness apart: the far one, met from a corridor
    # behind it, is no ray of the near one's (PlaneMap.associate within the gate for a
    # thin wall, PlaneMap.agree beyond it for a thick one).
    side: int = 0


@dataclass
class PlaneMap:
    settings: PlaneSettings
    key_of: object  # callable int -> gtsam key of a landmark number
    tracks: list[PlaneTrack] = field(default_factory=list)
    _n_keys: int = 0
    _pool_org: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    _pool_dir: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    _pool_rng: F64 = field(default_factory=lambda: np.zeros(0))
    _pool_t: F64 = field(default_factory=lambda: np.zeros(0))
    created: int = 0
    merged: int = 0
    returned: int = 0
    dropped: int = 0

    def new_key(self) -> int:
        """A plane landmark key no track or other plane has had."""
        self._n_keys += 1
        return int(self.key_of(self._n_keys - 1))  # type: ignore[operator]

    def models(self) -> F64:
        return np.array([tr.model for tr in self.tracks]).reshape(-1, 4)

    def associate(self, origin: F64, direction: F64, ranges: F64) -> I64:
        """Per ray, the track it belongs to (-1: none); merged tracks map to survivors."""
        if not self.tracks:
            return np.full(len(ranges), -1, dtype=np.int64)
        models = self.models()
        level = np.abs(models[:, 2]) > LEVEL_NORMAL_Z
        lo = np.array([tr.lo for tr in self.tracks])
        hi = np.array([tr.hi for tr in self.tracks])
        which, residual = associate(
            origin,
            direction,
            ranges,
            models,
            self.settings.gate_m,
            self._at_height(origin, direction, ranges, models, level, lo[:, :2], hi[:, :2])
            & self._from_side(origin, np.arange(len(self.tracks))),
        )
        wide = ~(np.abs(residual) <= self.settings.floor_gate_m)  # NaN: on none
        which[(which >= 0) & level[np.maximum(which, 0)] & wide] = -1
        hit = which >= 0
        if np.any(hit):
            points = origin[hit] + ranges[hit, None] * direction[hit]
            margin = np.where(level, self.settings.level_margin_m, self.settings.extent_margin_m)[:, None]
            w = which[hit]
            inside = np.all((points >= lo[w] - margin[w]) & (points <= hi[w] + margin[w]), axis=1)
            along = np.array([tr.end_along for tr in self.tracks])
            end = np.array([tr.end_at for tr in self.tracks])
            inside &= np.einsum("ij,ij->i", points[:, :2], along[w]) <= end[w]
            which[np.flatnonzero(hit)[~inside]] = -1
        dropped = np.array([tr.dropped for tr in self.tracks])
        which[(which >= 0) & dropped[np.maximum(which, 0)]] = -1
        return np.where(which >= 0, self.roots()[np.maximum(which, 0)], -1)

    def settled_walls(self) -> I64:
        """The active walls held plumb (their rays settled them, or a level sweep's line)."""
        return np.array(
            [j for j, tr in enumerate(self.tracks) if tr.active and tr.leveled and abs(tr.model[2]) < 0.5],
            dtype=np.int64,
        )

    def agree(
        self, origin: F64, direction: F64, ranges: F64, t: F64, which: I64, new: NDArray[np.bool_]
    ) -> I64:
        """``which`` with the ``new`` free rays tied to the settled wall that the recent rays
        (beams at the current estimate, times ``t``; ``which`` their tracks) agree they are
        off by one offset (PlaneSettings.agree_*), their beams from the side its rays came
        from (PlaneTrack.side)."""
        s = self.settings
        idx = self.settled_walls()
        if not len(idx) or not np.any(new & (which < 0)):
            return which
        models = self.models()[idx]
        lo = np.array([self.tracks[j].lo for j in idx]) - s.extent_margin_m
        hi = np.array([self.tracks[j].hi for j in idx]) + s.extent_margin_m
        points = origin + ranges[:, None] * direction
        offset = points @ models[:, :3].T + models[:, 3]
        inside = np.all((points[:, None] >= lo) & (points[:, None] <= hi), axis=2)
        near = inside & (np.abs(offset) <= s.agree_max_m) & ((which[:, None] < 0) | (which[:, None] == idx))
        chosen, _ = associate(origin, direction, ranges, models, np.inf, near & self._from_side(origin, idx))
        out = which.copy()
        for w in np.unique(chosen[new & (which < 0) & (chosen >= 0)]):
            on = chosen == w
            off = offset[on, w]
            median = float(np.median(off))
            if (
                np.count_nonzero(on) < s.agree_rays
                or np.ptp(t[on]) < s.agree_span_s
                or np.median(np.abs(off - median)) > s.agree_mad_m
            ):
                continue
            out[new & (which < 0) & on & (np.abs(offset[:, w] - median) <= s.agree_tol_m)] = idx[w]
        return out

    def _from_side(self, origin: F64, idx: I64) -> NDArray[np.bool_]:
        """Rays x tracks ``idx``: the beam origin on the side the track's rays came from
        (either, before it has any)."""
        models = self.models()[idx]
        side = np.sign([self.tracks[j].side for j in idx])
        return (side == 0) | (np.sign(origin @ models[:, :3].T + models[:, 3]) == side)

    def _at_height(
        self,
        origin: F64,
        direction: F64,
        ranges: F64,
        models: F64,
        level: NDArray[np.bool_],
        lo: F64,
        hi: F64,
    ) -> NDArray[np.bool_]:
        """Rays x tracks: the tracks a ray may meet. Beyond a level plane's points, only
        at its height where they end, not at its tilt carried on: a tread's landmark
        tilted by half a degree met the floor 4 m past its points at the floor's height,
        took its rays, each one carrying its extent on, tilted further under them, and
        the head slid 2 m ahead (walk_steps seed 5 with the first floor held level)."""
        points = origin + ranges[:, None] * direction
        edge = np.clip(points[:, None, :2], lo, hi)
        nz = np.where(level, models[:, 2], 1.0)
        z_edge = -(models[:, 3] + np.einsum("pij,ij->pi", edge, models[:, :2])) / nz
        with np.errstate(divide="ignore", invalid="ignore"):
            off = ranges[:, None] - (z_edge - origin[:, None, 2]) / direction[:, None, 2]
        return ~level | (np.abs(off) <= self.settings.floor_gate_m)

    def observe(self, which: I64, origin: F64, points: F64, t: float, eye_z: float) -> None:
        """Grow the tracks ``which`` (>= 0) by their rays (beam ``origin``, ``points``)."""
        hit = which >= 0
        for j in np.unique(which[hit]):
            pts = points[which == j]
            tr = self.tracks[j]
            tr.side += int(np.sign(origin[which == j] @ tr.model[:3] + tr.model[3]).sum())
            tr.lo = np.minimum(tr.lo, pts.min(axis=0))
            tr.hi = np.maximum(tr.hi, pts.max(axis=0))
            tr.support += len(pts)
            tr.z_sum += float(pts[:, 2].sum())
            tr.eye_sum += eye_z * len(pts)
            tr.last_seen = t

    def pool(self, t: F64, origin: F64, direction: F64, ranges: F64) -> None:
        """Keep the rays that met no plane for the next search (the newest ones)."""
        n = self.settings.pool_size
        self._pool_t = np.concatenate([self._pool_t, t])[-n:]
        self._pool_org = np.vstack([self._pool_org, origin])[-n:]
        self._pool_dir = np.vstack([self._pool_dir, direction])[-n:]
        self._pool_rng = np.concatenate([self._pool_rng, ranges])[-n:]

    def discover(
        self,
        t: float,
        eye_z: float,
        floor_only: bool = False,
        floor_z: float | None = None,
        level_floor: bool = True,
    ) -> list[PlaneTrack]:
        """New planes in the pool (their tracks, already listed); ``floor_only``: only a
        level floor (walking, as slam.walk_graph holds the walk on its floors alone);
        ``floor_z``: the height of the floor under the wearer, when known; not
        ``level_floor``: none (on a ramp: its rays off its fit are no level floor, the
        floor after it is found by its slope)."""
        s = self.settings
        if len(self._pool_rng) < s.min_points:
            return []
        points = self._pool_org + self._pool_rng[:, None] * self._pool_dir
        found = []
        if not floor_only:
            org, dirs, rng = self._pool_org, self._pool_dir, self._pool_rng
            found = find_planes(org, dirs, rng, s.fit_distance_m, s.min_points, 4)
        new: list[PlaneTrack] = []
        used = np.zeros(len(points), dtype=bool)
        for model in found:
            if tilt_deg(model)[0] > s.max_tilt_deg:
                continue
            dist = np.abs(points @ model[:3] + model[3])
            inl = (dist <= s.fit_distance_m) & ~used
            inl[inl] = self._longest_run(points[inl], model)
            pts = points[inl]
            head_on = self._head_on(self._pool_dir[inl], model)
            if len(pts) < s.min_points or not head_on or not self._spread(pts):
                continue
            used |= inl
            new += self._add_found(model, pts, t, eye_z)
        floor = self._level_floor(points, used, t, floor_z) if level_floor else None
        if floor is not None:
            model, inl = floor
            used |= inl
            new += self._add_found(model, points[inl], t, eye_z, level=True)
        for model, inl in [] if floor_only else self._plumb_walls(points, used):
            used |= inl
            new += self._add_found(model, points[inl], t, eye_z, plumb=True)
        keep = ~used
        self._pool_t, self._pool_org, self._pool_dir, self._pool_rng = (
            self._pool_t[keep],
            self._pool_org[keep],
            self._pool_dir[keep],
            self._pool_rng[keep],
        )
        return new

    def add_floor(self, ahead: FloorAhead, before: int, t: float, eye_z: float) -> PlaneTrack:
        """A floor found ahead of track ``before`` by its slope (slam.online.floor_slope):
        a ramp, or level; ``before`` ends where it begins."""
        tr = self.tracks[before]
        tr.end_along, tr.end_at = ahead.direction, ahead.start
        return self._add_found(ahead.model, ahead.points, t, eye_z, level=not ahead.ramp, ramp=ahead.ramp)[0]

    def _add_found(
        self,
        model: F64,
        pts: F64,
        t: float,
        eye_z: float,
        plumb: bool = False,
        level: bool = False,
        ramp: bool = False,
    ) -> list[PlaneTrack]:
        """A plane found in the pool: a new track, more extent for a known one, or none
        when its points lie on a known one (``KNOWN_SHARE``)."""
        twin = None if level or ramp else self._twin(model)
        if twin is not None:  # a known plane whose extent did not reach this far yet
            tr = self.tracks[twin]
            tr.lo, tr.hi = np.minimum(tr.lo, pts.min(axis=0)), np.maximum(tr.hi, pts.max(axis=0))
            return []
        if not (level or ramp) and self._on_known(pts):
            return []
        tr = PlaneTrack(
            len(self.tracks),
            self.new_key(),
            _upward(model),
            pts.min(axis=0),
            pts.max(axis=0),
            plumb=plumb,
            level=level,
            ramp=ramp,
            found=pts,
        )
        tr.support, tr.z_sum, tr.eye_sum, tr.last_seen = len(pts), float(pts[:, 2].sum()), eye_z * len(pts), t
        self.tracks.append(tr)
        self.created += 1
        return [tr]

    def _level_floor(
        self, points: F64, used: NDArray[np.bool_], t: float, floor_z: float | None
    ) -> tuple[F64, NDArray[np.bool_]] | None:
        """The most common floor height among the recent floor-like rays of the pool, with
        its inliers, when enough of them spread along the path."""
        s = self.settings
        down = self._pool_dir[:, 2] < -np.sin(np.radians(s.floor_depression_deg))
        drop = s.floor_drop_m if floor_z is not None else s.first_floor_drop_m
        low = points[:, 2] < self._pool_org[:, 2] - drop
        cand = down & low & ~used & (self._pool_t >= t - s.floor_recent_s)
        if floor_z is not None:
            cand &= np.abs(points[:, 2] - floor_z) < s.floor_riser_m
        if np.count_nonzero(cand) < s.min_points:
            return None
        z = points[cand, 2]
        edges = np.arange(z.min(), z.max() + 2 * s.fit_distance_m, s.fit_distance_m)
        counts, _ = np.histogram(z, edges)
        window = counts[:-1] + counts[1:] if len(counts) > 1 else counts
        i = int(np.argmax(window))
        near = (
            np.abs(z - np.median(z[(z >= edges[i]) & (z < edges[i + 2 if len(counts) > 1 else i + 1])]))
            <= s.fit_distance_m
        )
        if np.count_nonzero(near) < s.min_points:
            return None
        xy = points[cand][near, :2]
        if np.linalg.norm(xy.max(axis=0) - xy.min(axis=0)) < s.floor_span_m:
            return None
        level = float(np.median(z[near]))
        inl = np.zeros(len(points), dtype=bool)
        inl[np.flatnonzero(cand)[near]] = True
        return np.array([0.0, 0.0, 1.0, -level]), inl

    def _plumb_walls(self, points: F64, used: NDArray[np.bool_]) -> list[tuple[F64, NDArray[np.bool_]]]:
        """Plumb walls (plane rows, pool inliers) along the lines that the points of the
        near-level beams draw on the floor plan, where the beams meet them head-on."""
        s = self.settings
        level = (
            ~used
            & (np.abs(self._pool_dir[:, 2]) < np.sin(np.radians(s.wall_beam_deg)))
            & (np.abs(points[:, 2] - self._pool_org[:, 2]) < s.wall_band_m)
        )
        idx = np.flatnonzero(level)
        if len(idx) < s.min_points:
            return []
        xy = points[idx, :2]
        sample = xy
        lines = s.wall_line
        if len(xy) > s.wall_sample:
            share = s.wall_sample / len(xy)
            sample = xy[np.random.default_rng(0).choice(len(xy), s.wall_sample, replace=False)]
            lines = replace(lines, min_points=max(3, round(lines.min_points * share)))
        out = []
        taken = np.zeros(len(xy), dtype=bool)
        for a, b in wall_segments(sample, lines):
            along = (b - a) / np.linalg.norm(b - a)
            normal = np.array([-along[1], along[0]])
            u = (xy - a) @ along
            near = ~taken & (np.abs((xy - a) @ normal) <= lines.tol_m) & (u >= 0) & (u <= (b - a) @ along)
            model = np.array([normal[0], normal[1], 0.0, -float(normal @ a)])
            inl = np.zeros(len(points), dtype=bool)
            inl[idx[near]] = True
            if np.count_nonzero(near) < s.min_points or not self._head_on(self._pool_dir[inl], model):
                continue
            taken |= near
            out.append((model, inl))
        return out

    def _spread(self, pts: F64) -> bool:
        """An area, not a sweep line: the inliers spread across their main direction (a
        new landmark from a few seconds of rays needs more than the batch's whole walk)."""
        spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False) / np.sqrt(len(pts))
        return bool(spread[1] >= self.settings.min_spread_m)

    def _longest_run(self, pts: F64, model: F64) -> NDArray[np.bool_]:
        """A wall's points in the run along it with the most of them between gaps wider
        than ``max_gap_m``: one surface, not a slice through several, and a wall seen on
        both sides of a wide doorway is still found, by one side (a floor spreads in two
        directions, and keeps all)."""
        if abs(model[2]) > LEVEL_NORMAL_Z or not len(pts):
            return np.ones(len(pts), dtype=bool)
        along = pts[:, :2] @ np.array([-model[1], model[0]]) / np.linalg.norm(model[:2])
        order = np.argsort(along)
        run = np.r_[0, np.cumsum(np.diff(along[order]) > self.settings.max_gap_m)]
        keep = np.zeros(len(pts), dtype=bool)
        keep[order[run == np.argmax(np.bincount(run))]] = True
        return keep

    def _head_on(self, direction: F64, model: F64) -> bool:
        """Not the plane the beam sweeps in (a level sweep's points all lie in one)."""
        return float(np.median(np.abs(direction @ model[:3]))) >= self.settings.min_incidence_cos

    def _on_known(self, pts: F64) -> bool:
        """Whether ``KNOWN_SHARE`` of a new plane's points or more lie on one known plane."""
        models = np.array([tr.model for tr in self.tracks if not tr.dropped])
        if not len(models):
            return False
        near = np.abs(pts @ models[:, :3].T + models[:, 3]) <= KNOWN_NEAR_M
        return bool(near.mean(axis=0).max() >= KNOWN_SHARE)

    def _twin(self, model: F64) -> int | None:
        models = self.models()
        if not len(models):
            return None
        same = [j for j in np.flatnonzero(same_plane(model[None], models)[0]) if not self.tracks[j].dropped]
        if not same:
            return None
        best = same[np.argmax([self.tracks[j].support for j in same])]
        return int(self.roots()[best])

    def merge_converged(self) -> list[PlaneTrack]:
        """Active tracks that now duplicate another: retired into it (returned)."""
        active = [tr for tr in self.tracks if tr.active]
        if len(active) < 2:
            return []
        models = np.array([tr.model for tr in active])
        same = same_plane(models, models)
        floors = np.array([tr.level or tr.ramp for tr in active])
        same[np.ix_(floors, floors)] = self._same_floor([tr for tr in active if tr.level or tr.ramp])
        # a ramp's slope is within same_plane's 3 deg of level
        ramps = np.array([tr.ramp for tr in active])
        same[ramps] &= same_plane(models[ramps], models, angle_deg=RAMP_SAME_DEG)
        same[:, ramps] &= same_plane(models, models[ramps], angle_deg=RAMP_SAME_DEG)
        out = []
        for i in np.argsort([tr.support for tr in active], kind="stable"):  # the smaller one goes
            j = next((j for j in np.flatnonzero(same[i]) if j != i and active[j].active), None)
            if j is not None and active[i].active:
                gone, into = active[i], active[int(j)]
                gone.active, gone.alias = False, into.ident
                into.lo, into.hi = np.minimum(into.lo, gone.lo), np.maximum(into.hi, gone.hi)
                out.append(gone)
                self.merged += 1
        return out

    @staticmethod
    def _same_floor(floors: list[PlaneTrack]) -> NDArray[np.bool_]:
        """Floors x floors: one floor when they are as level as each other and at one
        height where each one's points are, not at the world's origin: there a tilt of
        a quarter of a degree 30 m away took a 10 cm tread for the floor it stands on
        (walk_steps seed 1: merged, and the head stayed below the tread)."""
        models = np.array([tr.model for tr in floors]).reshape(-1, 4)
        centre = np.array([(tr.lo[:2] + tr.hi[:2]) / 2 for tr in floors]).reshape(-1, 2)
        height = -(models[:, 3][None] + centre @ models[:, :2].T) / models[:, 2][None]  # at i, of j
        near = np.abs(height - np.diag(height)[:, None]) <= FLOOR_SAME_M
        return same_plane(models, models, offset_m=np.inf) & near & near.T

    def drop_tilted(self, max_tilt_deg: float) -> None:
        """Landmarks the smoothing has tilted beyond level or plumb were slices through
        corners or clutter (slam.surfaces keeps only level or plumb ones): gone for good,
        their rays free for the pool again."""
        for tr in self.tracks:
            if tr.active and tilt_deg(tr.model)[0] > max_tilt_deg:
                tr.active, tr.dropped = False, True
                self.dropped += 1

    def retire_unseen(self, t: float) -> None:
        for tr in self.tracks:
            if tr.active and t - tr.last_seen > self.settings.keep_s:
                tr.active = False

    def bring_back(self, ident: int) -> PlaneTrack:
        """A retired track seen again: a new landmark key."""
        tr = self.tracks[ident]
        tr.active, tr.key = True, self.new_key()
        self.returned += 1
        return tr

    def labels(self) -> NDArray[np.int32]:
        """Label per track (floor, wall, ceiling, other), merged ones as their survivor."""
        if not self.tracks:
            return np.zeros(0, dtype=np.int32)
        support = np.maximum([tr.support for tr in self.tracks], 1)
        heights = np.array([tr.z_sum for tr in self.tracks]) / support
        eye = np.array([tr.eye_sum for tr in self.tracks]) / support
        labels = classify(self.models(), heights, eye)  # type: ignore[arg-type]
        return labels[self.roots()]

    def roots(self) -> I64:
        """Per track, the track it has been merged into (itself when not merged)."""
        root = np.array([tr.alias if tr.alias >= 0 else tr.ident for tr in self.tracks], dtype=np.int64)
        while np.any(root[root] != root):
            root = root[root]
        return root
