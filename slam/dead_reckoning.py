"""Dead reckoning: the IMU's poses at every sample from the gyro and the head model.

Orientation is the gyro, less the start-up bias, integrated from the start-up attitude
(``slam.paper.integrate_gyro``, the one gyro integrator of the project). Position: while
standing, the head turns about a pivot fixed in the world (the head model's offset in
the helmet), ``p = W - R P``; while moving, the specific force is integrated twice from
the velocity and position at the start of the stretch.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from slam.init import GRAVITY
from slam.paper import integrate_gyro
from slam.walk import ImuSamples

F64 = NDArray[np.float64]


def orientations(imu: ImuSamples, rotation0: F64, gyro_bias: F64) -> F64:
    """World <- IMU rotations (N, 3, 3) at every IMU sample, the first ``rotation0``."""
    return integrate_gyro(imu.t, imu.gyro - gyro_bias, rotation0)


def dead_reckon(
    imu: ImuSamples,
    rotation: F64,
    accel_bias: F64,
    pivot_in_imu: F64,
    standing: Sequence[tuple[float, float]],
) -> tuple[F64, F64]:
    """Positions (N, 3) and velocities (N, 3) at every IMU sample, from the rotations
    (N, 3, 3); the first position is the origin."""
    n = len(imu)
    standing_mask = np.zeros(n, dtype=bool)
    for t0, t1 in standing:
        standing_mask |= (imu.t >= t0) & (imu.t <= t1)
    position = np.zeros((n, 3))
    velocity = np.zeros((n, 3))
    lever = rotation @ np.asarray(pivot_in_imu, dtype=float)
    edges = np.flatnonzero(np.diff(standing_mask.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [n]])
    dt = np.diff(imu.t, append=imu.t[-1])
    accel_world = np.einsum("nij,nj->ni", rotation, imu.accel - accel_bias) - np.array([0, 0, GRAVITY])
    p_start, v_start = np.zeros(3), np.zeros(3)
    for b0, b1 in itertools.pairwise(bounds):
        if standing_mask[b0]:
            pivot = p_start + lever[b0]
            position[b0:b1] = pivot - lever[b0:b1]
            velocity[b0:b1] = np.gradient(position[b0:b1], imu.t[b0:b1], axis=0) if b1 - b0 > 1 else 0.0
        else:
            a = accel_world[b0:b1]
            v = v_start + np.concatenate([[np.zeros(3)], np.cumsum(a[:-1] * dt[b0 : b1 - 1, None], axis=0)])
            position[b0:b1] = p_start + np.concatenate(
                [[np.zeros(3)], np.cumsum(v[:-1] * dt[b0 : b1 - 1, None], axis=0)]
            )
            velocity[b0:b1] = v
        p_start, v_start = position[b1 - 1], velocity[b1 - 1]
    return position, velocity
