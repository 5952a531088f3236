"""A step at the front of the floor under the beam, tested as the newest footprints come in.

The footprints (slam.floor_profile) of the last second or so, placed with the IMU's own
motion (slam.online.stepwatch), ordered along the path ``s``. For a candidate edge ``e``
a little behind the front, one weighted least-squares fit of

    z = level + slope (s - s0) + drift (t - t0) + jump [s > e]

over the floor before it (``before_m``) and the footprints just past it (at most
``after_m``): ``slope`` is the floor's (level, or a gentle ramp: a prior of
``slope_sigma``), ``drift`` the vertical velocity the IMU's short integration got wrong
(free: over a second it is the only error of the IMU's height that matters), ``jump``
the step. Footprints within ``guard_m`` of the edge are left out (the riser's face, the
beam's footprint across the edge). The noise is the lidar's sigma on z, inflated by the
scatter the fit leaves; the jump's standard error adds ``pose_sigma_m`` for what the
IMU's height still gets wrong. A jump of at least ``min_step_m`` at ``significance``
standard errors is a step; the candidate that fits best, refitted without the footprints
far off its fit (outliers, the riser of a step up), is the edge. Down from a level floor
(its slope along the path under ``level_slope``, the drift counted in), the floor before
is ``level_before_m`` long: more of it measures a small step more surely. From a floor
level on its own (a line through the floor before alone within ``flat_slope``), up or
down, the floor's slope and the drift are held to ``level_slope_sigma`` and
``level_drift_sigma`` (what walk_flat_100m shows) over ``level_before_m``: free, the two
(near one regressor while walking) double the jump's standard error.

A ramp's foot or top is a change of slope, not of level, but the fit takes it for a
jump of 1.3-1.9 cm (walk_ramp, 5 %) once the floor before the candidate takes in part
of the ramp: a jump under ``kink_max_jump_m`` must explain the floor better than the
best kink does (its slope changing by at most ``max_slope_change`` anywhere in the
fitted stretch, the floor continuous; ``kink_margin``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter

from slam.config import LidarProfile, StepSettings
from slam.floor_profile import Footprints, Path, floor_footprints
from slam.mapper import RayPoints

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class EdgeSettings:
    before_m: float = 1.0  # floor before a candidate edge that the jump is measured from
    level_before_m: float = 1.5  # down from a level floor, this much of it (see find_edge)
    level_slope: float = 0.03  # the floor before is level: its slope along the path, drift included
    after_m: float = 0.25  # footprints past it that measure the floor beyond
    min_after_m: float = 0.04  # the front must be this far past a candidate
    guard_m: float = 0.03  # footprints this near a candidate edge are left out
    grid_m: float = 0.01  # candidate edges every this along the path
    min_before_rays: int = 20
    min_after_rays: int = 8
    slope_sigma: float = 0.05  # floors are level or gentle ramps
    drift_sigma: float = 0.1  # m/s: the IMU track's vertical velocity error
    # from a level floor (see find_edge): its slope, and the drift as walks show it
    flat_slope: float = 0.015  # the floor before on its own this level: the two sigmas below
    level_slope_sigma: float = 0.01
    level_drift_sigma: float = 0.015
    tilt_sigma: float = 0.03  # rad: what the levelling across the path leaves (slam.online.stepwatch)
    pose_sigma_m: float = 0.001  # the IMU's height error over the fit, beyond a drift
    significance: float = 5.0
    min_step_m: float = 0.013
    max_step_m: float = 0.3  # higher is no step (a wall ahead, a drop)
    max_rise_m_s: float = 0.25  # the floor past the edge rising faster is a wall ahead
    # The floor beyond a step up comes in as the head moves on: its footprints, seen over
    # a time, lie apart along the path by this share of the head's advance in it at
    # least, less the nod's reach (the footprint runs back and forth by up to 0.1 m).
    # A wall's foot holds them (walk_flat_100m seed 6 at 76 s, into a corner: 2 cm apart
    # over 0.35 s, taken for 3.4 cm up); walk_steps seeds 1/2/3/5's steps up found, at
    # least 0.13 m clear of the bound (0.02-0.22 s of footprints, 6-19 cm apart).
    min_advance: float = 0.5
    nod_reach_m: float = 0.1
    outlier_sigmas: float = 4.0
    max_after_scatter: float = 1.5  # footprints past the edge scattered more (in sigmas) are no floor
    scatter_sigmas: float = 3.0  # ... nor more than their MAD's standard errors above 1 (few of them)
    kink_max_jump_m: float = 0.03  # smaller jumps may be a ramp's foot or top (walk_ramp: 1.3-1.9 cm)
    kink_min_margin: float = 0.0  # a kink explaining the floor better (chi²) than a jump: no step
    max_slope_change: float = 0.15  # a ramp's foot or top: its slope changes by this at most
    # up, the jump's edge in the kink test as far back as this: the most significant
    # candidate is not where a blurred riser fits best (walk_steps seed 5's 1.5 cm up:
    # at the candidate a kink fitted 4.3-5.5 better in chi², the jump moved up to 10 cm
    # back 2.6-7.9 better than the kink; a 5 % ramp's foot, test_online_steps seed 6:
    # -2.5 at the candidate, 3.1 moved, below the 4 a moved edge must gain)
    kink_jump_back_m: float = 0.1
    kink_moved_chi2: float = 4.0  # a jump moved must fit better by this (chi²₁ at 95 %: 3.84)
    max_shadow_m: float = 0.15  # the floor beyond a step down is taken from this far past it at most
    front_rays: int = 3  # the front: this many footprints lie beyond it (a stray ray ahead is not it)
    # A small step up's top told in time, not along the path (see _top_in_time), on this
    # many footprints at least: walk_steps seed 5's 2 cm up 45 (0.09 s); a wall's foot
    # (walk_flat_100m seed 7, 76 s) 8, a ramp (walk_ramp seed 9, 28.9 s) 16.
    top_rays: int = 20


@dataclass(frozen=True)
class Edge:
    s: float
    jump: float  # z beyond minus z before, m
    se: float  # its standard error, m
    level: float  # z of the floor before it, at the edge
    xy: F64  # where the floor before it ends
    first: int  # the footprint (index into the footprints) that first crossed it, in time
    last: int  # the footprint of the floor before it nearest it
    clear_m: float  # past the edge by this, the floor beyond (before: a riser, a shadow)


_EDGE_RAYS = 8  # footprints before the edge that place it
_REMEASURE_M = 0.15  # a step measured again: its edge sought this far either side
_REMEASURE_RISER_M = 0.12
_LEVEL_RAYS = 11  # the running floor level footprints are placed on (rays in time order)
_MAD_TO_SIGMA = 1.4826
_MAD_SE = 1.15  # a normal's sigma from the MAD of n samples: its standard error times sqrt(n)
_SPLIT_SIGMAS = 6.0  # a floor before is two floors (see _split)
# The floor's slope across the path: levels in bins this long along it, the spread to
# the side needed, footprints this far to the side left out, and the outlier cut.
_TILT_BIN_M = 0.2
_TILT_MIN_SPREAD_M = 0.01
_TILT_MAX_SIDE_M = 0.25
_TILT_OUTLIER_SIGMAS = 3.0


def floor_ahead(
    rays: RayPoints, path: Path, lidar: LidarProfile, steps: StepSettings
) -> tuple[Footprints, F64]:
    """The floor footprints of ``rays`` (slam.floor_profile's choice), ordered along the
    path, and each one's reach to the side of the path (m). They are placed again on a
    running floor level of ``_LEVEL_RAYS`` rays in time order: ``floor_footprints``
    places them on one of 101, which for a fifth of a second past a step is the floor
    before it, and those rays would move by the step's height over the beam's slope
    (13 cm for 10 cm), back over the edge for a step down. Where the rays measured them
    is no better: the range noise moves a footprint along the beam, so the farthest
    footprints, those at the front, would be the lowest (and a level from neighbours
    along the path shares that noise)."""
    fp = floor_footprints(rays, path, lidar.sigma, lidar.sigma_per_m, steps)
    if len(fp) < 3:
        return fp, np.zeros(len(fp))
    order = np.argsort(fp.t, kind="stable")
    level = np.empty(len(fp))
    level[order] = median_filter(fp.z[order], size=min(_LEVEL_RAYS, len(fp)), mode="nearest")
    fp = fp.placed(level, path)
    u = path.direction_at(fp.t)
    side = np.einsum("ij,ij->i", fp.xy - fp.origin[:, :2], np.column_stack([-u[:, 1], u[:, 0]]))
    return fp, side


def riser_clear(height: float, direction: F64, st: EdgeSettings) -> float:
    """How far past an edge the footprints are clear of a riser of ``height`` (or of a
    step down's shadow): the guard, and the height over the beams' median slope down
    (``direction``, rows unit): a riser's rays, placed on the floor before it, lie up to
    its height over that slope past it."""
    slope = float(np.median(-direction[:, 2] / np.hypot(direction[:, 0], direction[:, 1])))
    return st.guard_m + abs(height) / slope


def _cumsums(X: F64, z: F64, w: F64) -> tuple[F64, F64, F64]:
    """Cumulative weighted sums over the footprints: of x xᵀ (with the count), x z, z²."""
    wx = X * w[:, None]
    xx = np.einsum("ni,nj->nij", wx, X)
    pad = np.zeros((1,))
    return (
        np.concatenate([np.zeros((1, *xx.shape[1:])), np.cumsum(xx, axis=0)]),
        np.concatenate([np.zeros((1, X.shape[1])), np.cumsum(wx * z[:, None], axis=0)]),
        np.concatenate([pad, np.cumsum(w * z * z)]),
    )


def _solve(xx: F64, xz: F64, zz: F64, axx: F64, axz: F64, n: F64, prior: F64) -> tuple[F64, F64, F64]:
    """Per candidate (rows): the fit's parameters (the regressors', then the jump's),
    the jump's variance at unit noise, and the noise scale² the residuals show. ``xx``,
    ``xz``, ``zz``: sums over all the footprints fitted; ``axx``, ``axz``: over those
    past the edge; ``n``: how many were fitted; ``prior``: the precision of a zero prior
    on each regressor's parameter."""
    m, p = xz.shape
    N = np.zeros((m, p + 1, p + 1))
    N[:, :p, :p] = xx
    N[:, :p, p] = N[:, p, :p] = axx[:, 0, :]
    N[:, p, p] = axx[:, 0, 0]
    N[:, np.arange(p), np.arange(p)] += prior
    rhs = np.concatenate([xz, axz[:, :1]], axis=1)
    ok = np.linalg.det(N) > 0
    N[~ok] = np.eye(p + 1)
    inv = np.linalg.inv(N)
    beta = np.einsum("nij,nj->ni", inv, rhs)
    rss = zz - np.einsum("ni,ni->n", beta, rhs)
    scale2 = np.maximum(rss / np.maximum(n - p - 1, 1), 1.0)
    var = np.where(ok, inv[:, p, p], np.inf)
    return beta, var, scale2


def cross_tilt(fp: Footprints, side: F64) -> float | None:
    """The floor's slope across the path (rad) as the footprints show it: the
    attitude's error about the direction of travel (the window's estimate is off by up
    to a tenth of a radian at times), seen as the head turns from side to side. The
    least-squares slope of height on reach to the side within bins ``_TILT_BIN_M``
    along the path (which take the floor's own shape, steps and ramps, out), again
    without the footprints far off it; None with too little sideways spread to tell.
    Footprints far to the side (a turn's) are left out: they would weigh the most."""
    if len(fp) < 50:
        return None
    near = np.abs(side - np.median(side)) < _TILT_MAX_SIDE_M
    bins = ((fp.s - fp.s[0]) // _TILT_BIN_M).astype(np.int64)
    w = np.where(near, 1.0 / fp.sigma**2, 0.0)
    tilt = 0.0
    for _ in range(2):
        W = np.bincount(bins, w)
        safe = np.maximum(W, 1e-300)
        dz = fp.z - (np.bincount(bins, w * fp.z) / safe)[bins]
        dx = side - (np.bincount(bins, w * side) / safe)[bins]
        den = float(np.sum(w * dx * dx))
        if den * _TILT_MIN_SPREAD_M**-2 < np.sum(w) or np.count_nonzero(w) < 50:
            return None
        tilt = float(np.sum(w * dx * dz) / den)
        resid = np.abs(dz - tilt * dx) / fp.sigma
        w = np.where(near & (resid < _TILT_OUTLIER_SIGMAS * _MAD_TO_SIGMA * np.median(resid[near])), w, 0.0)
    return tilt


def _after_scatter2(beta: F64, axx: F64, axz: F64, azz: F64, n: F64) -> F64:
    """Per candidate, the mean squared residual (in sigmas²) of its fit past the edge:
    a floor, or a mix of two (past two steps) or a wall."""
    m, p = axz.shape
    NA = np.zeros((m, p + 1, p + 1))
    NA[:, :p, :p] = axx
    NA[:, :p, p] = NA[:, p, :p] = axx[:, 0, :]
    NA[:, p, p] = axx[:, 0, 0]
    rhs = np.concatenate([axz, axz[:, :1]], axis=1)
    chi2 = azz - 2 * np.einsum("ni,ni->n", beta, rhs) + np.einsum("ni,nij,nj->n", beta, NA, beta)
    return chi2 / np.maximum(n, 1)


def _scattered(r: F64, st: EdgeSettings) -> bool:
    """Whether the residuals ``r`` (in sigmas) of footprints past an edge scatter more
    than a floor's: by their MAD, over ``max_after_scatter`` and over 1 by
    ``scatter_sigmas`` of its standard error. The floor beyond a stair's first step, its
    tread, is seen on a dozen footprints at first (walk_stair_down seed 3: 11, 1.55
    sigmas), and over a dozen the MAD of a floor's exceeds 1.5 one time in 16."""
    scatter = _MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r))))
    return scatter > max(st.max_after_scatter, 1.0 + st.scatter_sigmas * _MAD_SE / np.sqrt(len(r)))


