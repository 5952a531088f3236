"""Walks made with numpy for unit tests: a head turning about a fixed pivot in a box
room, IMU signals derived from the motion and ranges cast analytically."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from slam.trajectory import Trajectory
from slam.walk import Calibration, ImuSamples, LidarSamples, Walk

GRAVITY = 9.80665
PIVOT = np.array([-0.12, 0.0, -0.15])  # the config default, IMU frame
LIDAR_XYZ = np.array([0.10, 0.0, 0.03])


@dataclass(frozen=True)
class Room:
    lo: np.ndarray  # (3,) x y z minima (floor at lo[2])
    hi: np.ndarray  # (3,) maxima (ceiling at hi[2])

    def cast(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Range from each origin (inside) along each unit direction to the box."""
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hi = (self.hi - origin) / direction
            t_lo = (self.lo - origin) / direction
        t = np.where(direction > 0, t_hi, np.where(direction < 0, t_lo, np.inf))
        return t.min(axis=1)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance of points (inside or near the box) to its nearest face."""
        return np.minimum(np.abs(points - self.lo), np.abs(points - self.hi)).min(axis=1)


ROOM = Room(np.array([-2.0, -2.5, -1.55]), np.array([3.0, 2.5, 1.0]))


def _attitude(t: np.ndarray, yaw_amp: float, pitch_amp: float, still: float) -> Rotation:
    s = np.clip(t - still, 0.0, None)
    ramp = 1.0 - np.exp(-((s / 0.5) ** 2))  # the head starts moving smoothly
    yaw = ramp * yaw_amp * np.sin(2 * np.pi * 0.25 * s)
    pitch = ramp * pitch_amp * np.sin(2 * np.pi * 0.17 * s)
    return Rotation.from_euler("ZY", np.column_stack([yaw, pitch]))


def sweep_walk(
    duration: float = 20.0,
    yaw_amp: float = 1.0,
    pitch_amp: float = 0.3,
    still: float = 1.0,
    imu_hz: float = 400.0,
    lidar_hz: float = 500.0,
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gyro_noise: float = 0.0,
    range_noise: float = 0.0,
    seed: int = 0,
) -> tuple[Walk, Trajectory]:
    """A head sweeping about ``PIVOT`` (fixed in the world) in ``ROOM``, level at the start."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / imu_hz)
    h = 1e-4

    def pose(tt: np.ndarray) -> tuple[Rotation, np.ndarray]:
        rot = _attitude(tt, yaw_amp, pitch_amp, still)
        return rot, rot.apply(-PIVOT) + PIVOT

    rot, pos = pose(t)
    rot_p, pos_p = pose(t + h)
    rot_m, pos_m = pose(t - h)
    accel_world = (pos_p - 2 * pos + pos_m) / h**2
    omega = (rot_m.inv() * rot_p).as_rotvec() / (2 * h)  # body rate (central difference)
    force = rot.inv().apply(accel_world + np.array([0.0, 0.0, GRAVITY]))
    gyro = omega + np.asarray(gyro_bias) + gyro_noise * rng.standard_normal(omega.shape)

    tl = np.arange(0.0, duration - 1.0 / lidar_hz, 1.0 / lidar_hz) + 0.3e-3
    rot_l, pos_l = pose(tl)
    origin = pos_l + rot_l.apply(LIDAR_XYZ)
    direction = rot_l.apply(np.array([1.0, 0.0, 0.0]))
    ranges = ROOM.cast(origin, direction) + range_noise * rng.standard_normal(len(tl))
    walk = Walk(
        imu=ImuSamples(t, gyro, force),
        lidar=LidarSamples(tl, ranges, np.zeros(len(tl), dtype=np.uint8)),
        calibration=Calibration(lidar_translation=LIDAR_XYZ.copy()),
        t0_ns=1_700_000_000_000_000_000,
        source="synthetic",
    )
    return walk, Trajectory(t, pos, rot.as_quat())
