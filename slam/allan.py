"""Allan deviation of a sensor held still, and the noise figures read off it.

With white noise of density N and a rate random walk K, the Allan deviation is
sigma(tau)^2 = N^2 / tau + K^2 tau / 3 (+ a flicker floor near its minimum), so N is read
on the -1/2 slope at short tau and K on the +1/2 slope at long tau. A recording too short
to reach the +1/2 slope still bounds K: K <= sigma(tau) sqrt(3 / tau) at every tau.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from slam.errors import InputError
from slam.stationary import stationary_intervals
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
WHITE_BAND_S = (0.1, 1.0)  # the -1/2 slope: above the sensors' filters, below their bias drift
FLICKER = 0.664  # sigma's minimum over the bias instability
MIN_STILL_S = 2.0  # shorter still stretches add little and may be pauses of a motion


def log_taus(dt: float, longest_s: float, per_decade: int = 8) -> F64:
    """Averaging times from one sample to a third of ``longest_s``, log-spaced, whole samples."""
    m = np.unique(np.round(np.logspace(0, np.log10(max(longest_s / 3 / dt, 1.0)), 1 + 8 * per_decade)))
    return m * dt


def allan_deviation(segments: Sequence[F64], dt: float, taus: F64) -> F64:
    """Overlapping Allan deviation (len(taus), axes), pooled over still segments (each
    (n_i, axes), sampled every dt); NaN where no segment is 2 tau long."""
    taus = np.asarray(taus, dtype=np.float64)
    axes = segments[0].shape[1]
    total = np.zeros((len(taus), axes))
    count = np.zeros(len(taus))
    for x in segments:
        theta = np.concatenate([np.zeros((1, axes)), np.cumsum(x - x.mean(axis=0), axis=0) * dt])
        for i, tau in enumerate(taus):
            m = round(tau / dt)
            if 2 * m >= len(theta):
                continue
            d = theta[2 * m :] - 2 * theta[m:-m] + theta[: -2 * m]
            total[i] += np.sum(d * d, axis=0) / (2 * tau * tau)
            count[i] += len(d)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(total / count[:, None])


def white_noise_density(taus: F64, adev: F64, band_s: tuple[float, float] = WHITE_BAND_S) -> F64:
    """N per axis: the -1/2 line fitted (in log) to sigma over ``band_s``."""
    sel = (taus >= band_s[0]) & (taus <= band_s[1]) & np.isfinite(adev).all(axis=1)
    return np.exp(np.mean(np.log(adev[sel] * np.sqrt(taus[sel])[:, None]), axis=0))


def random_walk_bound(taus: F64, adev: F64) -> F64:
    """The largest K per axis the deviation allows: min over tau of sigma sqrt(3 / tau)."""
    return np.nanmin(adev * np.sqrt(3.0 / taus)[:, None], axis=0)


def bias_instability(adev: F64) -> F64:
    return np.nanmin(adev, axis=0) / FLICKER


def still_segments(
    t: F64, x: F64, intervals: Sequence[tuple[float, float]], trim_s: float = 0.25
) -> list[F64]:
    """The rows of ``x`` inside each still interval, less ``trim_s`` at both ends (the
    detector's windows reach into the motion around them)."""
    out = []
    for a, b in intervals:
        sel = (t >= a + trim_s) & (t <= b - trim_s)
        if sel.sum() > 2:
            out.append(x[sel])
    return out


def drift_random_walk(
    t: F64, x: F64, intervals: Sequence[tuple[float, float]], trim_s: float = 0.25
) -> float:
    """The random walk (units/s/sqrt(Hz)) that explains the change of the mean of ``x``
    from the first still interval to the last: RMS over axes of the change over the
    root of the time between their middles. NaN with fewer than two intervals."""
    if len(intervals) < 2:
        return float("nan")
    first, last = still_segments(t, x, [intervals[0], intervals[-1]], trim_s)
    gap = (intervals[-1][0] + intervals[-1][1] - intervals[0][0] - intervals[0][1]) / 2
    change = last.mean(axis=0) - first.mean(axis=0)
    return float(np.sqrt(np.mean(change**2)) / np.sqrt(gap))


def still_noise(imu: ImuSamples, min_still_s: float = MIN_STILL_S) -> dict[str, float]:
    """The noise figures of a recording's still stretches (slam.stationary) of at least
    ``min_still_s``: white noise density, bias instability, the walk's bound (per sensor, the
    mean or largest over axes) and the walk from the drift; densities in SI units."""
    intervals = [iv for iv in stationary_intervals(imu) if iv[1] - iv[0] >= min_still_s]
    if not intervals:
        raise InputError(f"no still stretch of {min_still_s:g} s or more: no noise figures")
    dt = float(np.median(np.diff(imu.t)))
    longest = max(b - a for a, b in intervals)
    taus = log_taus(dt, longest)
    figures: dict[str, float] = {
        "still_s": float(sum(b - a for a, b in intervals)),
        "stretches": len(intervals),
        "longest_s": float(longest),
    }
    for key, x in (("gyro", imu.gyro), ("accel", imu.accel)):
        adev = allan_deviation(still_segments(imu.t, x, intervals), dt, taus)
        figures[f"{key}_density"] = float(np.mean(white_noise_density(taus, adev)))
        figures[f"{key}_instability"] = float(np.max(bias_instability(adev)))
        figures[f"{key}_walk_bound"] = float(np.max(random_walk_bound(taus, adev)))
    figures["gyro_walk_drift"] = drift_random_walk(imu.t, imu.gyro, intervals)
    norm = np.linalg.norm(imu.accel, axis=1, keepdims=True)
    figures["accel_walk_drift"] = drift_random_walk(imu.t, norm, intervals)  # along gravity only
    figures["drift_span_s"] = float(intervals[-1][0] - intervals[0][1]) if len(intervals) > 1 else 0.0
    return figures
