"""Priors on plane landmarks (the Python wrapper has no prior factor for them).

``PlanePriors`` keeps a plane determined before (or without) enough rays. Its residual
is the plane's tangent offset from its prior, ``prior.localCoordinates(plane) / sigma``;
its Jacobian is taken as the identity, exact at the prior and close to it nearby, which
is all a weak prior needs. ``LevelPriors`` holds floors and ceilings level and walls
plumb.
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


class LevelPriors:
    """Buildings are level: a floor's or ceiling's normal is vertical, a wall's horizontal.

    Residuals ``(n_x, n_y) / sigma`` for horizontal planes and ``n_z / sigma`` for
    vertical ones; the normal moves as ``B xi`` (its Unit3 basis), so the Jacobians are
    rows of ``B / sigma`` (and 0 for the offset). This is what tells gravity from an
    accelerometer bias across it (the two look alike at rest).
    """

    def __init__(self, horizontal: list[int], vertical: list[int], sigma_rad: float) -> None:
        self.horizontal = horizontal
        self.vertical = vertical
        self.sigma = sigma_rad
        self._models = {m: gtsam.noiseModel.Unit.Create(m) for m in (1, 2)}

    def _terms(self, values: gtsam.Values):
        for keys, rows in ((self.horizontal, [0, 1]), (self.vertical, [2])):
            for key in keys:
                normal = values.atOrientedPlane3(key).normal()
                J = np.zeros((len(rows), 3))  # the plane's tangent: 2 for the normal, then d
                J[:, :2] = normal.basis()[rows] / self.sigma
                yield key, normal.point3()[rows] / self.sigma, J

    def error(self, values: gtsam.Values) -> float:
        return float(sum(0.5 * np.sum(r**2) for _, r, _ in self._terms(values)))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        for key, r, J in self._terms(values):
            graph.push_back(gtsam.JacobianFactor(key, J, -r, self._models[len(r)]))
        return graph


class AcrossPriors:
    """A ramp is level across its slope: its normal has no part along ``across`` (a
    horizontal unit vector, square to the slope's direction), residual ``n.c / sigma``,
    Jacobian ``c^T B / sigma`` (as LevelPriors, on one direction of its own)."""

    def __init__(self, across: dict[int, NDArray[np.float64]], sigma_rad: float) -> None:
        self.across = across
        self.sigma = sigma_rad
        self._model = gtsam.noiseModel.Unit.Create(1)

    def _terms(self, values: gtsam.Values):
        for key, c in self.across.items():
            normal = values.atOrientedPlane3(key).normal()
            J = np.zeros((1, 3))
            J[0, :2] = c @ normal.basis() / self.sigma
            yield key, np.array([c @ normal.point3() / self.sigma]), J

    def error(self, values: gtsam.Values) -> float:
        return float(sum(0.5 * np.sum(r**2) for _, r, _ in self._terms(values)))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        for key, r, J in self._terms(values):
            graph.push_back(gtsam.JacobianFactor(key, J, -r, self._model))
        return graph
