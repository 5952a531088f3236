"""CARMEN logs of 2-D laser scans with SLAM-corrected poses (carmen_radish/: Radish data
via acschaefer/ple; Intel Research Lab by D. Haehnel, ACES by P. Beeson).

``FLASER n r_1..r_n x y theta odom_x odom_y odom_theta timestamp host logger_timestamp``:
in the "corrected" logs x, y, theta is the laser's corrected pose; the n beams span
180 degrees from the right (-90) counter-clockwise in equal steps.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.datasets import data_file
from slam.errors import InputError

F64 = NDArray[np.float64]
FOLDER = "carmen_radish"
FOV_RAD = np.pi
MAX_RANGE_M = 40.0  # SICK readings at or beyond this are no return (81.9 m and the like)


@dataclass(frozen=True)
class Scans:
    t: F64  # (S,) s, the log's timestamps
    pose: F64  # (S, 3) x, y, theta of the laser (m, rad)
    ranges: F64  # (S, n) m

    def points(self, max_range_m: float = MAX_RANGE_M) -> F64:
        """Every return as a world point (M, 2)."""
        n = self.ranges.shape[1]
        beam = -FOV_RAD / 2 + np.arange(n) * FOV_RAD / n
        angle = self.pose[:, 2:3] + beam[None, :]
        ok = (self.ranges > 0.05) & (self.ranges < max_range_m)
        x = self.pose[:, 0:1] + self.ranges * np.cos(angle)
        y = self.pose[:, 1:2] + self.ranges * np.sin(angle)
        return np.column_stack([x[ok], y[ok]])


def read_scans(name: str, folder: str | Path | None = None) -> Scans:
    """The FLASER scans of ``<name>-corrected.log.gz`` (intel, aces, ...)."""
    path = data_file(folder, FOLDER, f"{name}-corrected.log.gz")
    with gzip.open(path, "rt") as fh:
        rows = [line.split() for line in fh if line.startswith("FLASER ")]
    if not rows:
        raise InputError(f"{path}: no FLASER lines")
    n = int(rows[0][1])
    if any(int(r[1]) != n for r in rows):
        raise InputError(f"{path}: scans of different beam counts")
    data = np.array([r[2 : 2 + n + 7] for r in rows], dtype=np.float64)
    return Scans(t=data[:, n + 6], pose=data[:, n : n + 3], ranges=data[:, :n])
