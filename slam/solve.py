"""Levenberg-Marquardt driven from Python over GTSAM's own linearize / optimize / retract.

GTSAM's optimizers copy the whole ``Values`` for every Python factor call
(NOTES-gtsam.md); here the C++ factors are linearised by GTSAM and the numpy factors by
themselves, damping is a cached set of ``sqrt(lambda) I`` Jacobian factors, and a step
is kept only when the nonlinear error goes down. An indeterminate linear system ends the
solve with a message, never with an exception.

Gauss-Newton steps come first: with priors on every gauge the system is well posed and
damping each iteration (LM proper) only costs solves.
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
    relative_tolerance: float = 1e-4,
    lambda_exponent: int = -6,
) -> SolveResult:
    """Each iteration first tries the Gauss-Newton step (the graph has priors on every
    gauge, so it is well posed), halving it while the error rises; when no fraction of
    it helps, Levenberg-Marquardt damping grows from 10^lambda_exponent until a step
    lowers the error."""
    damping: _Damping | None = None
    error = total_error(graph, extra, values)
    initial = error
    ordering: gtsam.Ordering | None = None
    complete = True
    iterations = 0
    converged = False
    exponent = lambda_exponent
    while iterations < max_iterations:
        iterations += 1
        linear = graph.linearize(values)
        for factors in extra:
            linear.push_back(factors.linearize(values))
        if ordering is None:
            ordering, complete = _ordering(linear, values)
        step = None
        try:
            if complete:
                step = _backtrack(graph, extra, values, _optimize(linear, ordering), error)
        except RuntimeError as exc:
            if "Indeterminate" not in str(exc):
                raise
        while step is None and exponent <= 12:
            damping = damping or _Damping(values)
            damped = linear.clone()
            damped.push_back(damping.graph(exponent))
            try:
                step = _backtrack(graph, extra, values, _optimize(damped, ordering), error, halvings=0)
            except RuntimeError as exc:
                if "Indeterminate" not in str(exc):
                    raise
                return SolveResult(values, iterations, initial, error, False, f"indeterminate system: {exc}")
            exponent += 2
        if step is None:
            converged = True  # no step lowers the error: a (local) minimum
            break
        candidate, new_error = step
        decrease = (error - new_error) / max(error, 1e-300)
        values, error = candidate, new_error
        if decrease < relative_tolerance:
            converged = True
            break
    return SolveResult(values, iterations, initial, error, converged)


def _optimize(linear: gtsam.GaussianFactorGraph, ordering: gtsam.Ordering) -> gtsam.VectorValues:
    """Cholesky, or QR where Cholesky calls an ill-conditioned system indeterminate (a
    walk's floor landmarks tie hundreds of poses to weights 10^12 apart); a system that
    QR too finds indeterminate raises."""
    try:
        return linear.optimize(ordering)
    except RuntimeError as exc:
        if "Indeterminate" not in str(exc):
            raise
        return linear.optimize(ordering, gtsam.EliminateQR)


def _ordering(linear: gtsam.GaussianFactorGraph, values: gtsam.Values) -> tuple[gtsam.Ordering, bool]:
    """COLAMD on the linear graph, then any variable no factor touches (only the damping
    reaches it); and whether there were none such."""
    ordering = gtsam.Ordering.ColamdGaussianFactorGraph(linear)
    placed = {ordering.at(i) for i in range(ordering.size())}
    complete = True
    for key in values.keys():  # noqa: SIM118 (a KeyVector, not a dict)
        if key not in placed:
            ordering.push_back(key)
            complete = False
    return ordering, complete


def _backtrack(
    graph: gtsam.NonlinearFactorGraph,
    extra: Sequence[LinearisedFactors],
    values: gtsam.Values,
    delta: gtsam.VectorValues,
    error: float,
    halvings: int = 3,
) -> tuple[gtsam.Values, float] | None:
    """The step, or a half, quarter... of it, that lowers the error; None if none does."""
    for i in range(halvings + 1):
        candidate = values.retract(delta if i == 0 else delta.scale(0.5**i))
        new_error = total_error(graph, extra, candidate)
        if np.isfinite(new_error) and new_error < error:
            return candidate, new_error
    return None
