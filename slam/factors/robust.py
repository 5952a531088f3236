"""Per-ray robust losses, on whitened residuals (in sigmas).

The cost is the loss itself; the linearisation uses iteratively reweighted least
squares: each ray's row is scaled by sqrt(w), w = rho'(e) / e.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
Loss = Literal["huber", "cauchy"]


def robust_cost(e: F64, loss: Loss, k: float) -> F64:
    """rho(e), equal to e^2 / 2 near zero."""
    a = np.abs(e)
    if loss == "huber":
        return np.where(a <= k, 0.5 * e * e, k * a - 0.5 * k * k)
    return 0.5 * k * k * np.log1p((e / k) ** 2)


def robust_weight(e: F64, loss: Loss, k: float) -> F64:
    """w = rho'(e) / e, 1 near zero."""
    a = np.abs(e)
    if loss == "huber":
        return np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))
    return 1.0 / (1.0 + (e / k) ** 2)
