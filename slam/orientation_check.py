"""Gyro integration against a reference orientation (optical motion capture) over windows.

Over each window [a, b] the gyro's rotation R_a^T R_b (rates less a bias, integrated
with ``slam.paper.integrate_gyro``) is compared with the reference's Q_a^T Q_b; the error
is the angle between the two. Windows start every ``every_s`` inside the marked samples
and count only where the reference is valid at both ends. A clock offset between the
two streams shows as an error that grows with the rotation rate at the windows' ends;
``best_lag_s`` finds the offset that removes most of it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from slam.paper import integrate_gyro

F64 = NDArray[np.float64]


def window_errors_deg(
    t: F64,
    gyro: F64,
    bias: F64,
    reference_xyzw: F64,
    inside: NDArray[np.bool_],
    window_s: float,
    every_s: float = 0.5,
) -> F64:
    """The error (deg) of every window of ``window_s`` inside ``inside``."""
    rot = integrate_gyro(t, gyro - bias, np.eye(3))
    return _errors(rot, float(np.median(np.diff(t))), reference_xyzw, inside, window_s, every_s)


def _errors(
    rot: F64, dt: float, reference_xyzw: F64, inside: NDArray[np.bool_], window_s: float, every_s: float
) -> F64:
    w, step = round(window_s / dt), max(1, round(every_s / dt))
    starts = np.arange(0, len(rot) - w, step)
    valid = np.isfinite(reference_xyzw).all(axis=1) & inside
    outside_before = np.concatenate([[0], np.cumsum(~inside)])  # no window across the marked part's edge
    ok = valid[starts] & valid[starts + w] & (outside_before[starts + w + 1] == outside_before[starts])
    a, b = starts[ok], starts[ok] + w
    if not len(a):
        return np.zeros(0)
    ref = Rotation.from_quat(reference_xyzw[a]).inv() * Rotation.from_quat(reference_xyzw[b])
    gyro_rel = Rotation.from_matrix(np.einsum("nji,njk->nik", rot[a], rot[b]))
    return np.degrees((ref.inv() * gyro_rel).magnitude())


def delayed(t: F64, quat_xyzw: F64, lag_s: float) -> F64:
    """The reference as it read ``lag_s`` earlier (component-wise interpolation of
    sign-continuous quaternions, renormalised; NaN next to NaN)."""
    q = quat_xyzw.copy()
    flip = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0  # NaN compares False: runs restart
    sign = np.concatenate([[1.0], np.where(flip, -1.0, 1.0)])
    q *= np.cumprod(sign)[:, None]
    out = np.column_stack([np.interp(t - lag_s, t, q[:, k], left=np.nan, right=np.nan) for k in range(4)])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def best_lag_s(
    t: F64, gyro: F64, bias: F64, reference_xyzw: F64, inside: NDArray[np.bool_], lags_s: F64
) -> tuple[float, F64]:
    """The lag among ``lags_s`` with the smallest median 2 s window error, and every
    lag's median (deg)."""
    rot = integrate_gyro(t, gyro - bias, np.eye(3))
    dt = float(np.median(np.diff(t)))
    medians = np.array(
        [np.median(_errors(rot, dt, delayed(t, reference_xyzw, lag), inside, 2.0, 0.5)) for lag in lags_s]
    )
    return float(lags_s[int(np.argmin(medians))]), medians


def tilt_error_deg(rotation: F64, reference_xyzw: F64) -> float:
    """Angle between the up directions, in the body, of a world <- body rotation (3, 3)
    and a reference orientation (4,) (yaw plays no part)."""
    up_ref = Rotation.from_quat(reference_xyzw).inv().apply([0.0, 0.0, 1.0])
    return float(np.degrees(np.arccos(np.clip(rotation[2] @ up_ref, -1.0, 1.0))))
