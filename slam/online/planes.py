"""The surfaces seen so far, as they are found, grown, merged and retired while a walk
goes on.

Rays near no known plane collect in a bounded pool; every so often the pool is segmented
(slam.surfaces.find_planes: level or plumb planes spanning an area) and a plane that the
beams meet head-on enough (not the plane the beam itself sweeps) becomes a new landmark.
A plane's extent (the box of its points, with a margin) limits which rays may be tied to
it, so that two collinear walls far apart stay apart. Planes unseen for a
while are retired (the smoother marginalises them) and come back as a new landmark with
a prior at their last estimate when rays meet them again; two landmarks that converge
onto one plane are merged (the one with less support retires and points to the other).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from slam.surfaces import associate, classify, find_planes, merge_planes

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass
class PlaneSettings:
    gate_m: float = 0.10  # association gate (point to plane)
    extent_margin_m: float = 0.75
    fit_distance_m: float = 0.03
    min_points: int = 150
    min_incidence_cos: float = 0.3  # median |n.u| of the beams that found it
    pool_size: int = 4000
    keep_s: float = 15.0  # unseen this long: retired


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


@dataclass
class PlaneMap:
    settings: PlaneSettings
    key_of: object  # callable int -> gtsam key of a landmark number
    tracks: list[PlaneTrack] = field(default_factory=list)
    _n_keys: int = 0
    _pool_org: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    _pool_dir: F64 = field(default_factory=lambda: np.zeros((0, 3)))
    _pool_rng: F64 = field(default_factory=lambda: np.zeros(0))
    created: int = 0
    merged: int = 0
    returned: int = 0

    def _new_key(self) -> int:
        self._n_keys += 1
        return int(self.key_of(self._n_keys - 1))  # type: ignore[operator]

    def models(self) -> F64:
        return np.array([tr.model for tr in self.tracks]).reshape(-1, 4)

    def associate(self, origin: F64, direction: F64, ranges: F64) -> I64:
        """Per ray, the track it belongs to (-1: none); merged tracks map to survivors."""
        if not self.tracks:
            return np.full(len(ranges), -1, dtype=np.int64)
        which, _ = associate(origin, direction, ranges, self.models(), self.settings.gate_m)
        hit = which >= 0
        if np.any(hit):
            points = origin[hit] + ranges[hit, None] * direction[hit]
            lo = np.array([tr.lo for tr in self.tracks]) - self.settings.extent_margin_m
            hi = np.array([tr.hi for tr in self.tracks]) + self.settings.extent_margin_m
            w = which[hit]
            inside = np.all((points >= lo[w]) & (points <= hi[w]), axis=1)
            which[np.flatnonzero(hit)[~inside]] = -1
        return np.where(which >= 0, self.roots()[np.maximum(which, 0)], -1)

    def observe(self, which: I64, points: F64, t: float, eye_z: float) -> None:
        """Grow the tracks ``which`` (>= 0) by their ``points``."""
        hit = which >= 0
        for j in np.unique(which[hit]):
            pts = points[which == j]
            tr = self.tracks[j]
            tr.lo = np.minimum(tr.lo, pts.min(axis=0))
            tr.hi = np.maximum(tr.hi, pts.max(axis=0))
            tr.support += len(pts)
            tr.z_sum += float(pts[:, 2].sum())
            tr.eye_sum += eye_z * len(pts)
            tr.last_seen = t

    def pool(self, origin: F64, direction: F64, ranges: F64) -> None:
        """Keep the rays that met no plane for the next search (the newest ones)."""
        n = self.settings.pool_size
        self._pool_org = np.vstack([self._pool_org, origin])[-n:]
        self._pool_dir = np.vstack([self._pool_dir, direction])[-n:]
        self._pool_rng = np.concatenate([self._pool_rng, ranges])[-n:]

    def discover(self, t: float, eye_z: float) -> list[PlaneTrack]:
        """New planes in the pool (their tracks, already listed)."""
        s = self.settings
        if len(self._pool_rng) < s.min_points:
            return []
        points = self._pool_org + self._pool_rng[:, None] * self._pool_dir
        found = find_planes(self._pool_org, self._pool_dir, self._pool_rng, s.fit_distance_m, s.min_points, 4)
        new: list[PlaneTrack] = []
        used = np.zeros(len(points), dtype=bool)
        for model in found:
            dist = np.abs(points @ model[:3] + model[3])
            inl = (dist <= s.fit_distance_m) & ~used
            pts = points[inl]
            if len(pts) < s.min_points or not self._head_on(self._pool_dir[inl], model):
                continue
            used |= inl
            twin = self._twin(model)
            if twin is not None:  # a known plane whose extent did not reach this far yet
                tr = self.tracks[twin]
                tr.lo, tr.hi = np.minimum(tr.lo, pts.min(axis=0)), np.maximum(tr.hi, pts.max(axis=0))
                continue
            tr = PlaneTrack(len(self.tracks), self._new_key(), model.copy(), pts.min(axis=0), pts.max(axis=0))
            tr.support, tr.z_sum, tr.eye_sum, tr.last_seen = (
                len(pts),
                float(pts[:, 2].sum()),
                eye_z * len(pts),
                t,
            )
            self.tracks.append(tr)
            new.append(tr)
            self.created += 1
        keep = ~used
        self._pool_org, self._pool_dir, self._pool_rng = (
            self._pool_org[keep],
            self._pool_dir[keep],
            self._pool_rng[keep],
        )
        return new

    def _head_on(self, direction: F64, model: F64) -> bool:
        """Not the plane the beam sweeps in (a level sweep's points all lie in one)."""
        return float(np.median(np.abs(direction @ model[:3]))) >= self.settings.min_incidence_cos

    def _twin(self, model: F64) -> int | None:
        models = self.models()
        if not len(models):
            return None
        both = np.vstack([models, model])
        support = np.array([tr.support for tr in self.tracks] + [0])
        keep_of = merge_planes(both, support)
        j = int(keep_of[-1])
        return None if j == len(models) else int(self.roots()[j])

    def merge_converged(self) -> list[PlaneTrack]:
        """Active tracks that now duplicate another: retired into it (returned)."""
        active = [tr for tr in self.tracks if tr.active]
        if len(active) < 2:
            return []
        keep_of = merge_planes(np.array([tr.model for tr in active]), np.array([tr.support for tr in active]))
        out = []
        for i, j in enumerate(keep_of):
            if j != i:
                gone, into = active[i], active[int(j)]
                gone.active, gone.alias = False, into.ident
                into.lo, into.hi = np.minimum(into.lo, gone.lo), np.maximum(into.hi, gone.hi)
                out.append(gone)
                self.merged += 1
        return out

    def retire_unseen(self, t: float) -> None:
        for tr in self.tracks:
            if tr.active and t - tr.last_seen > self.settings.keep_s:
                tr.active = False

    def bring_back(self, ident: int) -> PlaneTrack:
        """A retired track seen again: a new landmark key."""
        tr = self.tracks[ident]
        tr.active, tr.key = True, self._new_key()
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
