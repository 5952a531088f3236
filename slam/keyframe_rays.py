"""Rays tied to keyframes, placed inside their interval by the IMU's own motion.

A ray at time t in keyframe k's interval has the pose ``T_k * delta``: the rotation of
``delta`` is the gyro's own rotation from t_k to t (fixed, from dead reckoning: a bias
error of 0.01 rad/s turns it by 0.01 deg over 20 ms), its translation the linear
interpolation between the current estimates of keyframes k and k + 1, refreshed before
every solve. The beam origin and direction then live in keyframe k's body frame and the
range factors (slam.factors.range) see only the keyframe pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slam import so3
from slam.config import LidarProfile
from slam.factors.range import RayBundle
from slam.graph import Keyframes
from slam.trajectory import Trajectory
from slam.walk import Calibration, Walk

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class KeyframeRays:
    index: I64  # (N,) index into walk.lidar (OK rays only)
    t: F64  # (N,)
    range: F64  # (N,)
    sigma: F64  # (N,) m
    keyframe: I64  # (N,) the keyframe starting the ray's interval
    fraction: F64  # (N,) (t - t_k) / (t_k+1 - t_k)
    rotation_offset: F64  # (N, 3, 3) R_k^T R(t), from the gyro
    lever: F64  # (3,) lidar origin in the IMU frame
    beam: F64  # (3,) beam direction in the IMU frame

    def __len__(self) -> int:
        return len(self.t)


def range_sigma(ranges: F64, profile: LidarProfile) -> F64:
    """Per-ray noise: the profile's sigma growing with range, and its quantisation."""
    return np.sqrt((profile.sigma + profile.sigma_per_m * ranges) ** 2 + profile.resolution**2 / 12.0)


def tie_rays(walk: Walk, keyframes: Keyframes, rotation: F64, profile: LidarProfile) -> KeyframeRays:
    """``rotation``: (N_imu, 3, 3) dead-reckoned world <- IMU rotations."""
    imu_t = walk.imu.t
    index = np.flatnonzero(walk.lidar.ok & (walk.lidar.t >= imu_t[0]) & (walk.lidar.t <= imu_t[-1]))
    return tie(
        index,
        walk.lidar.t[index],
        walk.lidar.range[index],
        imu_t,
        rotation,
        keyframes,
        walk.calibration,
        profile,
    )


def tie(
    index: I64,
    t: F64,
    rng: F64,
    imu_t: F64,
    rotation: F64,
    keyframes: Keyframes,
    calibration: Calibration,
    profile: LidarProfile,
) -> KeyframeRays:
    """Rays at ``t`` (within the keyframes' span) tied to the keyframes on the IMU samples
    ``imu_t`` with their gyro rotations ``rotation`` (N_imu, 3, 3; in any frame, only
    the change since each keyframe counts)."""
    k = np.clip(np.searchsorted(keyframes.t, t, side="right") - 1, 0, len(keyframes) - 2)
    span = keyframes.t[k + 1] - keyframes.t[k]
    fraction = (t - keyframes.t[k]) / span
    at_ray = so3.slerp(imu_t, rotation, t)
    at_key = rotation[keyframes.index[k]]
    offset = np.einsum("nji,njk->nik", at_key, at_ray)
    return KeyframeRays(
        index=index,
        t=t,
        range=rng,
        sigma=range_sigma(rng, profile),
        keyframe=k.astype(np.int64),
        fraction=fraction,
        rotation_offset=offset,
        lever=np.asarray(calibration.lidar_translation, dtype=np.float64),
        beam=calibration.beam_in_imu(),
    )


def place(rays: KeyframeRays, R: F64, p: F64) -> tuple[F64, F64, F64, F64]:
    """With keyframe rotations R (K, 3, 3) and positions p (K, 3): each ray's beam origin
    and direction in its keyframe's body frame, and in the world."""
    k = rays.keyframe
    Rk = R[k]
    step = np.einsum("nji,nj->ni", Rk, p[k + 1] - p[k])
    origin_body = rays.fraction[:, None] * step + rays.rotation_offset @ rays.lever
    direction_body = rays.rotation_offset @ rays.beam
    origin = p[k] + np.einsum("nij,nj->ni", Rk, origin_body)
    direction = np.einsum("nij,nj->ni", Rk, direction_body)
    return origin_body, direction_body, origin, direction


def bundle(
    rays: KeyframeRays, select: NDArray[np.bool_], pose_keys: I64, origin_body: F64, direction_body: F64
) -> RayBundle:
    """The selected rays as range-factor input (``pose_keys``: the key of each keyframe)."""
    return RayBundle(
        pose_keys[rays.keyframe[select]],
        origin_body[select],
        direction_body[select],
        rays.range[select],
        rays.sigma[select],
    )


def dense_trajectory(imu_t: F64, keyframes: Keyframes, rotation: F64, R: F64, p: F64) -> Trajectory:
    """The keyframe poses R, p filled in at every IMU sample the same way rays are placed
    (gyro rotation inside the interval, linear position), for mapping: slerp between
    keyframes would miss the head's angular acceleration."""
    k = np.clip(np.searchsorted(keyframes.t, imu_t, side="right") - 1, 0, len(keyframes) - 2)
    fraction = (imu_t - keyframes.t[k]) / (keyframes.t[k + 1] - keyframes.t[k])
    offset = np.einsum("nji,njk->nik", rotation[keyframes.index[k]], rotation)
    return Trajectory.from_rotations(imu_t, R[k] @ offset, p[k] + fraction[:, None] * (p[k + 1] - p[k]))
