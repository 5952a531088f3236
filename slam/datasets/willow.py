"""The Willow Garage office as a ROS map_server occupancy grid (willow_map/, BSD).

A grey-level PGM at 0.1 m a pixel with its YAML: 254 free, 205 unknown, darker is more
likely occupied. Row 0 of the image is the map's top (largest y).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from slam.datasets import data_file
from slam.errors import InputError

F64 = NDArray[np.float64]
FOLDER = "willow_map"
MAP = "willow-2010-02-18-0.10"
OCCUPIED_BELOW = 150  # grey level: the map's walls (p > ~0.4), see SOURCE.txt
FREE_ABOVE = 250


@dataclass(frozen=True)
class OccupancyGrid:
    image: NDArray[np.uint8]  # (H, W), row 0 at the top
    resolution: float  # m per pixel
    origin: tuple[float, float]  # world x, y of the bottom-left pixel's corner

    def centres(self, mask: NDArray[np.bool_]) -> F64:
        """World x, y of the centres of the pixels where ``mask`` holds."""
        rows, cols = np.nonzero(mask)
        h = self.image.shape[0]
        x = self.origin[0] + (cols + 0.5) * self.resolution
        y = self.origin[1] + (h - 1 - rows + 0.5) * self.resolution
        return np.column_stack([x, y])

    def occupied(self) -> NDArray[np.bool_]:
        return self.image < OCCUPIED_BELOW

    def free(self) -> NDArray[np.bool_]:
        return self.image > FREE_ABOVE


def _read_pgm(path: Path) -> NDArray[np.uint8]:
    raw = path.read_bytes()
    # P5, then width, height and maxval, each possibly after comment lines
    fields = re.match(rb"P5(?:\s+(?:#[^\n]*\n)?)*?\s*(\d+)\s+(\d+)\s+(\d+)\s", raw)
    if fields is None:
        raise InputError(f"{path}: not a binary PGM (P5)")
    w, h, maxval = (int(v) for v in fields.groups())
    if maxval > 255:
        raise InputError(f"{path}: 16-bit PGM not supported")
    body = raw[fields.end() : fields.end() + w * h]
    if len(body) != w * h:
        raise InputError(f"{path}: {len(body)} bytes of pixels, expected {w * h}")
    return np.frombuffer(body, dtype=np.uint8).reshape(h, w)


def read_map(folder: str | Path | None = None) -> OccupancyGrid:
    meta_path = data_file(folder, FOLDER, f"{MAP}.yaml")
    meta = yaml.safe_load(meta_path.read_text())
    image = _read_pgm(meta_path.parent / meta["image"])
    if meta.get("negate", 0):
        image = 255 - image
    origin = meta.get("origin", [0.0, 0.0, 0.0])
    return OccupancyGrid(image, float(meta["resolution"]), (float(origin[0]), float(origin[1])))
