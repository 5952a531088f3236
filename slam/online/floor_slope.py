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
than ``level_below`` (the top of a ramp).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


@dataclass
class SlopeSettings:
    window_s: float = 1.5  # the newest floor rays tested for a trend
    min_travel_m: float = 0.8  # the head walks this far in the window (not a sweep, a stop)
    min_span_m: float = 0.8  # the footprints spread this far along the path
    min_samples: int = 30  # keyframe intervals with floor rays in the window
    detect_slope: float = 0.025  # a change of slope this steep (a 5 % ramp reads 4-5 %)
    significance: float = 8.0  # ... and this many standard errors of the fit
    min_rise_m: float = 0.03  # ... that has taken the floor ahead this far off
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
        """A new floor ahead when the trend says so; ``floor``: the plane of ``track``,
        whose slope along the path the change adds to."""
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
        eps = np.array([x.dz - x.chase for x in self._samples])
        kink, b, se, sse, fit = _hinge(along, eps)
        newest = fit[along >= np.percentile(along, 80)].mean()
        if abs(b) < s.detect_slope or abs(b) < s.significance * se or abs(newest) < s.min_rise_m:
            return None
        if _step_sse(along, eps) <= sse:
            return None  # a jump (a step's edge) fits better than a slope
        n = floor[:3]
        slope = -float(n[:2] @ u) / n[2] + b
        if abs(slope) > s.max_slope:
            return None
        ramp = abs(slope) >= s.level_below
        normal = np.array([*(-slope * u), 1.0]) if ramp else np.array([0.0, 0.0, 1.0])
        normal /= np.linalg.norm(normal)
        newer = along >= max(kink, float(np.percentile(along, 50)))
        # where the footprints would be with the head at its eye height over its floor
        recent = (
            foot[newer] - np.array([0.0, 0.0, 1.0]) * np.array([x.chase for x in self._samples])[newer, None]
        )
        centre = np.median(recent, axis=0)
        self._samples.clear()
        return FloorAhead(np.array([*normal, -float(normal @ centre)]), recent, ramp, u, kink)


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
