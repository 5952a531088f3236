"""Weak priors that fit walking, linearised in numpy (slam.factors.LinearisedFactors).

While walking, the IMU alone lets the head's horizontal velocity drift with the
accelerometer bias (a tilt error leaks gravity into it) and its height drift with the
double integral. A walker does not do that:

- ``GaitPriors``: the horizontal speed stays near the walking stretch's own mean (a
  landmark, one per stretch, so the pace is estimated, not assumed), and the velocity
  points along the heading, no sideways drift (``(-sin yaw, cos yaw) . v``, the sway
  and the small head turns within its sigma), and its vertical velocity stays near
  zero (the bob within its sigma: the head's height varies slowly). The IMU sees a
  speed that ramps up while the gait says it holds: that is what makes the
  accelerometer bias observable.
- ``HeadHeightPriors``: the IMU's height over the floor under the wearer stays near
  the stretch's mean (the eye height, a landmark), within the head bob. It ties the
  head to the floor segment it walks on, so the head follows the wearer down a stair.

Keys: ``X`` poses (Pose3 tangent ``[w, v]`` in the body frame), ``V`` velocities
(world frame, as the ImuFactor has them), ``S`` stretch speeds and ``E`` eye heights
(Vector1), ``L`` floor planes (OrientedPlane3, tangent ``[B^T dn, dd]``). Every
residual goes through a per-row Huber weight, so a start, a stop or an edge under the
feet costs little.
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray

from slam.factors.range import plane_arrays, pose_arrays
from slam.factors.robust import robust_cost, robust_weight

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
_HUBER_K = 2.0


def _vectors(values: gtsam.Values, keys: I64) -> F64:
    return np.array([values.atVector(int(k)) for k in keys]).reshape(len(keys), -1)


def gait_residuals(
    R: F64, v: F64, speed: F64, forward: bool = False, grade: F64 | None = None
) -> tuple[F64, F64, F64, F64]:
    """Unwhitened residuals (M, 3) [speed - mean, sideways velocity, vertical velocity]
    and their Jacobians w.r.t. the rotation tangent (M, 3, 3), the velocity (M, 3, 3)
    and the stretch's mean speed (M, 3, 1). R (M, 3, 3) world <- body, v (M, 3),
    speed (M,). ``forward``: the speed signed along the heading (``(cos yaw, sin yaw) . v``),
    which a velocity turned backwards does not satisfy as ``|v|`` does. ``grade`` (M, 2):
    the floor's rise per metre along x and y (a ramp), which the vertical velocity follows
    (``v_z - grade . v_xy``; none: level)."""
    m = len(v)
    vh = np.hypot(v[:, 0], v[:, 1])
    vh_safe = np.maximum(vh, 1e-9)
    h2 = np.maximum(R[:, 0, 0] ** 2 + R[:, 1, 0] ** 2, 1e-18)
    cos_y, sin_y = R[:, 0, 0] / np.sqrt(h2), R[:, 1, 0] / np.sqrt(h2)
    along = cos_y * v[:, 0] + sin_y * v[:, 1]
    g = np.zeros((m, 2)) if grade is None else grade
    rise = v[:, 2] - np.einsum("mi,mi->m", g, v[:, :2])
    r = np.column_stack([(along if forward else vh) - speed, -sin_y * v[:, 0] + cos_y * v[:, 1], rise])
    J_v = np.zeros((m, 3, 3))
    if forward:
        J_v[:, 0, 0], J_v[:, 0, 1] = cos_y, sin_y
    else:
        J_v[:, 0, 0], J_v[:, 0, 1] = v[:, 0] / vh_safe, v[:, 1] / vh_safe
    J_v[:, 1, 0], J_v[:, 1, 1] = -sin_y, cos_y
    J_v[:, 2, :2] = -g
    J_v[:, 2, 2] = 1.0
    # yaw = atan2(R10, R00); with R -> R Exp(w), dR_i0 = R_i1 w_z - R_i2 w_y
    d00 = np.column_stack([np.zeros(m), -R[:, 0, 2], R[:, 0, 1]])
    d10 = np.column_stack([np.zeros(m), -R[:, 1, 2], R[:, 1, 1]])
    d_yaw = (R[:, 0, 0, None] * d10 - R[:, 1, 0, None] * d00) / h2[:, None]
    J_w = np.zeros((m, 3, 3))
    J_w[:, 1] = -along[:, None] * d_yaw
    if forward:
        J_w[:, 0] = (-sin_y * v[:, 0] + cos_y * v[:, 1])[:, None] * d_yaw
    J_s = np.zeros((m, 3, 1))
    J_s[:, 0, 0] = -1.0
    return r, J_w, J_v, J_s


class _HuberPriors:
    """Priors whitened by ``_terms`` (residuals first), one per keyframe in ``pose_key``,
    each weighed by a Huber loss."""

    pose_key: I64

    def _terms(self, values: gtsam.Values) -> tuple[F64, ...]:
        raise NotImplementedError

    def __len__(self) -> int:
        return len(self.pose_key)

    def error(self, values: gtsam.Values) -> float:
        if not len(self):
            return 0.0
        e, *_ = self._terms(values)
        return float(np.sum(robust_cost(e, "huber", _HUBER_K)))


class GaitPriors(_HuberPriors):
    """Speed near the stretch's mean, no sideways and (beyond the bob) no vertical
    velocity, at keyframes ``pose_key`` / ``velocity_key`` of walking stretch
    ``speed_key``."""

    def __init__(
        self,
        pose_key: I64,
        velocity_key: I64,
        speed_key: I64,
        sigma_speed: float,
        sigma_side: float,
        sigma_vertical: float,
        forward: bool = False,
        grade: F64 | None = None,
        share: F64 | None = None,
    ) -> None:
        """``grade`` (M, 2): the floor's rise per metre under each keyframe (gait_residuals);
        ``share`` (M,): the speed expected at each keyframe as a share of the pace (none: 1)."""
        self.forward = forward
        self.grade = grade
        self.share = None if share is None else np.asarray(share, dtype=np.float64)
        self.pose_key = np.asarray(pose_key, dtype=np.int64)
        self.velocity_key = np.asarray(velocity_key, dtype=np.int64)
        self.speed_key = np.asarray(speed_key, dtype=np.int64)
        self.sigma = np.array([sigma_speed, sigma_side, sigma_vertical])
        self._speeds = np.unique(self.speed_key)
        self._model = gtsam.noiseModel.Unit.Create(3)

    def _terms(self, values: gtsam.Values) -> tuple[F64, F64, F64, F64]:
        R, _ = pose_arrays(values, self.pose_key)
        v = _vectors(values, self.velocity_key)
        speeds = _vectors(values, self._speeds)[:, 0]
        speed = speeds[np.searchsorted(self._speeds, self.speed_key)]
        if self.share is not None:
            speed = speed * self.share
        r, J_w, J_v, J_s = gait_residuals(R, v, speed, self.forward, self.grade)
        if self.share is not None:
            J_s = J_s * self.share[:, None, None]
        return r / self.sigma, J_w / self.sigma[:, None], J_v / self.sigma[:, None], J_s / self.sigma[:, None]

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        if not len(self):
            return graph
        e, J_w, J_v, J_s = self._terms(values)
        w = np.sqrt(robust_weight(e, "huber", _HUBER_K))[:, :, None]
        J_pose = np.concatenate([J_w, np.zeros_like(J_w)], axis=2) * w
        J_v, J_s, b = J_v * w, J_s * w, -e * w[:, :, 0]
        for i in range(len(self)):
            graph.push_back(
                gtsam.JacobianFactor(
                    int(self.pose_key[i]),
                    J_pose[i],
                    int(self.velocity_key[i]),
                    J_v[i],
                    int(self.speed_key[i]),
                    J_s[i],
                    b[i],
                    self._model,
                )
            )
        return graph


def head_height_residuals(R: F64, p: F64, n: F64, d: F64, B: F64, eye: F64) -> tuple[F64, F64, F64, F64]:
    """Unwhitened residuals (M,) ``n.p + d - eye`` (the IMU's height over the floor plane
    less the eye height) and their Jacobians w.r.t. the pose tangent (M, 6), the plane
    tangent (M, 3) and the eye height (M, 1)."""
    m = len(p)
    r = np.einsum("mi,mi->m", n, p) + d - eye
    J_pose = np.zeros((m, 6))
    J_pose[:, 3:] = np.einsum("mi,mij->mj", n, R)
    J_plane = np.empty((m, 3))
    J_plane[:, :2] = np.einsum("mi,mij->mj", p, B)
    J_plane[:, 2] = 1.0
    return r, J_pose, J_plane, -np.ones((m, 1))


class HeadHeightPriors(_HuberPriors):
    """The IMU at keyframe ``pose_key`` stands ``eye_key`` over the floor plane
    ``plane_key`` under the wearer, within ``sigma`` (the bob)."""

    def __init__(self, pose_key: I64, plane_key: I64, eye_key: I64, sigma: float) -> None:
        self.pose_key = np.asarray(pose_key, dtype=np.int64)
        self.plane_key = np.asarray(plane_key, dtype=np.int64)
        self.eye_key = np.asarray(eye_key, dtype=np.int64)
        self.sigma = float(sigma)
        self._planes = np.unique(self.plane_key)
        self._eyes = np.unique(self.eye_key)
        self._model = gtsam.noiseModel.Unit.Create(1)

    def _terms(self, values: gtsam.Values) -> tuple[F64, F64, F64, F64]:
        R, p = pose_arrays(values, self.pose_key)
        pl = plane_arrays(values, self._planes)
        row = np.searchsorted(self._planes, self.plane_key)
        eye = _vectors(values, self._eyes)[np.searchsorted(self._eyes, self.eye_key), 0]
        r, J_pose, J_plane, J_eye = head_height_residuals(
            R, p, pl.normal[row], pl.offset[row], pl.basis[row], eye
        )
        s = 1.0 / self.sigma
        return r * s, J_pose * s, J_plane * s, J_eye * s

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        if not len(self):
            return graph
        e, J_pose, J_plane, J_eye = self._terms(values)
        w = np.sqrt(robust_weight(e, "huber", _HUBER_K))[:, None]
        J_pose, J_plane, J_eye, b = J_pose * w, J_plane * w, J_eye * w, -e * w[:, 0]
        for i in range(len(self)):
            graph.push_back(
                gtsam.JacobianFactor(
                    int(self.pose_key[i]),
                    J_pose[i : i + 1],
                    int(self.plane_key[i]),
                    J_plane[i : i + 1],
                    int(self.eye_key[i]),
                    J_eye[i : i + 1],
                    b[i : i + 1],
                    self._model,
                )
            )
        return graph