def _top_in_time(t: F64, z: F64, after: NDArray[np.bool_], least: int) -> NDArray[np.bool_]:
    """The footprints of ``after`` (past an edge up) from the time the beam came onto
    the step's top: where the later ones lie the most standard errors above the earlier
    ones (the riser's, climbed first), at least ``least`` of them after; none if fewer.
    Along the path the two are mixed: past a small step the beam can nod back before it
    is clear of the riser's footprints (walk_steps seed 5's 2 cm up: on its top 0-2 cm
    past the edge for 0.1 s, then back on the riser, all within 6 cm of the edge)."""
    idx = np.flatnonzero(after)
    idx = idx[np.argsort(t[idx], kind="stable")]
    n = len(idx)
    top = np.zeros(len(t), dtype=bool)
    if n < least + 2:
        return top
    cut = np.arange(2, n - least + 1)
    head = np.cumsum(z[idx])[cut - 1]
    apart = ((z[idx].sum() - head) / (n - cut) - head / cut) * np.sqrt(cut * (n - cut) / n)
    top[idx[cut[np.argmax(apart)] :]] = True
    return top


def _rise(t: F64, z: F64, w: F64) -> float:
    """The weighted least-squares slope of z in time (m/s)."""
    tc = t - np.average(t, weights=w)
    den = float(np.sum(w * tc * tc))
    return float(np.sum(w * tc * z) / den) if den > 0 else 0.0


