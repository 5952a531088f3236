"""The head pivot: while standing, the head turns about a point fixed in the world.

For each keyframe of a standing interval, ``X_k * pivot_in_imu = pivot_in_world``:
GTSAM's C++ ``ReferenceFrameFactorPoint3Pose3`` (residual ``T.transformFrom(local) -
world``, keys in the order local point, transform, world point), so the optimizer never
calls Python for it. ``sigma_m`` is how far the real neck strays from a fixed pivot.
"""

from __future__ import annotations

from collections.abc import Iterable

import gtsam
import numpy as np


def pivot_factors(
    pose_keys: Iterable[int], pivot_key: int, world_key: int, sigma_m: float
) -> gtsam.NonlinearFactorGraph:
    graph = gtsam.NonlinearFactorGraph()
    model = gtsam.noiseModel.Isotropic.Sigma(3, sigma_m)
    for key in pose_keys:
        graph.add(gtsam.ReferenceFrameFactorPoint3Pose3(pivot_key, int(key), world_key, model))
    return graph


def pivot_prior(pivot_key: int, pivot_in_imu: np.ndarray, sigma_m: float) -> gtsam.PriorFactorPoint3:
    """The head model's prior on where the pivot sits in the helmet."""
    return gtsam.PriorFactorPoint3(
        pivot_key, np.asarray(pivot_in_imu, dtype=float), gtsam.noiseModel.Isotropic.Sigma(3, sigma_m)
    )
