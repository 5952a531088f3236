"""Where the IMU stands still: for start-up (gravity, gyro bias) and standing vs walking.

A stretch of at least ``min_duration_s`` is stationary when, over it, the standard
deviation of every gyro axis stays below ``gyro_thresh_rad_s``, of every accelerometer
axis below ``accel_thresh_m_s2``, and the mean rotation rate below ``max_rate_rad_s``.
Spreads rather than magnitudes: a gyro's turn-on bias (±0.09 rad/s on an ICM-20948) is
constant and must not hide a still start, while a tilt of the head shifts gravity across
the accelerometer axes and shows up there. Windows are counted in samples of the median
period and moved one sample at a time (cumulative sums, no loop); none spans a gap in
the data (``slam.repair.GAP_FACTOR``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slam.config import SmootherSettings
from slam.repair import GAP_FACTOR
from slam.walk import F64, ImuSamples

_DEFAULTS = SmootherSettings()
# Standing with the head held still: accelerometer noise (~0.03 m/s² at 375 Hz) plus
# sway; walking swings the axes by metres per s².
ACCEL_THRESH_M_S2 = 0.2
# A steady turn about the vertical moves neither spread; it shows as a mean rate above
# any plausible gyro bias (±5 dps = 0.09 rad/s on the ICM-20948 and MPU-9255).
MAX_RATE_RAD_S = 0.3


def _window_stats(x: F64, w: int) -> tuple[F64, F64]:
    """Per-axis mean and standard deviation of every window of ``w`` rows (the windows
    starting at rows 0 .. N-w)."""
    centre = x.mean(axis=0)
    x = x - centre  # centring keeps E[x²] - E[x]² from cancelling
    c1 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)])
    mean = (c1[w:] - c1[:-w]) / w
    var = (c2[w:] - c2[:-w]) / w - mean * mean
    return mean + centre, np.sqrt(np.maximum(var, 0.0))


def stationary_mask(
    imu: ImuSamples,
    gyro_thresh_rad_s: float = _DEFAULTS.stationary_gyro_rad_s,
    accel_thresh_m_s2: float = ACCEL_THRESH_M_S2,
    min_duration_s: float = _DEFAULTS.stationary_min_s,
    max_rate_rad_s: float = MAX_RATE_RAD_S,
) -> NDArray[np.bool_]:
    """True for every IMU sample inside a still stretch of at least ``min_duration_s``."""
    n = len(imu)
    if n < 2:
        return np.zeros(n, dtype=bool)
    period = float(np.median(np.diff(imu.t)))
    w = max(2, round(min_duration_s / period)) if period > 0 else n + 1
    if w > n:
        return np.zeros(n, dtype=bool)
    g_mean, g_std = _window_stats(imu.gyro, w)
    _, a_std = _window_stats(imu.accel, w)
    # no window across a gap in the data: whatever happened in it is unknown
    gaps = np.concatenate([[0], np.cumsum(np.diff(imu.t) > GAP_FACTOR * period)])
    still = (
        (g_std.max(axis=1) < gyro_thresh_rad_s)
        & (a_std.max(axis=1) < accel_thresh_m_s2)
        & (np.linalg.norm(g_mean, axis=1) < max_rate_rad_s)
        & (gaps[w - 1 :] == gaps[: n - w + 1])
    )
    # a sample is covered when a still window starts within the w samples up to it
    starts = np.concatenate([[0], np.cumsum(still)])
    idx = np.arange(n)
    lo = np.clip(idx - w + 1, 0, len(still))
    hi = np.clip(idx + 1, 0, len(still))
    return (starts[hi] - starts[lo]) > 0


def intervals_of(t: F64, mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """The (t_start, t_end) of each run of True in ``mask``; a gap in ``t`` ends a run."""
    if not mask.any():
        return []
    dt = np.diff(t)
    broken = dt > GAP_FACTOR * float(np.median(dt)) if len(dt) else np.zeros(0, dtype=bool)
    starts = mask & np.concatenate([[True], ~mask[:-1] | broken])
    ends = mask & np.concatenate([~mask[1:] | broken, [True]])
    return [(float(a), float(b)) for a, b in zip(t[starts], t[ends], strict=True)]


def stationary_intervals(
    imu: ImuSamples,
    gyro_thresh_rad_s: float = _DEFAULTS.stationary_gyro_rad_s,
    accel_thresh_m_s2: float = ACCEL_THRESH_M_S2,
    min_duration_s: float = _DEFAULTS.stationary_min_s,
    max_rate_rad_s: float = MAX_RATE_RAD_S,
) -> list[tuple[float, float]]:
    """The still stretches of ``stationary_mask`` as (t_start, t_end) in walk seconds."""
    mask = stationary_mask(imu, gyro_thresh_rad_s, accel_thresh_m_s2, min_duration_s, max_rate_rad_s)
    return intervals_of(imu.t, mask)
