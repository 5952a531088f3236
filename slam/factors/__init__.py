"""Factors of the smoother that GTSAM has no C++ form for, linearised in numpy.

They are not GTSAM ``CustomFactor``s: the LM loop (slam.solve) asks each of them for a
``GaussianFactorGraph`` at the current estimate and for its nonlinear error, so that
GTSAM never calls back into Python (NOTES-gtsam.md: every Python callback inside an
optimizer copies the whole ``Values``).
"""

from __future__ import annotations

from typing import Protocol

import gtsam


class LinearisedFactors(Protocol):
    """A set of factors that linearise themselves in numpy."""

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph: ...

    def error(self, values: gtsam.Values) -> float: ...
