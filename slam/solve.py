"""Levenberg-Marquardt driven from Python over GTSAM's own linearize / optimize / retract.

GTSAM's optimizers copy the whole ``Values`` for every Python factor call
(NOTES-gtsam.md); here the C++ factors are linearised by GTSAM and the numpy factors by
themselves, damping is a cached set of ``sqrt(lambda) I`` Jacobian factors, and a step
is kept only when the nonlinear error goes down. An indeterminate linear system ends the
solve with a message, never with an exception.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gtsam
import numpy as np

from slam.factors import LinearisedFactors


@dataclass
class SolveResult:
    values: gtsam.Values
    iterations: int
    initial_error: float
    final_error: float
    converged: bool
    failure: str | None = None  # the reason the solve stopped early, for the report


class _Damping:
    """``sqrt(lambda) I`` on every variable, lambda = 10^exponent, one graph per exponent."""

    def __init__(self, values: gtsam.Values) -> None:
        zeros = values.zeroVectors()
        self._dims = [(int(k), len(zeros.at(k))) for k in values.keys()]  # noqa: SIM118 (a KeyVector, not a dict)
        self._cache: dict[int, gtsam.GaussianFactorGraph] = {}

    def graph(self, exponent: int) -> gtsam.GaussianFactorGraph:
        cached = self._cache.get(exponent)
        if cached is None:
            cached = gtsam.GaussianFactorGraph()
            s = np.sqrt(10.0**exponent)
            models: dict[int, gtsam.noiseModel.Unit] = {}
            for key, dim in self._dims:
                model = models.setdefault(dim, gtsam.noiseModel.Unit.Create(dim))
                cached.push_back(gtsam.JacobianFactor(key, s * np.eye(dim), np.zeros(dim), model))
            self._cache[exponent] = cached
        return cached


def total_error(
    graph: gtsam.NonlinearFactorGraph, extra: Sequence[LinearisedFactors], values: gtsam.Values
) -> float:
    return float(graph.error(values)) + sum(f.error(values) for f in extra)


def solve(
    graph: gtsam.NonlinearFactorGraph,
    extra: Sequence[LinearisedFactors],
    values: gtsam.Values,
    max_iterations: int = 30,
    relative_tolerance: float = 1e-5,
    lambda_exponent: int = -4,
) -> SolveResult:
    damping = _Damping(values)
    error = total_error(graph, extra, values)
    initial = error
    exponent = lambda_exponent
    ordering: gtsam.Ordering | None = None
    iterations = 0
    converged = False
    while iterations < max_iterations:
        iterations += 1
        linear = graph.linearize(values)
        for factors in extra:
            linear.push_back(factors.linearize(values))
        if ordering is None:
            ordering = gtsam.Ordering.ColamdGaussianFactorGraph(linear)
        improved = False
        while exponent <= 12:
            damped = linear.clone()
            damped.push_back(damping.graph(exponent))
            try:
                delta = damped.optimize(ordering)
            except RuntimeError as exc:
                if "Indeterminate" not in str(exc):
                    raise
                return SolveResult(values, iterations, initial, error, False, f"indeterminate system: {exc}")
            candidate = values.retract(delta)
            new_error = total_error(graph, extra, candidate)
            if np.isfinite(new_error) and new_error <= error:
                improved = True
                break
            exponent += 1
        if not improved:
            converged = True  # no step lowers the error: a (local) minimum
            break
        decrease = (error - new_error) / max(error, 1e-300)
        values, error = candidate, new_error
        exponent = max(exponent - 1, -9)
        if decrease < relative_tolerance:
            converged = True
            break
    return SolveResult(values, iterations, initial, error, converged)
