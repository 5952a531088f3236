"""Project Aria MPS output: the closed-loop trajectory of glasses worn on the head, and
the semi-dense points of the room (aria_mps_sample/, Apache-2.0).

The trajectory is T_world_device at 1 kHz; the world frame is gravity-aligned (z up).
The device frame is a camera's on the glasses, so its axes are not the head's: the
head frame (x forward, y left, z up, REP-103) is fixed by the data itself, z along the
mean of gravity's up in the device frame and x along the mean walking direction.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from slam.datasets import data_file
from slam.errors import InputError
from slam.trajectory import Trajectory

F64 = NDArray[np.float64]
FOLDER = "aria_mps_sample"
_WALKING_M_S = 0.3  # samples faster than this give the walking direction


def read_trajectory(folder: str | Path | None = None) -> Trajectory:
    """The device's trajectory, t in s from its first sample."""
    path = data_file(folder, FOLDER, "closed_loop_trajectory.csv")
    names = path.open().readline().strip().split(",")
    wanted = ["tracking_timestamp_us"] + [
        f"{a}_world_device" for a in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")
    ]
    cols = [names.index(c) for c in wanted]
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=cols)
    if len(data) < 2:
        raise InputError(f"{path}: fewer than two poses")
    t = (data[:, 0] - data[0, 0]) * 1e-6
    keep = np.concatenate([[True], np.diff(t) > 0])  # a repeated stamp adds nothing
    return Trajectory(t[keep], data[keep, 1:4], data[keep, 4:8])


def head_in_device(traj: Trajectory) -> F64:
    """Rotation device <- head: z up on average, x along the mean walking direction."""
    rot = traj.rotations()
    up = np.einsum("nji,j->ni", rot, [0.0, 0.0, 1.0]).mean(axis=0)
    z = up / np.linalg.norm(up)
    v = np.gradient(traj.position, traj.t, axis=0)
    v[:, 2] = 0.0
    moving = np.hypot(v[:, 0], v[:, 1]) > _WALKING_M_S
    if not moving.any():
        raise InputError("the Aria trajectory never walks: no direction for the head's x axis")
    fwd = np.einsum("nji,nj->ni", rot[moving], v[moving] / np.linalg.norm(v[moving], axis=1)[:, None])
    x = fwd.mean(axis=0) - z * (fwd.mean(axis=0) @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def head_trajectory(folder: str | Path | None = None) -> Trajectory:
    """The head frame's trajectory (world <- head), at the device's origin."""
    traj = read_trajectory(folder)
    rot = traj.rotations() @ head_in_device(traj)
    return Trajectory(traj.t, traj.position, Rotation.from_matrix(rot).as_quat())


@dataclass(frozen=True)
class RoomPoints:
    xyz: F64  # (N, 3) world m
    dist_std: F64  # (N,) m


def read_points(folder: str | Path | None = None, max_dist_std_m: float = 0.05) -> RoomPoints:
    """The semi-dense points of the room whose depth is known to ``max_dist_std_m``."""
    path = data_file(folder, FOLDER, "global_points.csv.gz")
    with gzip.open(path, "rt") as fh:
        names = fh.readline().strip().split(",")
        cols = [names.index(c) for c in ("px_world", "py_world", "pz_world", "dist_std")]
        data = np.loadtxt(fh, delimiter=",", usecols=cols)
    good = data[:, 3] < max_dist_std_m
    return RoomPoints(data[good, :3], data[good, 3])
