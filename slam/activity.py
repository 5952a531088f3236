"""Standing (the head turning about the neck) versus moving (walking), from the IMU.

Walking shakes the specific force at the step frequency (a few m/s^2 at a brisk pace,
0.5-1 at a slow one); turning the head about the neck does too, by the tangential and
centripetal accelerations of the IMU about the neck pivot (up to 0.7 m/s^2 in the step
band in fast sweeps, as much as a slow walk). So that part is taken out first: the
acceleration a head turning about a fixed pivot gives the IMU, from the gyro
(``alpha x r + omega x (omega x r)``, r the IMU from the pivot), is subtracted from the
specific force; then its magnitude is band-passed over the step band, its RMS taken
over a sliding window, and the walk called moving where that is above a threshold.
Short runs of either kind are absorbed by their neighbours.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from slam.config import HeadModel
from slam.stationary import intervals_of
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
# From 1.2 Hz: a slow real walk (Aria, 0.73 m/s) steps at 1.6 Hz, a brisk one at 2.
STEP_BAND_HZ = (1.2, 2.5)
WINDOW_S = 2.0
# RMS of |f| in the step band, m/s^2, without the pivot's share taken out (the online
# detector's measure, slam.online.standing): fast head sweeps reach 0.7, brisk walking
# (a head bob of a few cm at 2 Hz) is above 2.
MOVING_RMS_M_S2 = 1.2
# The same less the head's turn about the pivot (``step_band_rms``): the simulated
# sweeps at most 0.11, the real slow walk (walk_aria) at least 0.48, a brisk walk 1.05.
MOVING_RESIDUAL_RMS_M_S2 = 0.3
MIN_RUN_S = 1.0
DEFAULT_PIVOT_IN_IMU = np.array(HeadModel().pivot_in_imu, dtype=np.float64)


def turning_acceleration(imu: ImuSamples, pivot_in_imu: F64) -> F64:
    """(N, 3) the IMU's acceleration in its own frame were the head only turning about
    the pivot at ``pivot_in_imu`` (the IMU frame)."""
    r = -np.asarray(pivot_in_imu, dtype=np.float64)
    w = imu.gyro
    alpha = np.gradient(w, imu.t, axis=0) if len(imu) > 1 else np.zeros_like(w)
    return np.cross(alpha, r) + np.cross(w, np.cross(w, r))


def step_band_rms(
    imu: ImuSamples, window_s: float = WINDOW_S, pivot_in_imu: F64 = DEFAULT_PIVOT_IN_IMU
) -> F64:
    """RMS over ``window_s`` of |specific force less the head's turn about the pivot|,
    band-passed to the step frequencies."""
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    magnitude = np.linalg.norm(imu.accel - turning_acceleration(imu, pivot_in_imu), axis=1)
    sos = butter(2, STEP_BAND_HZ, btype="bandpass", fs=rate, output="sos")
    band = sosfiltfilt(sos, magnitude - magnitude.mean()) if len(imu) > 30 else np.zeros(len(imu))
    w = max(1, round(window_s * rate))
    power = np.convolve(band**2, np.ones(w) / w, mode="same")
    return np.sqrt(power)


def moving_mask(
    imu: ImuSamples,
    threshold: float = MOVING_RESIDUAL_RMS_M_S2,
    pivot_in_imu: F64 = DEFAULT_PIVOT_IN_IMU,
) -> NDArray[np.bool_]:
    """True for every IMU sample taken while moving."""
    moving = step_band_rms(imu, pivot_in_imu=pivot_in_imu) > threshold
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    return _absorb_short_runs(moving, round(MIN_RUN_S * rate))


def standing_intervals(
    imu: ImuSamples, pivot_in_imu: F64 = DEFAULT_PIVOT_IN_IMU
) -> list[tuple[float, float]]:
    """(t_start, t_end) of every stretch of standing."""
    return intervals_of(imu.t, ~moving_mask(imu, pivot_in_imu=pivot_in_imu))


def _absorb_short_runs(mask: NDArray[np.bool_], min_len: int) -> NDArray[np.bool_]:
    out = mask.copy()
    edges = np.flatnonzero(np.diff(out.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(out)]])
    for b0, b1 in itertools.pairwise(bounds):
        if b1 - b0 < min_len and b0 > 0 and b1 < len(out):
            out[b0:b1] = out[b0 - 1]
    return out