def _refit(
    X: F64, z: F64, w: F64, fitted: NDArray[np.bool_], after: NDArray[np.bool_], st: EdgeSettings, prior: F64
) -> tuple[float, float, F64] | None:
    """The jump, its standard error and all the parameters of one fit over the
    footprints ``fitted``, those of ``after`` past the edge; None when too few lie on
    either side."""
    n_after = np.count_nonzero(after)
    n = np.count_nonzero(fitted)
    if n - n_after < st.min_before_rays or n_after < st.min_after_rays:
        return None
    xx, xz, zz = (c[-1:] for c in _cumsums(X[fitted], z[fitted], w[fitted]))
    ax, az = (c[-1:] for c in _cumsums(X[after], z[after], w[after])[:2])
    beta, var, scale2 = _solve(xx, xz, zz, ax, az, np.array([n]), prior)
    return float(beta[0, -1]), float(np.sqrt(var[0] * scale2[0] + st.pose_sigma_m**2)), beta[0]


def kink_margin(
    X: F64, z: F64, w: F64, s: F64, e: float, reach: float, st: EdgeSettings, prior: F64, back: float = 0.0
) -> float:
    """How much worse (chi² at unit noise) the best kink explains the footprints than a
    jump at ``e``: the floor continuous, its slope changing by at most
    ``max_slope_change`` somewhere from ``reach`` before ``e`` on, against one slope
    and a jump. A ramp's foot or top is a kink (the floor beyond keeps rising, or
    stops); a step a jump (the floor beyond it level and parallel to the one before).
    Each model's least squares from its normal equations: the regressors ``X`` shared,
    one column of its own (the jump's step, or the kink's bend at each break);
    ``prior``: the precisions of the regressors' zero priors (the jump's fit's). The
    kink's bend is placed where it fits best, and so may the jump's edge be, from
    ``back`` before ``e`` to ``e``: moved, it must fit better by ``kink_moved_chi2``."""
    breaks = np.arange(max(e - reach, float(s.min())), min(e + st.after_m, float(s.max())), st.grid_m)
    if not len(breaks):
        return np.inf
    jumps = e - np.arange(0.0, back + st.grid_m / 2, st.grid_m)
    cols = np.vstack(
        [(s[None, :] > jumps[:, None]).astype(np.float64), np.maximum(s[None, :] - breaks[:, None], 0.0)]
    )
    wx = X * w[:, None]
    xx, xz, zz = X.T @ wx + np.diag(prior), wx.T @ z, float(np.sum(w * z * z))
    xc, cc, cz = wx.T @ cols.T, (cols * cols) @ w, cols @ (w * z)  # (p, m), (m,), (m,)
    m, p = len(cols), X.shape[1]
    N = np.empty((m, p + 1, p + 1))
    N[:, :p, :p], N[:, :p, p], N[:, p, :p], N[:, p, p] = xx, xc.T, xc.T, cc
    rhs = np.column_stack([np.broadcast_to(xz, (m, p)), cz])
    beta = np.linalg.solve(N, rhs[..., None])[..., 0]
    free = zz - np.einsum("mi,mi->m", beta, rhs)  # the residuals' and the priors' chi²
    # chi² is convex in the change: past the bound, its least is at the bound
    j = len(jumps)
    c = np.clip(beta[j:, -1], -st.max_slope_change, st.max_slope_change)
    held_xz = xz[:, None] - c * xc[:, j:]
    held_zz = zz - 2 * c * cz[j:] + c * c * cc[j:]
    held = held_zz - np.einsum("im,im->m", held_xz, np.linalg.solve(xx, held_xz))
    kink = np.where(np.abs(beta[j:, -1]) <= st.max_slope_change, free[j:], held)
    moved = np.where(np.arange(j) > 0, st.kink_moved_chi2, 0.0)  # one more parameter fitted
    return float(kink.min() - (free[:j] + moved).min())


