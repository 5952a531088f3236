"""Standing (the head turning about the neck) versus moving (walking), from the IMU.

Walking shakes the specific force's magnitude at the step frequency (1.5-2.5 Hz, a few
m/s^2); turning the head about the neck barely changes it (the tangential and
centripetal accelerations are small and mostly across gravity). So: band-pass |f| over
the step band, take its RMS over a sliding window, and call the walk moving where it is
above a threshold. Short runs of either kind are absorbed by their neighbours.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from slam.stationary import intervals_of
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
STEP_BAND_HZ = (1.5, 2.5)
WINDOW_S = 2.0
# RMS of |f| in the step band, m/s^2: fast head sweeps reach 0.5, walking (a head bob of
# a few cm at 2 Hz) is above 2.
MOVING_RMS_M_S2 = 1.2
MIN_RUN_S = 1.0


def step_band_rms(imu: ImuSamples, window_s: float = WINDOW_S) -> F64:
    """RMS over ``window_s`` of |specific force| band-passed to the step frequencies."""
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    magnitude = np.linalg.norm(imu.accel, axis=1)
    sos = butter(2, STEP_BAND_HZ, btype="bandpass", fs=rate, output="sos")
    band = sosfiltfilt(sos, magnitude - magnitude.mean()) if len(imu) > 30 else np.zeros(len(imu))
    w = max(1, round(window_s * rate))
    power = np.convolve(band**2, np.ones(w) / w, mode="same")
    return np.sqrt(power)


def moving_mask(imu: ImuSamples, threshold: float = MOVING_RMS_M_S2) -> NDArray[np.bool_]:
    """True for every IMU sample taken while moving."""
    moving = step_band_rms(imu) > threshold
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    return _absorb_short_runs(moving, round(MIN_RUN_S * rate))


def standing_intervals(imu: ImuSamples) -> list[tuple[float, float]]:
    """(t_start, t_end) of every stretch of standing."""
    return intervals_of(imu.t, ~moving_mask(imu))


def _absorb_short_runs(mask: NDArray[np.bool_], min_len: int) -> NDArray[np.bool_]:
    out = mask.copy()
    edges = np.flatnonzero(np.diff(out.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(out)]])
    for b0, b1 in itertools.pairwise(bounds):
        if b1 - b0 < min_len and b0 > 0 and b1 < len(out):
            out[b0:b1] = out[b0 - 1]
    return out
