"""What a processing method (the paper's, the smoother) hands to the writers and the
evaluation: the same shape whichever method made it."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slam.trajectory import Trajectory

F64 = NDArray[np.float64]


class Label(IntEnum):
    """Per-point labels of map.ply (INTERFACE.md)."""

    OTHER = 0
    FLOOR = 1
    WALL = 2
    CEILING = 3
    STEP_UP = 4
    STEP_DOWN = 5


@dataclass(frozen=True)
class Step:
    """One detected step; x, y, z is its edge (top of the riser) in the world frame."""

    t: float  # s, relative to the walk's t0
    x: float
    y: float
    z: float
    height_m: float  # positive
    direction: str  # "up" or "down"


@dataclass
class ProcessResult:
    method: str  # "smoother" or "paper" (or "paper (fallback)")
    trajectory: Trajectory  # the IMU frame's poses, one per keyframe
    points: F64  # (N, 3) map points, world frame
    point_t: F64  # (N,) sample time of each point
    labels: NDArray[np.int32]  # (N,) Label values
    steps: list[Step] = field(default_factory=list)
    report: dict[str, Any] = field(default_factory=dict)