def _prior(st: EdgeSettings, level: bool = False) -> F64:
    """Prior precisions of level, slope, drift and tilt (``level``: from a level floor)."""
    slope, drift = (st.level_slope_sigma, st.level_drift_sigma) if level else (st.slope_sigma, st.drift_sigma)
    return np.array([0.0, slope**-2, drift**-2, st.tilt_sigma**-2])


def _trend(beta: F64, speed: float) -> F64:
    """The floor's slope along the path from fits' parameters ``beta`` (level, slope,
    drift, ...), the IMU track's drift counted in: at ``speed`` it looks like a slope."""
    return beta[..., 1] + beta[..., 2] / max(speed, 0.1)


def _one_floor(r: F64, st: EdgeSettings) -> bool:
    """Whether the residuals ``r`` (m, in s order) of a floor's footprints lie on one
    floor: split after a tenth, a quarter or half of them, the two parts no further
    apart than noise or the smallest step (a stair's tread before the floor past it
    holds a tenth of the footprints, at most)."""
    spread = _MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r))))
    for share in (0.1, 0.25, 0.5):
        cut = int(share * len(r))
        if min(cut, len(r) - cut) < st.min_after_rays:
            continue
        near, far = r[:cut], r[cut:]
        apart = abs(float(np.median(far) - np.median(near)))
        if apart > max(st.min_step_m, 4.0 * 1.25 * spread * np.sqrt(1 / len(near) + 1 / len(far))):
            return False
    return True


