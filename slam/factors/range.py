"""Range factors: each ray's measured range against a plane landmark.

A ray is tied to the keyframe that starts its interval: its beam origin ``a`` and
direction ``c`` are given in that keyframe's body frame (placed there by the IMU's own
motion inside the interval, see slam.graph), so the world origin is ``p = t + R a`` and
the world direction ``u = R c``. With the plane ``n.x + d = 0`` (OrientedPlane3, Open3D's
``[a, b, c, d]``) the expected range is ``r = -(n.p + d) / (n.u)``.

Jacobians, with the Pose3 tangent ``[w, v]`` in the body frame (``T Exp(xi)``) and the
OrientedPlane3 tangent ``[B^T dn (2), dd]`` (``B`` the normal's Unit3 basis):
``dr/dw = -((a + r c) x m) / D``, ``dr/dv = -m / D``, ``dr/dn = -(q^T B) / D``,
``dr/dd = -1 / D``, with ``m = R^T n`` (the normal in the body frame), ``D = n.u`` and
``q = p + r u`` (the hit point in the world).
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from numpy.typing import NDArray

from slam.factors.robust import Loss, robust_cost, robust_weight

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class PlaneArrays:
    """Planes as arrays: normals (P, 3), offsets (P,), tangent bases (P, 3, 2)."""

    normal: F64
    offset: F64
    basis: F64


def plane_arrays(values: gtsam.Values, keys: I64) -> PlaneArrays:
    planes = [values.atOrientedPlane3(int(k)) for k in keys]
    coeffs = np.array([p.planeCoefficients() for p in planes]).reshape(-1, 4)
    basis = np.array([p.normal().basis() for p in planes]).reshape(-1, 3, 2)
    return PlaneArrays(coeffs[:, :3], coeffs[:, 3], basis)


def pose_arrays(values: gtsam.Values, keys: I64) -> tuple[F64, F64]:
    """Rotations (N, 3, 3) and translations (N, 3) of the poses ``keys``."""
    table = gtsam.utilities.extractPose3(values)
    stored = np.array(gtsam.utilities.allPose3s(values).keys(), dtype=np.int64)
    order = np.argsort(stored)
    rows = order[np.searchsorted(stored, keys, sorter=order)]
    table = table[rows]
    return table[:, :9].reshape(-1, 3, 3), table[:, 9:12].copy()


def expected_range(R: F64, t: F64, a: F64, c: F64, n: F64, d: F64) -> F64:
    """Per ray: R (M, 3, 3), t (M, 3) the keyframe pose, a, c (M, 3) the beam in its body
    frame, n (M, 3), d (M,) the plane. NaN where the beam runs parallel to the plane."""
    m = np.einsum("mji,mj->mi", R, n)
    D = np.einsum("mi,mi->m", m, c)
    N = np.einsum("mi,mi->m", m, a) + np.einsum("mi,mi->m", n, t) + d
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(D) > 1e-12, -N / D, np.nan)


def range_jacobians(R: F64, t: F64, a: F64, c: F64, n: F64, d: F64, B: F64) -> tuple[F64, F64, F64]:
    """Expected range (M,), its Jacobian w.r.t. the pose tangent (M, 6) and w.r.t. the
    plane tangent (M, 3); B (M, 3, 2) is each ray's plane basis."""
    m = np.einsum("mji,mj->mi", R, n)
    D = np.einsum("mi,mi->m", m, c)
    r = -(np.einsum("mi,mi->m", m, a) + np.einsum("mi,mi->m", n, t) + d) / D
    hit_body = a + r[:, None] * c
    inv = -1.0 / D
    J_pose = np.empty((len(r), 6))
    J_pose[:, :3] = np.cross(hit_body, m) * inv[:, None]
    J_pose[:, 3:] = m * inv[:, None]
    hit_world = t + np.einsum("mij,mj->mi", R, hit_body)
    J_plane = np.empty((len(r), 3))
    J_plane[:, :2] = np.einsum("mi,mij->mj", hit_world, B) * inv[:, None]
    J_plane[:, 2] = inv
    return r, J_pose, J_plane


