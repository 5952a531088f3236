"""The accelerometer's per-axis scale errors: one joint Gauss-Newton step, for an outer loop.

GTSAM's ImuFactor has no accelerometer scale. A scale error ``e`` (0.5 % 1-sigma on an
ICM-20948) reads a specific force ``f`` as ``f + e * f``: over keyframe interval k, whose
mean specific force (less the bias) is ``f_k``, it is an accelerometer bias of
``e * f_k``, so its whitened effect on the interval's ImuFactor is ``C_k e`` with
``C_k = A_k diag(f_k)``, ``A_k`` the factor's whitened Jacobian in the accelerometer
bias. The interval is 40 ms, over which the head turns a few degrees: the first-order
term ``int R(t) diag(f(t)) e dt`` is ``(int R dt) diag(f_k) e`` to well under 1 %.

The ImuFactor's rows already hold five variables and GTSAM's Python cannot build a
JacobianFactor on six, so ``e`` joins the linear system as Hessian terms: the pieces
``C_k^T A_k,j`` between ``e`` and every variable j of factor k (summed per variable),
and ``sum C_k^T C_k`` with ``sum C_k^T b_k`` on ``e``. Each piece alone is indefinite,
their sum with the factors' own information is the joint system; Cholesky elimination
adds up every factor on a variable before it factors.

The caller rescales the samples by the estimate and preintegrates again (slam.smoother):
the ImuFactors then hold the scale exactly, and the next step starts at ``e = 0``.
"""

from __future__ import annotations

from collections.abc import Sequence

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X
from numpy.typing import NDArray

from slam.factors import LinearisedFactors
from slam.graph import Keyframes
from slam.walk import ImuSamples

F64 = NDArray[np.float64]

BIAS_DIM = 6
# Where each variable of an ImuFactor's Jacobian starts: x k, v k, x k+1, v k+1, b m.
IMU_COLUMNS = np.cumsum([0, 6, 3, 6, 3, BIAS_DIM])


def interval_forces(imu: ImuSamples, keyframes: Keyframes) -> F64:
    """(K - 1, 3) each keyframe interval's mean measured specific force (m/s^2), over
    the midpoint samples the preintegration integrates."""
    mid = 0.5 * (imu.accel[1:] + imu.accel[:-1])
    dt = np.diff(imu.t)
    start = keyframes.index[:-1]
    weight = np.add.reduceat(dt, start)
    return np.add.reduceat(mid * dt[:, None], start, axis=0) / weight[:, None]


def scale_step(
    graph: gtsam.NonlinearFactorGraph,
    extra: Sequence[LinearisedFactors],
    values: gtsam.Values,
    scale_key: int,
    force: F64,
    current: F64,
    prior_sigma: float,
) -> tuple[F64, gtsam.VectorValues]:
    """The Gauss-Newton step of ``graph`` and ``extra`` at ``values`` with the scale
    errors ``e`` (``scale_key``, not in ``values``) joined to every ImuFactor of
    ``graph``: ``force`` (K - 1, 3) the intervals' mean specific force, the samples
    already divided by ``1 + current``, and a prior ``N(0, prior_sigma^2)`` on the
    whole scale error ``current + e``. Returns ``e`` and the step of the other
    variables."""
    linear = graph.linearize(values)
    for factors in extra:
        linear.push_back(factors.linearize(values))
    H = np.eye(3) / prior_sigma**2
    g = -np.asarray(current, dtype=np.float64) / prior_sigma**2
    cross: dict[int, F64] = {}
    x_index = gtsam.Symbol(X(0)).chr()
    for i in range(graph.size()):
        factor = graph.at(i)
        if not isinstance(factor, gtsam.ImuFactor):
            continue
        keys = factor.keys()
        symbol = gtsam.Symbol(keys[0])
        assert symbol.chr() == x_index
        k = int(symbol.index())
        bias = values.atConstantBias(keys[-1]).accelerometer()
        jacobian = gtsam.JacobianFactor(linear.at(i))
        A, b = jacobian.getA(), jacobian.getb()
        C = A[:, -BIAS_DIM : -BIAS_DIM + 3] * (force[k] - bias)[None, :]
        H += C.T @ C
        g += C.T @ b
        for key, lo, hi in zip(keys, IMU_COLUMNS[:-1], IMU_COLUMNS[1:], strict=True):
            block = C.T @ A[:, lo:hi]
            cross[key] = cross[key] + block if key in cross else block
    linear.push_back(gtsam.HessianFactor(scale_key, H, g, 0.0))
    for key, block in cross.items():
        dim = block.shape[1]
        linear.push_back(
            gtsam.HessianFactor(
                scale_key, key, np.zeros((3, 3)), block, np.zeros(3), np.zeros((dim, dim)), np.zeros(dim), 0.0
            )
        )
    delta = linear.optimize()
    e = np.asarray(delta.at(scale_key), dtype=np.float64)
    rest = gtsam.VectorValues()
    for key in values.keys():  # noqa: SIM118 (a KeyVector, not a dict)
        rest.insert(key, delta.at(key))
    return e, rest