def _split(r: F64, least: float, st: EdgeSettings) -> bool:
    """Whether the residuals ``r`` (m, in s order) of a floor's fit lie on two floors:
    split anywhere from a tenth to nine tenths of them, the two parts' means apart by
    more than ``least``, the smallest step and ``_SPLIT_SIGMAS`` their standard error (a
    step inside, fitted through by one line, leaves about half its height between
    them)."""
    n = len(r)
    cut = np.arange(max(n // 10, 1), n - max(n // 10, 1))
    if not len(cut):
        return False
    spread = _MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r))))
    total, head = float(r.sum()), np.cumsum(r)[cut - 1]
    apart = np.abs(head / cut - (total - head) / (n - cut))
    limit = np.maximum(max(least, st.min_step_m), _SPLIT_SIGMAS * spread * np.sqrt(1 / cut + 1 / (n - cut)))
    return bool(np.any(apart > limit))


def measure_step(
    fp: Footprints,
    side: F64,
    last: float,
    height: float,
    floor_from: float,
    to: float,
    settings: EdgeSettings,
) -> tuple[float, tuple[int, int]] | None:
    """A step found before, measured again on the footprints of a later check: its jump
    (signed) and how many footprints measured it on its weaker and its stronger side
    (the floor beyond comes in as the beam moves on; the floor before leaves the
    window). ``last``: where the floor before it ended when it was found (the footprint
    nearest the edge); ``height``: its height as known now (signed); the floor before
    from ``floor_from``, the floor beyond up to ``to`` (the front, or the next step's
    edge). The edge is sought again within ``_REMEASURE_M`` of ``last`` (a riser's rays
    or a short floor beyond can put it a decimetre off when found), the fit is
    ``find_edge``'s, again without the footprints far off it, and it leaves out the
    shadow past a step down and, past a step up, its riser's face as high as
    ``_REMEASURE_RISER_M`` at least: found on a riser's foot, a 10 cm step measured 5
    cm, and so did the riser's rays it left in when measured again. None while either
    floor has too few footprints, or either floor is no one floor (its near and far
    halves apart: a stair's next tread not yet told apart)."""
    st = settings
    if len(fp) < st.min_before_rays + st.min_after_rays:
        return None
    if height > 0:
        clear = riser_clear(max(height, _REMEASURE_RISER_M), fp.direction, st)
    else:
        clear = min(riser_clear(height, fp.direction, st), st.max_shadow_m)
    s0, t0 = float(fp.s[-1]), float(fp.t.max())
    s, z = fp.s - s0, fp.z
    X = np.column_stack([np.ones(len(s)), s, fp.t - t0, side - side.mean()])
    w = 1.0 / fp.sigma**2
    xx, xz, zz = _cumsums(X, z, w)
    e = np.arange(last - _REMEASURE_M, last + _REMEASURE_M, st.grid_m) - s0
    b0 = np.searchsorted(s, np.maximum(e - st.before_m, floor_from - s0))
    b1 = np.searchsorted(s, e - st.guard_m)
    a0 = np.searchsorted(s, e + clear)
    a1 = np.searchsorted(s, np.minimum(to - s0, e + clear + st.before_m), side="right")
    n_before, n_after = b1 - b0, a1 - a0
    axx, axz = xx[a1] - xx[a0], xz[a1] - xz[a0]
    sums = (xx[b1] - xx[b0] + axx, xz[b1] - xz[b0] + axz, zz[b1] - zz[b0] + zz[a1] - zz[a0])
    beta, _, scale2 = _solve(*sums, axx, axz, n_before + n_after, _prior(st))
    jump = beta[:, -1]
    # the edge where the two floors fit best (the riser's rays taken in either, a fit
    # of more footprints, would measure the jump more surely and be further off)
    rss = sums[2] - np.einsum("ni,ni->n", beta, np.concatenate([sums[1], axz[:, :1]], axis=1))
    n = n_before + n_after
    ok = (n_before >= st.min_before_rays) & (n_after >= st.min_after_rays) & (jump * height > 0)
    if not ok.any():
        return None
    k = int(np.argmin(np.where(ok, rss / np.maximum(n - beta.shape[1], 1), np.inf)))
    fitted = np.zeros(len(fp), dtype=bool)
    fitted[b0[k] : b1[k]] = fitted[a0[k] : a1[k]] = True
    after = np.zeros(len(fp), dtype=bool)
    after[a0[k] : a1[k]] = True
    resid = (z - X @ beta[k, :-1] - jump[k] * after) / fp.sigma
    keep = np.abs(resid) <= st.outlier_sigmas * np.sqrt(scale2[k])
    # on a level floor, its slope and the drift held as find_edge holds them
    speed = (s[-1] - s[0]) / max(float(np.ptp(fp.t)), 1e-9)
    flat = abs(_trend(beta[k], speed)) < st.flat_slope
    refit = _refit(X, z, w, fitted & keep, after & keep, st, _prior(st, level=flat))
    if refit is None:
        return None
    jump_k, se_k, params = refit
    r = z - X @ params[:-1] - jump_k * after
    if not (_one_floor(r[fitted & keep & ~after], st) and _one_floor(r[after & keep], st)):
        return None
    if abs(jump_k) < st.significance * se_k:
        return None
    sides = sorted((int(np.count_nonzero(after & keep)), int(np.count_nonzero(fitted & keep & ~after))))
    return jump_k, (sides[0], sides[1])


