"""A recorded walk: every sensor sample as numpy arrays, plus the calibration.

Times are float64 seconds relative to ``Walk.t0_ns`` (the absolute stamp, in ns, of the
time origin), so that hours of data keep sub-nanosecond resolution and absolute stamps
round-trip exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


class RangeStatus(IntEnum):
    """REP-117 range statuses (the reason a range is not a usable number)."""

    OK = 0
    NO_RETURN = 1  # +inf: nothing within max range
    TOO_CLOSE = 2  # -inf: below min range
    INVALID = 3  # NaN: erroneous measurement


def status_from_ranges(ranges: F64) -> NDArray[np.uint8]:
    """REP-117 encoding of a range array into statuses (finite values are OK)."""
    status = np.zeros(ranges.shape, dtype=np.uint8)
    status[np.isposinf(ranges)] = RangeStatus.NO_RETURN
    status[np.isneginf(ranges)] = RangeStatus.TOO_CLOSE
    status[np.isnan(ranges)] = RangeStatus.INVALID
    return status


def ranges_for_bag(ranges: F64, status: NDArray[np.uint8]) -> F64:
    """The REP-117 float each sample is written as: its range when OK, else ±inf / NaN."""
    out = np.asarray(ranges, dtype=np.float64).copy()
    out[status == RangeStatus.NO_RETURN] = np.inf
    out[status == RangeStatus.TOO_CLOSE] = -np.inf
    out[status == RangeStatus.INVALID] = np.nan
    return out


def _as(a: object, shape_tail: tuple[int, ...], name: str, dtype: type = np.float64) -> NDArray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.shape[1:] != shape_tail or arr.ndim != 1 + len(shape_tail):
        raise ValueError(f"{name} must have shape (N, {', '.join(map(str, shape_tail))}), got {arr.shape}")
    return arr


@dataclass(frozen=True)
class ImuSamples:
    t: F64  # (N,) s
    gyro: F64  # (N, 3) rad/s, IMU frame
    accel: F64  # (N, 3) m/s^2 specific force, IMU frame

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _as(self.t, (), "imu.t"))
        object.__setattr__(self, "gyro", _as(self.gyro, (3,), "imu.gyro"))
        object.__setattr__(self, "accel", _as(self.accel, (3,), "imu.accel"))
        if not (len(self.t) == len(self.gyro) == len(self.accel)):
            raise ValueError("imu.t, imu.gyro and imu.accel differ in length")

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class LidarSamples:
    t: F64  # (M,) s
    range: F64  # (M,) m; meaningful only where status == OK
    status: NDArray[np.uint8]  # (M,) RangeStatus values

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _as(self.t, (), "lidar.t"))
        object.__setattr__(self, "range", _as(self.range, (), "lidar.range"))
        object.__setattr__(self, "status", _as(self.status, (), "lidar.status", np.uint8))
        if not (len(self.t) == len(self.range) == len(self.status)):
            raise ValueError("lidar.t, lidar.range and lidar.status differ in length")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def ok(self) -> NDArray[np.bool_]:
        return self.status == RangeStatus.OK


@dataclass(frozen=True)
class MagSamples:
    t: F64  # (K,) s
    field: F64  # (K, 3) tesla, IMU frame

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _as(self.t, (), "mag.t"))
        object.__setattr__(self, "field", _as(self.field, (3,), "mag.field"))

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class PressureSamples:
    t: F64  # (K,) s
    pascal: F64  # (K,) Pa

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _as(self.t, (), "pressure.t"))
        object.__setattr__(self, "pascal", _as(self.pascal, (), "pressure.pascal"))

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Calibration:
    """Where the lidar sits on the IMU, and what it can measure."""

    imu_frame: str = "imu_link"
    lidar_frame: str = "lidar_link"
    lidar_translation: F64 = field(default_factory=lambda: np.zeros(3))  # lidar origin in IMU frame, m
    # x y z w, rotating lidar-frame vectors into the IMU frame
    lidar_quaternion: F64 = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    min_range: float = 0.05
    max_range: float = 40.0
    field_of_view: float = 0.008
    source: str = "config"  # "config" or "tf_static"

    def rotation(self) -> F64:
        """3x3 rotation taking lidar-frame vectors into the IMU frame."""
        x, y, z, w = (float(v) for v in self.lidar_quaternion / np.linalg.norm(self.lidar_quaternion))
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )

    def beam_in_imu(self) -> F64:
        """Unit beam direction (the lidar's +x) in the IMU frame."""
        return self.rotation()[:, 0].copy()


@dataclass(frozen=True)
class Repair:
    """A correction made to the input, counted so that nothing changes silently."""

    topic: str
    kind: str  # e.g. "unsorted", "duplicate", "nan_range", "gap"
    count: int
    detail: str = ""

    def __str__(self) -> str:
        extra = f" ({self.detail})" if self.detail else ""
        return f"{self.topic}: {self.kind} x{self.count}{extra}"


@dataclass(frozen=True)
class Walk:
    imu: ImuSamples
    lidar: LidarSamples
    calibration: Calibration = field(default_factory=Calibration)
    mag: MagSamples | None = None
    pressure: PressureSamples | None = None
    t0_ns: int = 0
    source: str = ""
    repairs: tuple[Repair, ...] = ()

    @property
    def duration_s(self) -> float:
        starts = [s.t[0] for s in (self.imu, self.lidar) if len(s)]
        ends = [s.t[-1] for s in (self.imu, self.lidar) if len(s)]
        return float(max(ends) - min(starts)) if starts else 0.0

    def absolute(self, t: F64) -> F64:
        """Relative times as absolute seconds (for TUM files and reports)."""
        return self.t0_ns * 1e-9 + np.asarray(t, dtype=np.float64)
