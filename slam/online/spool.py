"""What a live session must keep until its end kept on disk, not in memory: the final
keyframes (the map) and, from a device, the samples delivered (for the outputs' counts).
Rows of float64 go to append-only files, unlinked at once so that nothing is left behind
whatever ends the process, and are read back once, at the end."""

from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.online.estimator import FinalKeyframe

F64 = NDArray[np.float64]


class RowSpool:
    """Rows of ``columns`` float64 values, appended one or many at a time."""

    def __init__(self, columns: int, directory: Path | None = None) -> None:
        """``directory``: where the file goes (the output folder on the helmet, whose disk
        holds the map; the system's temporary folder when None)."""
        self.columns = columns
        # Open for the spool's life (closed, and so freed, when it is collected).
        self._file = tempfile.TemporaryFile(dir=directory)  # noqa: SIM115
        self._row = struct.Struct(f"<{columns}d")
        self.rows = 0

    def add_row(self, *values: float) -> None:
        self._file.write(self._row.pack(*values))
        self.rows += 1

    def add(self, rows: F64) -> None:
        self._file.write(np.ascontiguousarray(rows, dtype="<f8").tobytes())
        self.rows += len(rows)

    def read(self) -> F64:
        """Every row so far (rows, columns); later rows go on at the end."""
        self._file.flush()
        self._file.seek(0)
        out = np.fromfile(self._file, dtype="<f8").reshape(-1, self.columns)
        self._file.seek(0, 2)
        return out


class KeyframeSpool:
    def __init__(self, directory: Path | None = None) -> None:
        self._poses = RowSpool(13, directory)  # t, rotation (row-major 3 x 3), position
        self._points = RowSpool(5, directory)  # x, y, z, t, plane track

    @property
    def n_points(self) -> int:
        return self._points.rows

    def add(self, kf: FinalKeyframe) -> None:
        self._poses.add(np.concatenate([[kf.t], kf.rotation.ravel(), kf.position])[None])
        if len(kf.points):
            self._points.add(np.column_stack([kf.points, kf.ray_t, kf.plane.astype(np.float64)]))

    def poses(self) -> tuple[F64, F64, F64]:
        """Times (K,), rotations (K, 3, 3) and positions (K, 3)."""
        rows = self._poses.read()
        return rows[:, 0], rows[:, 1:10].reshape(-1, 3, 3), rows[:, 10:13]

    def points(self) -> tuple[F64, F64, NDArray[np.int64]]:
        """World points (N, 3), their sample times (N,) and plane tracks (N,, -1 none)."""
        rows = self._points.read()
        return rows[:, :3], rows[:, 3], rows[:, 4].astype(np.int64)