def find_edge(
    fp: Footprints, side: F64, floor_from: float, settings: EdgeSettings, edges_from: float = -np.inf
) -> Edge | None:
    """The step whose edge the newest footprints have just crossed, if any. ``fp``:
    ordered by ``s``; ``side``: each one's reach to the side of the path (m);
    ``floor_from``: no floor before this (the last step's edge), ``edges_from``: no
    edge before this."""
    st = settings
    if len(fp) < st.min_before_rays + st.min_after_rays:
        return None
    front = float(fp.s[-st.front_rays])
    lo_e = max(front - st.after_m, floor_from + st.guard_m, edges_from)
    grid = np.arange(front - st.min_after_m, lo_e, -st.grid_m)
    if not len(grid):
        return None
    # each candidate with a short, a middling and the full stretch past it: a long one
    # measures a small step best, a short one a tread between two steps (a stair)
    lengths = st.after_m * np.array([1.0, 2.0, 3.0]) / 3.0
    edges, after = np.repeat(grid, len(lengths)), np.tile(lengths, len(grid))
    s0, t0 = float(fp.s[-1]), float(fp.t.max())
    s, t, z = fp.s - s0, fp.t - t0, fp.z
    X = np.column_stack([np.ones(len(s)), s, t, side - side.mean()])
    w = 1.0 / fp.sigma**2
    xx, xz, zz = _cumsums(X, z, w)
    e = edges - s0
    b1 = np.searchsorted(s, e - st.guard_m)
    a0 = np.searchsorted(s, e + st.guard_m)
    a1 = np.searchsorted(s, e + after)
    axx, axz = xx[a1] - xx[a0], xz[a1] - xz[a0]

    def fit(before_m: float, prior: F64) -> tuple[NDArray[np.int64], F64, F64, F64]:
        b0 = np.searchsorted(s, np.maximum(e - before_m, floor_from - s0))
        sums = (xx[b1] - xx[b0] + axx, xz[b1] - xz[b0] + axz, zz[b1] - zz[b0] + zz[a1] - zz[a0])
        return b0, *_solve(*sums, axx, axz, b1 - b0 + a1 - a0, prior)

    b0, beta, var, scale2 = fit(st.before_m, _prior(st))
    # Down from a level floor, a longer stretch of it measures the jump more surely
    # (walk_steps: four 1.5 cm steps more found at 1.3 m than at 1.0; at 1.5 m seed 5's
    # 1.5 cm down too, at 5.04 standard errors, 4.43 at 1.3; the window's footprints
    # span 1.7-1.9 m). Not up: a ramp's foot, its floor before as level, fits a jump of
    # 1.5-1.8 cm that a kink explains no better over a quarter metre of ramp; nor from a
    # slope (a ramp's top), its slope along the path with the drift the IMU's track has
    # (it looks the same) over ``level_slope``.
    long = fit(st.level_before_m, _prior(st))
    speed = (s[-1] - s[0]) / max(float(t.max() - t.min()), 1e-9)
    level = np.abs(_trend(long[1], speed)) < st.level_slope
    take = level & (long[1][:, -1] < 0)
    # From a floor level on its own (a line through it alone: with the jump, a ramp's
    # part past a foot fits as level and a step), the floor's slope held level, and the
    # drift held to what the walks show (walk_flat_100m: 0.2 % median, 1.4 % at p95 in
    # slope): a small step's standard error half the free fit's.
    b0_long = long[0]
    xxb = xx[b1] - xx[b0_long] + np.diag(_prior(st))
    xxb[:, 0, 0] += 1e-12  # an empty stretch stays solvable (and is no floor)
    trend = np.linalg.solve(xxb, (xz[b1] - xz[b0_long])[..., None])[..., 0]
    flat = np.abs(_trend(trend, speed)) < st.flat_slope
    flat &= b1 - b0_long >= st.min_before_rays
    tight = fit(st.level_before_m, _prior(st, level=True))
    for chosen, by in ((take, long), (flat, tight)):
        b0 = np.where(chosen, by[0], b0)
        beta = np.where(chosen[:, None], by[1], beta)
        var, scale2 = np.where(chosen, by[2], var), np.where(chosen, by[3], scale2)
    n_before, n_after = b1 - b0, a1 - a0
    se = np.sqrt(var * scale2 + st.pose_sigma_m**2)
    jump = beta[:, -1]
    stat = np.abs(jump) / se
    valid = (n_before >= st.min_before_rays) & (n_after >= st.min_after_rays)
    valid &= _after_scatter2(beta, axx, axz, zz[a1] - zz[a0], n_after) <= st.max_after_scatter**2
    if not valid.any():
        return None
    k = int(np.argmax(np.where(valid, stat, -np.inf)))
    if stat[k] < st.significance or abs(jump[k]) < st.min_step_m:
        return None
    prior = _prior(st, level=bool(flat[k]))
    # the best candidate again, without the footprints far off its fit
    use = np.zeros(len(fp), dtype=bool)
    use[b0[k] : b1[k]] = use[a0[k] : a1[k]] = True
    past = np.zeros(len(fp))
    past[a0[k] : a1[k]] = 1.0
    fit = X @ beta[k, :-1] + jump[k] * past
    resid = (z - fit) / fp.sigma
    if _scattered(resid[a0[k] : a1[k]], st):
        return None  # no floor beyond: a wall ahead, the floor cut by the beam's turn
    use &= np.abs(z - fit) <= st.outlier_sigmas * np.sqrt(scale2[k]) * fp.sigma
    crossed = np.flatnonzero(use & (past > 0))
    fitted = _refit(X, z, w, use, use & (past > 0), st, prior)
    if fitted is None:
        return None
    jump_k, se_k, params = fitted
    if not st.min_step_m <= abs(jump_k) <= st.max_step_m or abs(jump_k) < st.significance * se_k:
        return None
    # Down, the floor before one floor: a step up in it (walk_steps seed 5: a 10 cm step
    # up held back as its riser climbed like a wall; seed 2: past a 10 cm step up
    # warned of) tilts the fit's floor through it, and the floor beyond, level, lies
    # under the line (3.8 and 4.9 cm down, its parts 1.6 and 1.9 cm apart). Apart by
    # a quarter of the jump at least: a pause at a stair's top folds the track's drift
    # onto the floor before (walk_stair_down seed 3: 2.4 cm apart before 22 cm down).
    before_only = use & (past == 0)
    if jump_k < 0 and _split(z[before_only] - X[before_only] @ params[:-1], -jump_k / 4, st):
        return None
    # Past a step up, the riser's face: its rays, placed on the floor before it, lie up
    # to the step's height over the beam's slope past the edge, between the two floors
    # (a tenth of a 10 cm step's height off), and climb as fast as a wall's. The floor
    # beyond them must be level and give the height; a wall ahead goes on climbing.
    clear = riser_clear(jump_k, fp.direction[crossed], st)  # a riser up, the shadow down
    if jump_k > 0:
        beyond = use & (past > 0) & (s >= e[k] + clear)
        # a small step's top told in time instead (the kink test then tells a ramp's
        # foot); a high riser's foot would pass for one (walk_steps seed 11's 10 cm up,
        # the beam on it 0.2 s, read as 4.0 cm up, then its top as 3.4 cm down)
        in_time = np.count_nonzero(beyond) < st.min_after_rays and jump_k < st.kink_max_jump_m
        if in_time:
            beyond = _top_in_time(t, z, use & (past > 0), st.top_rays)
        if np.count_nonzero(beyond) < st.min_after_rays:
            return None  # wait for the floor beyond the riser
        if _rise(t[beyond], z[beyond], w[beyond]) > st.max_rise_m_s:
            return None  # a wall ahead: the beam climbs it as the head comes nearer
        if np.ptp(s[beyond]) < st.min_advance * speed * np.ptp(t[beyond]) - st.nod_reach_m:
            return None  # a wall's foot: the footprints held at it as the head comes nearer
        refit = _refit(X, z, w, use & (past == 0) | beyond, beyond, st, prior)
        if refit is None:
            return None
        jump_k, se_k, params = refit
        if not st.min_step_m <= jump_k <= st.max_step_m or jump_k < st.significance * se_k:
            return None
        if in_time and jump_k >= st.kink_max_jump_m:
            return None  # no small step: a high riser's foot
    if abs(jump_k) < st.kink_max_jump_m:
        floors = use & (past == 0) | beyond if jump_k > 0 else use
        reach = st.level_before_m if take[k] or flat[k] else st.before_m
        back = st.kink_jump_back_m if jump_k > 0 else 0.0
        margin = kink_margin(X[floors], z[floors], w[floors], s[floors], float(e[k]), reach, st, prior, back)
        if margin / scale2[k] < st.kink_min_margin:
            return None  # a ramp's foot or top
    before = np.flatnonzero(use & (past == 0))
    near = before[-_EDGE_RAYS:]
    # Up, the floor before as the fit has it at the footprints nearest the edge, not
    # theirs: they take in its riser (walk_steps seed 5: 5 cm above the floor before a
    # 10 cm step, so the floor beyond, where the newest rays lay, was 5 cm off). Down,
    # theirs: there is no riser, and down a stair the fit's floor before can be a mix
    # (walk_stair_down seed 3, after a pause at the top: 11 cm above them).
    level = float(np.median(X[near] @ params[:-1] if jump_k > 0 else z[near]))
    xy = fp.xy[near].mean(axis=0)
    first = int(crossed[np.argmin(fp.t[crossed])])
    # Down, a stair's next tread is seen from 0.07 m past the edge's last footprint on
    # (0.15 m of it), within the shadow (0.2 m for 15 cm): the floor beyond is taken
    # from ``max_shadow_m`` on (nodding back over the edge, the floor before's
    # footprints lie up to 0.15 m past it in later checks' placements; 0.1 took 10 of
    # them for the floor beyond a 10 cm step down, and a 3 cm step up on level floor).
    clear = clear if jump_k > 0 else min(clear, st.max_shadow_m)
    return Edge(float(edges[k]), jump_k, se_k, level, xy, first, int(before[-1]), clear)
