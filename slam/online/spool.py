"""The final keyframes of a live session kept on disk, not in memory: a long session's map
grows in two append-only files (unlinked at once, so nothing is left behind whatever
ends the process) and is read back once, for the outputs."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from slam.online.estimator import FinalKeyframe

F64 = NDArray[np.float64]
_POSE_COLUMNS = 13  # t, rotation (row-major 3 x 3), position
_POINT_COLUMNS = 5  # x, y, z, t, plane track


class KeyframeSpool:
    def __init__(self, directory: Path | None = None) -> None:
        """``directory``: where the files go (the output folder on the helmet, whose disk
        holds the map; the system's temporary folder when None)."""
        # Open for the spool's life (closed, and so freed, when it is collected).
        self._poses = tempfile.TemporaryFile(dir=directory)  # noqa: SIM115
        self._points = tempfile.TemporaryFile(dir=directory)  # noqa: SIM115
        self.n_keyframes = 0
        self.n_points = 0

    def add(self, kf: FinalKeyframe) -> None:
        self._poses.write(np.concatenate([[kf.t], kf.rotation.ravel(), kf.position]).tobytes())
        self.n_keyframes += 1
        if len(kf.points):
            rows = np.column_stack([kf.points, kf.ray_t, kf.plane.astype(np.float64)])
            self._points.write(np.ascontiguousarray(rows, dtype=np.float64).tobytes())
            self.n_points += len(rows)

    @staticmethod
    def _read(file: IO[bytes], columns: int) -> F64:
        file.flush()
        file.seek(0)
        rows = np.fromfile(file, dtype=np.float64).reshape(-1, columns)
        file.seek(0, 2)  # later appends go on at the end
        return rows

    def poses(self) -> tuple[F64, F64, F64]:
        """Times (K,), rotations (K, 3, 3) and positions (K, 3)."""
        rows = self._read(self._poses, _POSE_COLUMNS)
        return rows[:, 0], rows[:, 1:10].reshape(-1, 3, 3), rows[:, 10:13]

    def points(self) -> tuple[F64, F64, NDArray[np.int64]]:
        """World points (N, 3), their sample times (N,) and plane tracks (N,, -1 none)."""
        rows = self._read(self._points, _POINT_COLUMNS)
        return rows[:, :3], rows[:, 3], rows[:, 4].astype(np.int64)
