"""The gyro between keyframes, with its scale errors: a rotation factor per interval.

GTSAM's ImuFactor has no gyro scale, and a scale error ``e`` (per axis, 0.5 % 1-sigma on
an ICM-20948) turns a 100 deg sweep 0.5 deg too far, far above the gyro's noise. So the
rotation part of the gyro lives here, with a calibration variable ``g = [e, db]``
(scale errors and a constant gyro bias offset, both in the IMU frame):

``r_k = Log(dR_k^T R_k^T R_k+1) + diag(theta_k) e + dt_k db``,

``dR_k = Exp(theta_k)`` the gyro's own rotation over the interval (less the start-up
bias), to first order in ``e`` and ``db`` (the interval's rotation is a few degrees).
Jacobians: ``-(R_k^T R_k+1)^T`` for keyframe k's rotation, ``I`` for k + 1's (the
residual is near zero), ``diag(theta_k)`` and ``dt_k I`` for ``g``. The ImuFactors keep
only a small share of the gyro's information (slam.graph), which this factor leaves out.
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray

from slam import so3
from slam.factors.range import pose_arrays

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class GyroFactors:
    def __init__(self, pose_keys: I64, calib_key: int, delta: F64, dt: F64, sigma: F64) -> None:
        """``delta``: (K - 1, 3, 3) the gyro's rotation over each interval between the
        keyframes ``pose_keys``; ``sigma``: (K - 1,) rad, per axis."""
        self.pose_keys = np.asarray(pose_keys, dtype=np.int64)
        self.calib_key = calib_key
        self.delta_T = np.transpose(delta, (0, 2, 1)).copy()
        self.theta = so3.log(delta)
        self.dt = np.asarray(dt, dtype=np.float64)
        self.sigma = np.asarray(sigma, dtype=np.float64)
        self._model = gtsam.noiseModel.Unit.Create(3)

    def _relative(self, values: gtsam.Values) -> F64:
        R, _ = pose_arrays(values, self.pose_keys)
        return np.einsum("nji,njk->nik", R[:-1], R[1:])

    def _residuals(self, values: gtsam.Values, relative: F64) -> F64:
        g = values.atVector(self.calib_key)
        mismatch = so3.log(self.delta_T @ relative)
        return (mismatch + self.theta * g[:3] + self.dt[:, None] * g[3:]) / self.sigma[:, None]

    def whitened_residuals(self, values: gtsam.Values) -> F64:
        return self._residuals(values, self._relative(values))

    def error(self, values: gtsam.Values) -> float:
        return float(0.5 * np.sum(self.whitened_residuals(values) ** 2))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        relative = self._relative(values)
        b = -self._residuals(values, relative)
        inv = 1.0 / self.sigma
        A_prev = np.zeros((len(b), 3, 6))
        A_prev[:, :, :3] = -np.transpose(relative, (0, 2, 1)) * inv[:, None, None]
        A_next = np.zeros((len(b), 3, 6))
        A_next[:, :, :3] = np.eye(3) * inv[:, None, None]
        A_calib = np.zeros((len(b), 3, 6))
        A_calib[:, [0, 1, 2], [0, 1, 2]] = self.theta * inv[:, None]
        A_calib[:, [0, 1, 2], [3, 4, 5]] = (self.dt * inv)[:, None]
        graph = gtsam.GaussianFactorGraph()
        key_g = self.calib_key
        for k in range(len(b)):
            graph.push_back(
                gtsam.JacobianFactor(
                    int(self.pose_keys[k]),
                    A_prev[k],
                    int(self.pose_keys[k + 1]),
                    A_next[k],
                    key_g,
                    A_calib[k],
                    b[k],
                    self._model,
                )
            )
        return graph