@dataclass(frozen=True)
class RayBundle:
    """Rays tied to keyframes: ``pose_key`` and beam ``origin``/``direction`` in that
    keyframe's body frame, the measured ``range`` and its ``sigma`` (m)."""

    pose_key: I64
    origin: F64
    direction: F64
    range: F64
    sigma: F64

    def __len__(self) -> int:
        return len(self.range)


class RangeFactors:
    """The range factors of rays associated with planes: one Jacobian block per keyframe
    and plane (all its rays stacked), each ray weighed by the robust loss on its own."""

    def __init__(self, rays: RayBundle, plane_key: I64, loss: Loss, k: float) -> None:
        order = np.lexsort((plane_key, rays.pose_key))
        self.pose_key = rays.pose_key[order]
        self.plane_key = np.asarray(plane_key, dtype=np.int64)[order]
        self.origin = rays.origin[order]
        self.direction = rays.direction[order]
        self.range = rays.range[order]
        self.sigma = rays.sigma[order]
        self.loss: Loss = loss
        self.k = k
        self.order = order
        change = np.flatnonzero((np.diff(self.pose_key) != 0) | (np.diff(self.plane_key) != 0))
        self.starts = np.concatenate([[0], change + 1]).astype(np.int64)
        self.ends = np.concatenate([change + 1, [len(self.range)]]).astype(np.int64)
        self.planes = np.unique(self.plane_key)
        self._plane_row = np.searchsorted(self.planes, self.plane_key)
        self._poses = np.unique(self.pose_key)
        self._models: dict[int, gtsam.noiseModel.Unit] = {}

    def __len__(self) -> int:
        return len(self.range)

    def _arrays(self, values: gtsam.Values) -> tuple[F64, F64, F64, F64, F64]:
        R, t = pose_arrays(values, self._poses)
        row = np.searchsorted(self._poses, self.pose_key)
        pl = plane_arrays(values, self.planes)
        return (
            R[row],
            t[row],
            pl.normal[self._plane_row],
            pl.offset[self._plane_row],
            pl.basis[self._plane_row],
        )

    def whitened_residuals(self, values: gtsam.Values) -> F64:
        """(expected - measured) / sigma per ray, in the order the rays were given."""
        if not len(self):
            return np.zeros(0)
        R, t, n, d, _ = self._arrays(values)
        e = (expected_range(R, t, self.origin, self.direction, n, d) - self.range) / self.sigma
        out = np.empty_like(e)
        out[self.order] = e
        return out

    def error(self, values: gtsam.Values) -> float:
        e = self.whitened_residuals(values)
        if np.any(~np.isfinite(e)):
            return float("inf")
        return float(np.sum(robust_cost(e, self.loss, self.k)))

    def linearize(self, values: gtsam.Values) -> gtsam.GaussianFactorGraph:
        graph = gtsam.GaussianFactorGraph()
        if not len(self):
            return graph
        R, t, n, d, B = self._arrays(values)
        r, J_pose, J_plane = range_jacobians(R, t, self.origin, self.direction, n, d, B)
        e = (r - self.range) / self.sigma
        s = np.sqrt(robust_weight(e, self.loss, self.k)) / self.sigma
        J_pose *= s[:, None]
        J_plane *= s[:, None]
        b = -(r - self.range) * s
        for i0, i1, kx, kl in zip(
            self.starts, self.ends, self.pose_key[self.starts], self.plane_key[self.starts], strict=True
        ):
            graph.push_back(
                gtsam.JacobianFactor(
                    int(kx), J_pose[i0:i1], int(kl), J_plane[i0:i1], b[i0:i1], self._unit(int(i1 - i0))
                )
            )
        return graph

    def _unit(self, m: int) -> gtsam.noiseModel.Unit:
        model = self._models.get(m)
        if model is None:
            model = self._models[m] = gtsam.noiseModel.Unit.Create(m)
        return model
