"""Rotations on stacks of a few samples, in plain numpy.

scipy's ``Rotation`` checks and converts its input on every call (~0.25 ms for
``from_matrix`` of one keyframe interval's ten matrices): the online mode made five such
calls per keyframe. These are the same maps for rotations as rows: rotation vectors
(N, 3), matrices (N, 3, 3), quaternions x y z w (N, 4).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

# Below this angle (rad) the series of sin and cos are exact to double precision.
_SMALL = 1e-4


def exp(rotvec: F64) -> F64:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3) (Rodrigues)."""
    theta2 = np.einsum("ni,ni->n", rotvec, rotvec)
    theta = np.sqrt(theta2)
    small = theta < _SMALL
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    K = hat(rotvec)
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def log(R: F64) -> F64:
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3), for angles below pi
    (atan2 of the skew part and the trace: exact for small angles, where arccos of
    the trace is not)."""
    w = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    s = 0.5 * np.linalg.norm(w, axis=1)  # sin(theta)
    c = 0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0)  # cos(theta)
    theta = np.arctan2(s, c)
    small = theta < _SMALL
    scale = np.where(small, 0.5 + theta**2 / 12.0, 0.5 * theta / np.where(small, 1.0, s))
    return scale[:, None] * w


def hat(v: F64) -> F64:
    """Skew matrices (N, 3, 3): hat(v) @ u = v x u."""
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return K


def quat_from_rotvec(rotvec: F64) -> F64:
    """Unit quaternions x y z w (N, 4) of rotation vectors (N, 3)."""
    theta2 = np.einsum("ni,ni->n", rotvec, rotvec)
    theta = np.sqrt(theta2)
    small = theta < _SMALL
    half = np.where(small, 0.5 - theta2 / 48.0, np.sin(0.5 * theta) / np.where(small, 1.0, theta))
    return np.column_stack([half[:, None] * rotvec, np.cos(0.5 * theta)])


def matrix_from_quat(q: F64) -> F64:
    """Rotation matrices (N, 3, 3) of unit quaternions x y z w (N, 4)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[:, 0, 1] = 2.0 * (x * y - z * w)
    R[:, 0, 2] = 2.0 * (x * z + y * w)
    R[:, 1, 0] = 2.0 * (x * y + z * w)
    R[:, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[:, 1, 2] = 2.0 * (y * z - x * w)
    R[:, 2, 0] = 2.0 * (x * z - y * w)
    R[:, 2, 1] = 2.0 * (y * z + x * w)
    R[:, 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


def quat_mul(a: F64, b: F64) -> F64:
    """Hamilton products (N, 4) of x y z w quaternions, row by row."""
    ax, ay, az, aw = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bx, by, bz, bw = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.column_stack(
        [
            aw * bx + bw * ax + ay * bz - az * by,
            aw * by + bw * ay + az * bx - ax * bz,
            aw * bz + bw * az + ax * by - ay * bx,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def slerp(t_key: F64, R_key: F64, t: F64) -> F64:
    """Rotations (N, 3, 3) at times ``t`` (within ``t_key``), each turned from the key
    rotation before it toward the next at a constant rate (scipy's ``Slerp``)."""
    i = np.clip(np.searchsorted(t_key, t, side="right") - 1, 0, len(t_key) - 2)
    fraction = (t - t_key[i]) / (t_key[i + 1] - t_key[i])
    R0 = R_key[i]
    step = log(np.einsum("nji,njk->nik", R0, R_key[i + 1]))
    return R0 @ exp(fraction[:, None] * step)
