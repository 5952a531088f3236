"""The pose at IMU rate: the newest keyframe's estimate carried forward by the IMU
samples that arrived since (GTSAM's preintegration and NavState prediction, in C++).

It takes samples as they arrive, ahead of the reorder buffer (a sample older than the
last one it took is skipped: the estimator will place it), so it lags the sensor by the
processing of one sample only.
"""

from __future__ import annotations

from collections import deque

import gtsam
import numpy as np

# Samples kept to carry a new estimate forward (the estimate trails arrivals by the
# reorder delay plus one keyframe interval).
KEEP_S = 0.5


class ImuPredictor:
    def __init__(self, params: gtsam.PreintegrationParams) -> None:
        self.params = params
        self._recent: deque[tuple[float, tuple[float, ...]]] = deque()
        self._pim: gtsam.PreintegratedImuMeasurements | None = None
        self._nav = gtsam.NavState()
        self._bias = gtsam.imuBias.ConstantBias()
        self._t_last = -np.inf
        self.pose: gtsam.Pose3 | None = None
        self.t = -np.inf  # the time of ``pose``

    def reset(self, t: float, nav: gtsam.NavState, bias: gtsam.imuBias.ConstantBias) -> None:
        """A new estimate at ``t`` (an IMU sample's time): carried forward at once."""
        self._pim = gtsam.PreintegratedImuMeasurements(self.params, bias)
        self._nav, self._bias = nav, bias
        self.pose, self.t = nav.pose(), t
        prev: tuple[float, tuple[float, ...]] | None = None
        for sample in self._recent:
            if sample[0] < t:
                continue
            if prev is not None:
                self._integrate(prev, sample[0])
            prev = sample

    def add(self, t: float, data: tuple[float, ...]) -> bool:
        """One IMU sample as it arrives; True when the pose was carried to ``t``."""
        if t <= self._t_last:
            return False
        recent = self._recent
        prev = recent[-1] if recent else None
        recent.append((t, data))
        while recent[0][0] < t - KEEP_S:
            recent.popleft()
        self._t_last = t
        if self._pim is None or prev is None or prev[0] < self.t:
            return False
        self._integrate(prev, t)
        return True

    def _integrate(self, prev: tuple[float, tuple[float, ...]], t: float) -> None:
        assert self._pim is not None
        d = prev[1]
        self._pim.integrateMeasurement(np.array(d[3:]), np.array(d[:3]), t - prev[0])
        self.pose = self._pim.predict(self._nav, self._bias).pose()
        self.t = t
