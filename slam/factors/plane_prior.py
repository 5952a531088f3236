"""A weak prior on plane landmarks (the Python wrapper has no prior factor for them).

It keeps a plane determined before (or without) enough rays. The residual is the
plane's tangent offset from its prior, ``prior.localCoordinates(plane) / sigma``; its
Jacobian is taken as the identity, exact at the prior and close to it nearby, which is
all a weak prior needs.
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray


class PlanePriors:
    def __init__(self, priors: dict[int, gtsam.OrientedPlane3], sigma: NDArray[np.float64]) -> None:
        """``sigma``: (3,) for the two normal directions (rad) and the offset (m)."""
        self.priors = priors
        self.sigma = np.asarray(sigma, dtype=float)
        self._model = gtsam.noiseModel.Unit.Create(3)

    def _residual(self, values: gtsam.Values, key: int) -> NDArray[np.float64]:
        return self.priors[key].localCoordinates(values.atOrientedPlane3(key)) / self.sigma

    def error(self, values: gtsam.Values) -> float:
        return float(sum(0.5 * np.sum(self._residual(values, k) ** 2) for k in self.priors))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        A = np.diag(1.0 / self.sigma)
        for key in self.priors:
            graph.push_back(gtsam.JacobianFactor(key, A, -self._residual(values, key), self._model))
        return graph
