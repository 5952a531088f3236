"""A trajectory of the IMU frame in the world frame, and TUM files of it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from slam.errors import InputError

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Trajectory:
    """Poses world<-IMU at increasing times ``t`` (s, relative to the walk's t0)."""

    t: F64  # (N,)
    position: F64  # (N, 3) m
    quaternion: F64  # (N, 4) x y z w

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", np.ascontiguousarray(self.t, dtype=np.float64))
        object.__setattr__(self, "position", np.ascontiguousarray(self.position, dtype=np.float64))
        q = np.ascontiguousarray(self.quaternion, dtype=np.float64)
        object.__setattr__(self, "quaternion", q / np.linalg.norm(q, axis=1, keepdims=True))
        if not (len(self.t) == len(self.position) == len(self.quaternion)):
            raise ValueError("trajectory t, position and quaternion differ in length")

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def from_rotations(cls, t: F64, rotation: F64, position: F64) -> Trajectory:
        """From (N, 3, 3) rotation matrices world<-IMU."""
        return cls(t, position, Rotation.from_matrix(rotation).as_quat())

    def rotations(self) -> F64:
        return Rotation.from_quat(self.quaternion).as_matrix()

    def yaw(self) -> F64:
        """Heading of the IMU's x axis about world z, rad."""
        x_axis = self.rotations()[:, :, 0]
        return np.arctan2(x_axis[:, 1], x_axis[:, 0])

    def at(self, t: F64) -> tuple[F64, F64]:
        """Rotations (M, 3, 3) and positions (M, 3) at times ``t`` (slerp / linear),
        clamped to the trajectory's span."""
        t = np.clip(np.asarray(t, dtype=np.float64), self.t[0], self.t[-1])
        if len(self.t) == 1:
            rot = np.repeat(self.rotations(), len(t), axis=0)
            return rot, np.repeat(self.position, len(t), axis=0)
        slerp = Slerp(self.t, Rotation.from_quat(self.quaternion))
        pos = np.column_stack([np.interp(t, self.t, self.position[:, k]) for k in range(3)])
        return slerp(t).as_matrix(), pos


def write_tum(path: str | Path, traj: Trajectory, t0_ns: int = 0) -> None:
    """TUM lines `t x y z qx qy qz qw`, absolute seconds (t0 + t), readable by evo."""
    stamps = t0_ns * 1e-9 + traj.t
    table = np.column_stack([stamps, traj.position, traj.quaternion])
    np.savetxt(path, table, fmt=["%.9f"] + ["%.6f"] * 3 + ["%.9f"] * 4)


def read_tum(path: str | Path, t0_ns: int = 0) -> Trajectory:
    """A TUM file as a Trajectory with times relative to ``t0_ns``."""
    try:
        table = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable TUM trajectory ({exc})") from None
    if table.shape[1] != 8 or len(table) == 0:
        raise InputError(f"{path}: a TUM trajectory has 8 columns (t x y z qx qy qz qw)")
    return Trajectory(table[:, 0] - t0_ns * 1e-9, table[:, 1:4], table[:, 4:8])
