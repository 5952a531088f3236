"""The true motion as smooth curves, and everything that derives from it exactly.

The head's attitude (yaw, pitch, roll; ZYX Euler, REP-103 axes, pitch positive nose down)
and the neck pivot's world position are quintic B-splines whose coefficients are the
designed control values on a uniform grid. Quintic B-splines are C4, and their
derivatives are exact, so the angular velocity, the angular acceleration and the IMU's
acceleration follow from the curves without numerical differencing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BSpline

F64 = NDArray[np.float64]

GRAVITY = np.array([0.0, 0.0, -9.80665])
_DEGREE = 5


@dataclass(frozen=True)
class Kinematics:
    """Pose of the IMU frame and its derivatives at some times (world <- IMU)."""

    rotation: F64  # (N, 3, 3)
    position: F64  # (N, 3)
    velocity: F64  # (N, 3)
    acceleration: F64  # (N, 3) world frame
    omega: F64  # (N, 3) rad/s, IMU frame
    pivot: F64  # (N, 3) world position of the neck pivot

    def specific_force(self) -> F64:
        """What an ideal accelerometer reads: R^T (a - g)."""
        return np.einsum("nji,nj->ni", self.rotation, self.acceleration - GRAVITY)


def euler_matrices(angles: F64) -> F64:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for (N, 3) [yaw, pitch, roll]."""
    cy, cp, cr = (np.cos(angles[:, k]) for k in range(3))
    sy, sp, sr = (np.sin(angles[:, k]) for k in range(3))
    return np.stack(
        [
            np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=1),
            np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=1),
            np.stack([-sp, cp * sr, cp * cr], axis=1),
        ],
        axis=1,
    )


def body_rates(angles: F64, rates: F64, accels: F64) -> tuple[F64, F64]:
    """Angular velocity and acceleration in the body frame from ZYX Euler angles and
    their first and second time derivatives."""
    _, th, ph = angles.T
    dps, dth, dph = rates.T
    ddps, ddth, ddph = accels.T
    st, ct, sf, cf = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    omega = np.column_stack([dph - dps * st, dth * cf + dps * ct * sf, -dth * sf + dps * ct * cf])
    alpha = np.column_stack(
        [
            ddph - ddps * st - dps * dth * ct,
            ddth * cf - dth * dph * sf + ddps * ct * sf - dps * dth * st * sf + dps * dph * ct * cf,
            -ddth * sf - dth * dph * cf + ddps * ct * cf - dps * dth * st * cf - dps * dph * ct * sf,
        ]
    )
    return omega, alpha


class HeadMotion:
    """Attitude and pivot curves through control values at ``t0 + h * arange(n)``; the
    IMU sits at ``pivot_in_imu`` from the pivot (expressed in the IMU frame)."""

    def __init__(self, t0: float, h: float, angles: F64, pivot: F64, pivot_in_imu: F64) -> None:
        n = len(angles)
        # each coefficient sits at the centre of its basis function, so the curve follows
        # the control values without lag
        knots = t0 + h * (np.arange(n + _DEGREE + 1) - (_DEGREE + 1) / 2)
        self._spline = BSpline(knots, np.column_stack([angles, pivot]), _DEGREE)
        self.span = (float(knots[_DEGREE]), float(knots[n]))
        self.pivot_in_imu = np.asarray(pivot_in_imu, dtype=np.float64)

    def __call__(self, t: F64) -> Kinematics:
        t = np.asarray(t, dtype=np.float64)
        if t.size and (t.min() < self.span[0] - 1e-9 or t.max() > self.span[1] + 1e-9):
            raise ValueError(f"times outside the motion's span {self.span}")
        x, dx, ddx = (self._spline(t, nu) for nu in (0, 1, 2))
        rot = euler_matrices(x[:, :3])
        omega, alpha = body_rates(x[:, :3], dx[:, :3], ddx[:, :3])
        c = self.pivot_in_imu
        wc = np.cross(omega, c)
        rel_acc = np.cross(alpha, c) + np.cross(omega, wc)
        return Kinematics(
            rotation=rot,
            position=x[:, 3:] - rot @ c,
            velocity=dx[:, 3:] - np.einsum("nij,nj->ni", rot, wc),
            acceleration=ddx[:, 3:] - np.einsum("nij,nj->ni", rot, rel_acc),
            omega=omega,
            pivot=x[:, 3:],
        )
