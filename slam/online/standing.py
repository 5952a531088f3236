"""Standing or walking, decided as the IMU samples come in (slam.activity's measure,
made causal): |specific force less the head's turn about the neck pivot| band-passed
over the step frequencies by a filter that keeps its state between calls, its power
averaged over a trailing window."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfilt, sosfilt_zi

from slam.activity import DEFAULT_PIVOT_IN_IMU, MOVING_RESIDUAL_RMS_M_S2, turning_acceleration
from slam.walk import ImuSamples

F64 = NDArray[np.float64]
# A first-order band, wider than slam.activity's (which filters forwards and backwards
# and may be sharp): a causal sharp band-pass rings and lags a second behind the first
# steps.
BAND_HZ = (1.0, 3.0)
WINDOW_S = 0.4


class StandingDetector:
    def __init__(
        self,
        rate_hz: float = 400.0,
        threshold: float = 0.5 * MOVING_RESIDUAL_RMS_M_S2,
        pivot_in_imu: F64 = DEFAULT_PIVOT_IN_IMU,
    ) -> None:
        self.threshold = threshold
        self.pivot_in_imu = np.asarray(pivot_in_imu, dtype=np.float64)
        self._sos = butter(1, BAND_HZ, btype="bandpass", fs=rate_hz, output="sos")
        self._zi = sosfilt_zi(self._sos)
        self._state = self._zi * 0.0
        self._last: tuple[float, F64] | None = None  # the previous call's last (t, gyro)
        self._power: deque[tuple[float, float]] = deque()  # (t, sum of squares) per call
        self._n: deque[int] = deque()

    def reset(self, magnitude: float) -> None:
        """Start over from a steady |f| (after the start-up or a silence)."""
        self._state = self._zi * magnitude
        self._last = None
        self._power.clear()
        self._n.clear()

    def add(self, t: F64, gyro: F64, accel: F64) -> bool:
        """Take the samples (times, gyro, accel); True while standing."""
        if not len(t):
            return self.standing
        if self._last is not None:  # the angular acceleration across the calls' seam
            t_all = np.r_[self._last[0], t]
            g_all = np.vstack([self._last[1], gyro])
        else:
            t_all, g_all = t, gyro
        self._last = (float(t[-1]), gyro[-1].copy())
        dummy = np.zeros_like(g_all)
        turn = turning_acceleration(ImuSamples(t_all, g_all, dummy), self.pivot_in_imu)[-len(t) :]
        magnitude = np.linalg.norm(accel - turn, axis=1)
        band, self._state = sosfilt(self._sos, magnitude, zi=self._state)
        self._power.append((float(t[-1]), float(np.sum(band * band))))
        self._n.append(len(t))
        while self._power and self._power[0][0] < t[-1] - WINDOW_S:
            self._power.popleft()
            self._n.popleft()
        return self.standing

    @property
    def rms(self) -> float:
        n = sum(self._n)
        return float(np.sqrt(sum(p for _, p in self._power) / n)) if n else 0.0

    @property
    def standing(self) -> bool:
        return self.rms < self.threshold
