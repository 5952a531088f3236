"""The accelerometer's scale errors, carried by the bias blocks' random walk.

GTSAM's ImuFactor has no accelerometer scale. A scale error ``e`` (per axis, 0.5 %
1-sigma on an ICM-20948) reads a specific force ``f`` as ``f + e * f``: over a bias
block, whose mean specific force is ``f_m``, it looks like an accelerometer bias of
``e * f_m``. So the bias blocks' accelerometer parts are ``b + e * f_m`` and the random
walk between blocks m and m + 1 holds

``r_m = (B_m+1 - B_m - [e * (f_m+1 - f_m), 0]) / sigma``,

linear in the biases and ``e``. Without it, a head nodding 30 deg with a 0.5 % error on
the accelerometer's x reads its pitch 0.5 % too far, and the gyro's y scale follows it
(sweep_office_clutter seed 1: x and y 0.3-0.4 % off, 0.27 deg of final yaw).
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class ScaledBiasWalk:
    def __init__(self, bias_keys: I64, scale_key: int, mean_force: F64, sigma: F64) -> None:
        """``bias_keys``: (M,) the bias blocks in order; ``mean_force``: (M, 3) each
        block's mean specific force (m/s^2); ``sigma``: (6,) the walk between two blocks,
        [accelerometer, gyro]."""
        self.bias_keys = np.asarray(bias_keys, dtype=np.int64)
        self.scale_key = scale_key
        self.step = np.diff(np.asarray(mean_force, dtype=np.float64), axis=0)
        self.inv = 1.0 / np.asarray(sigma, dtype=np.float64)
        self._model = gtsam.noiseModel.Unit.Create(6)

    def _biases(self, values: gtsam.Values) -> F64:
        return np.array([values.atConstantBias(int(k)).vector() for k in self.bias_keys])

    def whitened_residuals(self, values: gtsam.Values) -> F64:
        b = self._biases(values)
        r = np.diff(b, axis=0)
        r[:, :3] -= self.step * values.atVector(self.scale_key)
        return r * self.inv

    def error(self, values: gtsam.Values) -> float:
        return float(0.5 * np.sum(self.whitened_residuals(values) ** 2))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        b = -self.whitened_residuals(values)
        eye = np.diag(self.inv)
        graph = gtsam.GaussianFactorGraph()
        for m in range(len(b)):
            A_scale = np.zeros((6, 3))
            A_scale[:3] = -np.diag(self.step[m] * self.inv[:3])
            graph.push_back(
                gtsam.JacobianFactor(
                    int(self.bias_keys[m]),
                    -eye,
                    int(self.bias_keys[m + 1]),
                    eye,
                    self.scale_key,
                    A_scale,
                    b[m],
                    self._model,
                )
            )
        return graph
