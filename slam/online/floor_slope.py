"""Where the floor ahead stops following the floor under the wearer: the foot and the top
of a ramp, found while walking.

Online the floor is a landmark tied to the head by its height over it (slam.walk_graph's
head height), and the gait holds the head's vertical velocity near zero. At the foot of
a ramp the beam, 2-3 m ahead, meets floor that rises; the estimate then lowers the head
under the level floor (its rays far outnumber the head's height priors) instead of
raising the floor, so every ray stays on it and none is left to find a new one. What is
left of the ramp is the head's height over its floor falling below the eye height while
the floor rays sit on the floor: the floor ahead, relative to the floor under the head,
is each floor ray's height over its floor less the head's height residual
(``eps = dz - r``, the residual averaged over a stride: the bob is not a slope). On level
floor ``eps`` stays near zero; from a ramp's foot it rises with the footprints' travel
along the path at the ramp's slope; a step is a jump, not a slope. When the newest
``window_s`` of it rise or fall along the path by ``detect_slope`` or more, clearly and
in a straight line, the floor ahead is a new landmark: through the newest footprints,
sloped by the floor's own slope plus the change (a ramp), or level when that is gentler
than ``level_below`` or slopes against the last ramp found (the top of a ramp).

The estimate makes slopes of its own: a step's edge taken in by the head's height over
a second (walk_steps: ``eps`` 5-50 % steep over 0.1-1.5 m, then level or back), and a
floor landmark whose tilt is still settling under the footprints (walk_steps seed 5 at
the walk's start: its normal turned by 9 degrees in 1.5 s). So off a level floor a
ramp's foot is a kink (``kink``): clear by ``foot_significance``, no steeper than
``max_change``, the floor beyond it (a jump at the kink allowed) sloped over
``min_ramp_m`` and still rising in its far half, its level part on the beam's floor,
seen from a settled floor (``max_tilt_deg``) along a straight path (``max_across_m``).
Once a ramp is found, the changes after it (steeper, its top) are the trend alone.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.stats import linregress

F64 = NDArray[np.float64]


@dataclass
class SlopeSettings:
    window_s: float = 1.5  # the newest floor rays tested for a trend
    min_travel_m: float = 0.8  # the head walks this far in the window (not a sweep, a stop)
    min_span_m: float = 0.8  # the footprints spread this far along the path
    min_samples: int = 30  # keyframe intervals with floor rays in the window
    detect_slope: float = 0.025  # a change of slope this steep (a 5 % ramp reads 3-5 %)
    significance: float = 8.0  # ... and this many standard errors of the fit
    min_rise_m: float = 0.03  # ... that has taken the floor ahead this far off
    # A ramp's foot off a level floor (``kink``): the change this clear (walk_ramp's
    # feet: 16-18 standard errors; walk_steps' edges taken in by the estimate: 8-10) ...
    foot_significance: float = 12.0
    # ... the floor beyond the kink, a jump at it allowed, sloped this far along the path
    # by ``significance`` (walk_ramp's feet at their first sight: 0.66-1.03 m, 11-14)
    min_ramp_m: float = 0.6
    max_change: float = 0.10  # steeper is a step's edge smeared by the estimate (1:12 is 8.3 %)
    keep_rising: float = 0.5  # ... and its far half slopes at least this fraction of it
    keep_significance: float = 3.0  # ... by this many standard errors
    # ... seen from a settled level floor (walk_steps seed 5 at the walk's start: 8.6 deg,
    # still turning) and along a straight path (walk_aria seed 1 in a turn: the
    # footprints 2.2 m apart across it; walk_ramp's: 0.2-0.3 m)
    max_tilt_deg: float = 3.0
    max_across_m: float = 0.5
    level_below: float = 0.012  # a new floor gentler than this is level
    max_slope: float = 0.15  # steeper is no floor (the foot of a wall ahead; StepSettings')
    chase_s: float = 0.5  # the head's height residual averaged over this (a stride: the bob)
    band_m: float = 0.15  # floor rays this near the beam's floor (a wall ahead is not)


@dataclass(frozen=True)
class FloorAhead:
    """A new floor ahead: its plane, the footprints that found it, whether it is a ramp,
    and where it begins: the footprints beyond ``start`` along ``direction`` (the path's,
    a horizontal unit vector) are on it and no longer on the floor before it."""

    model: F64
    points: F64
    ramp: bool
    direction: F64
    start: float


@dataclass
class _Sample:
    t: float
    head: F64  # (2,) the head's xy
    foot: F64  # (3,) the median footprint, as placed
    dz: float  # the footprints' median height over the beam's floor
    chase: float  # the head's height residual, averaged over chase_s
    track: int


@dataclass
class FloorSlope:
    settings: SlopeSettings = field(default_factory=SlopeSettings)
    _samples: deque[_Sample] = field(default_factory=deque)
    _residuals: deque[tuple[float, float]] = field(default_factory=deque)
    _ramp_sign: float = 0.0  # the last floor found ahead: up (1), down (-1) or level
    _ramped: bool = False  # a ramp has been found

    def add(
        self, t: float, head: F64, points: F64, track: int, model: F64, head_residual: float | None
    ) -> None:
        """One keyframe interval's floor rays ``points`` on (or near) the floor track
        ``track`` (plane ``model``, normal up) and the head's height residual over the
        floor under it (its height less the eye height; None when not known)."""
        s = self.settings
        if head_residual is None:
            return
        self._residuals.append((t, head_residual))
        while self._residuals and self._residuals[0][0] < t - s.chase_s:
            self._residuals.popleft()
        dz = points @ model[:3] + model[3]
        near = np.abs(dz) < s.band_m
        if not np.any(near):
            return
        if self._samples and self._samples[-1].track != track:
            self._samples.clear()  # another floor under the beam: its own trend
        chase = float(np.mean([r for _, r in self._residuals]))
        foot = np.median(points[near], axis=0)
        self._samples.append(_Sample(t, head[:2].copy(), foot, float(np.median(dz[near])), chase, track))
        while self._samples and self._samples[0].t < t - s.window_s:
            self._samples.popleft()

    @property
    def track(self) -> int:
        """The floor track under the beam in the window (-1: none)."""
        return self._samples[-1].track if self._samples else -1

    def change(self, floor: F64) -> FloorAhead | None:
        """A new floor ahead when the trend says so; ``floor``: the plane of ``track``
        now, whose slope along the path the change adds to."""
        s = self.settings
        if len(self._samples) < s.min_samples:
            return None
        head = np.array([x.head for x in self._samples])
        travel = head[-1] - head[0]
        if np.linalg.norm(travel) < s.min_travel_m:
            return None
        u = travel / np.linalg.norm(travel)
        foot = np.array([x.foot for x in self._samples])
        along = foot[:, :2] @ u
        if np.ptp(along) < s.min_span_m:
            return None
        chase = np.array([x.chase for x in self._samples])
        eps = np.array([x.dz for x in self._samples]) - chase
        # until a ramp is found (where steps are), a ramp's foot (``kink``); then the
        # trend alone, as before: the estimate needs what it finds to follow the ramp
        # (walk_ramp: the second, steeper ramp of seeds 2, 3 and 9; seed 9's map 4.73
        # times the batch's without the floor it finds 6 % down past the top, 4.04 with)
        if not self._ramped:
            tilt = np.degrees(np.arccos(min(1.0, abs(floor[2]) / np.linalg.norm(floor[:3]))))
            across = foot[:, :2] @ np.array([-u[1], u[0]])
            if tilt > s.max_tilt_deg or np.ptp(across) > s.max_across_m:
                return None
            found = kink(along, eps, s)
            # its level part the beam's floor (walk_steps seed 3: 12 cm above it, falling
            # 7 % over 0.7 m to a 10 cm step down)
            if found is None or abs(found[2]) > s.min_rise_m:
                return None
        else:
            found = _trend(along, eps, s)
            if found is None:
                return None
        start, b = found[:2]
        n = floor[:3]
        under = -float(n[:2] @ u) / n[2]
        slope = under + b
        if abs(slope) > s.max_slope:
            return None
        # past a ramp's top the floor is level: one sloped the other way from the last
        # ramp found is not taken for a ramp back down (walk_ramp's tops read -1.7 to
        # -3.7 % after ramps read 4-5 %, on the ramp or on a level floor that took its
        # rays)
        ramp = abs(slope) >= s.level_below and slope * self._ramp_sign >= 0.0
        self._ramp_sign = float(np.sign(slope)) if ramp else 0.0
        self._ramped |= bool(ramp)
        normal = np.array([*(-slope * u), 1.0]) if ramp else np.array([0.0, 0.0, 1.0])
        normal /= np.linalg.norm(normal)
        newer = along >= max(start, float(np.percentile(along, 50)))
        # where the footprints would be with the head at its eye height over its floor
        recent = foot[newer] - np.array([0.0, 0.0, 1.0]) * chase[newer, None]
        centre = np.median(recent, axis=0)
        self._samples.clear()
        return FloorAhead(np.array([*normal, -float(normal @ centre)]), recent, ramp, u, start)


def kink(along: F64, height: F64, settings: SlopeSettings | None = None) -> tuple[float, float, float] | None:
    """Where a floor profile (``height`` of footprints at ``along`` the path, m) stops
    being level and starts to slope: (start, change of slope, height of the level part),
    or None when it is level, or a jump between two level floors (a step's edge) fits it
    better, or the floor beyond the start is not sloped clearly enough over enough
    length, or stops rising (``settings``: SlopeSettings' detect_slope, significance,
    min_rise_m, foot_significance, min_ramp_m, max_change, keep_rising,
    keep_significance). A ramp's foot ahead is a kink; a step is not: the step watch may
    ask it of the floor heights past an edge before warning of a step."""
    s = settings or SlopeSettings()
    found = _trend(along, height, s)
    if found is None:
        return None
    start, b, se, level = found
    if abs(b) > s.max_change or abs(b) < s.foot_significance * se:
        return None
    beyond = along >= start
    if along.max() - start < s.min_ramp_m or beyond.sum() < 5:
        return None
    # the floor beyond, its height at the start free: a step's edge there is a jump
    fit_beyond = linregress(along[beyond], height[beyond])
    slope = float(fit_beyond.slope)
    if abs(slope) < s.detect_slope or abs(slope) < s.significance * fit_beyond.stderr:
        return None
    # ... and still rising in its far half: an edge taken in by the estimate rises, then
    # stays level
    far = along >= (start + along.max()) / 2
    if far.sum() < 5:
        return None
    fit_far = linregress(along[far], height[far])
    if fit_far.slope * np.sign(slope) < max(s.keep_rising * abs(slope), s.keep_significance * fit_far.stderr):
        return None
    return start, b, level


def _trend(along: F64, height: F64, s: SlopeSettings) -> tuple[float, float, float, float] | None:
    """The profile level, then sloped by ``detect_slope`` or more, clearly
    (``significance``), by ``min_rise_m`` at its newest, and better so than as a jump
    between two levels: (start, slope, its standard error, the level before), or None."""
    start, b, se, sse, fit = _hinge(along, height)
    newest = fit[along >= np.percentile(along, 80)].mean()
    if abs(b) < s.detect_slope or abs(b) < s.significance * se or abs(newest) < s.min_rise_m:
        return None
    if _step_sse(along, height) <= sse:
        return None
    return start, b, se, float(fit[np.argmin(along)])


def _hinge(along: F64, eps: F64, min_side: int = 10) -> tuple[float, float, float, float, F64]:
    """``eps`` level up to a kink along the path and sloped beyond it (the floor under
    the beam, then the new one; at the first footprint: a straight line), the kink of
    least squares: (kink, slope, its standard error, squared residual, fit)."""
    order = np.sort(along)
    kinks = order[: max(1, len(order) - min_side)]
    H = np.maximum(along[None, :] - kinks[:, None], 0.0)  # (K, N)
    h = H - H.mean(axis=1, keepdims=True)
    hh = np.maximum(np.einsum("kn,kn->k", h, h), 1e-12)
    b = h @ (eps - eps.mean()) / hh
    fit = eps.mean() + b[:, None] * h
    sse = np.sum((eps[None, :] - fit) ** 2, axis=1)
    k = int(np.argmin(sse))
    se = float(np.sqrt(sse[k] / max(len(eps) - 3, 1) / hh[k]))
    return float(kinks[k]), float(b[k]), se, float(sse[k]), fit[k]


def _step_sse(along: F64, eps: F64, min_side: int = 5) -> float:
    """The least squared residual of ``eps`` as two levels either side of one edge along
    the path."""
    y = eps[np.argsort(along)]
    n = len(y)
    k = np.arange(min_side, n - min_side + 1)
    if not len(k):
        return np.inf
    c1, c2 = np.concatenate([[0.0], np.cumsum(y)]), np.concatenate([[0.0], np.cumsum(y * y)])
    left = c2[k] - c1[k] ** 2 / k
    right = (c2[n] - c2[k]) - (c1[n] - c1[k]) ** 2 / (n - k)
    return float(np.min(left + right))
