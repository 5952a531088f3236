"""Standing or walking, decided as the IMU samples come in (slam.activity's measure,
made causal): |specific force| band-passed over the step frequencies by a filter that
keeps its state between calls, its power averaged over a trailing window."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfilt, sosfilt_zi

from slam.activity import MOVING_RMS_M_S2

F64 = NDArray[np.float64]
# A first-order band, wider than slam.activity's (which filters forwards and backwards
# and may be sharp): a causal sharp band-pass rings and lags a second behind the first
# steps. Measured on walk_steps: the walk found at 5.3 s instead of 5.9 s (walking from
# 3.7 s), and still no walking in the sweep_u and sweep_office sweeps.
BAND_HZ = (1.0, 3.0)
WINDOW_S = 0.4


class StandingDetector:
    def __init__(self, rate_hz: float = 400.0, threshold: float = MOVING_RMS_M_S2) -> None:
        self.threshold = threshold
        self._sos = butter(1, BAND_HZ, btype="bandpass", fs=rate_hz, output="sos")
        self._zi = sosfilt_zi(self._sos)
        self._state = self._zi * 0.0
        self._power: deque[tuple[float, float]] = deque()  # (t, sum of squares) per call
        self._n: deque[int] = deque()

    def reset(self, magnitude: float) -> None:
        """Start over from a steady |f| (after the start-up or a silence)."""
        self._state = self._zi * magnitude
        self._power.clear()
        self._n.clear()

    def add(self, t: F64, magnitude: F64) -> bool:
        """Take the samples (times, |f|); True while standing."""
        if not len(t):
            return self.standing
        band, self._state = sosfilt(self._sos, magnitude, zi=self._state)
        self._power.append((float(t[-1]), float(np.sum(band * band))))
        self._n.append(len(t))
        while self._power and self._power[0][0] < t[-1] - WINDOW_S:
            self._power.popleft()
            self._n.popleft()
        return self.standing

    @property
    def standing(self) -> bool:
        n = sum(self._n)
        if not n:
            return True
        return float(np.sqrt(sum(p for _, p in self._power) / n)) < self.threshold
