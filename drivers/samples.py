"""What the drivers yield: one timestamped sample at a time, in SI units and REP-103 axes,
and the batching of many into the arrays of ``slam.walk``.

Samples are named tuples: a driver makes one per message at up to a few kHz, and a tuple
is several times cheaper to build than a frozen dataclass."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from slam.walk import Calibration, ImuSamples, LidarSamples, MagSamples, PressureSamples, RangeStatus, Walk

Vec3 = tuple[float, float, float]


class ImuSample(NamedTuple):
    t_ns: int  # host monotonic clock
    gyro: Vec3  # rad/s, IMU frame
    accel: Vec3  # m/s^2 specific force, IMU frame
    temperature_c: float = float("nan")


class RangeSample(NamedTuple):
    t_ns: int
    range_m: float  # meaningful only when status is OK
    status: RangeStatus
    raw_distance: int  # as the sensor sent it (cm), so validity can be re-judged offline
    strength: int  # TF family: signal strength; LIDAR-Lite: SIGNAL_STRENGTH register (or -1)
    raw_status: int = 0  # LIDAR-Lite STATUS register; 0 for sensors without one
    temperature_c: float = float("nan")


class MagSample(NamedTuple):
    t_ns: int
    field: Vec3  # tesla, rotated into the IMU (accel/gyro) frame


class PressureSample(NamedTuple):
    t_ns: int
    pascal: float
    temperature_c: float = float("nan")


Sample = ImuSample | RangeSample | MagSample | PressureSample


def _seconds(t_ns: Sequence[int], t0_ns: int) -> np.ndarray:
    return (np.asarray(t_ns, dtype=np.int64) - t0_ns).astype(np.float64) * 1e-9


def walk_from_samples(
    samples: Sequence[Sample], calibration: Calibration | None = None, t0_ns: int | None = None
) -> Walk:
    """A Walk of driver samples (any mix of kinds, in any order within a kind); times are
    relative to ``t0_ns`` (default: the earliest sample)."""
    by_kind: dict[type, list[Sample]] = {ImuSample: [], RangeSample: [], MagSample: [], PressureSample: []}
    for s in samples:
        by_kind[type(s)].append(s)
    stamps = [s.t_ns for s in samples]
    t0 = t0_ns if t0_ns is not None else (min(stamps) if stamps else 0)

    imu = sorted(by_kind[ImuSample], key=lambda s: s.t_ns)
    lidar = sorted(by_kind[RangeSample], key=lambda s: s.t_ns)
    mag = sorted(by_kind[MagSample], key=lambda s: s.t_ns)
    pressure = sorted(by_kind[PressureSample], key=lambda s: s.t_ns)
    return Walk(
        imu=ImuSamples(
            t=_seconds([s.t_ns for s in imu], t0),
            gyro=np.array([s.gyro for s in imu], dtype=np.float64).reshape(-1, 3),
            accel=np.array([s.accel for s in imu], dtype=np.float64).reshape(-1, 3),
        ),
        lidar=LidarSamples(
            t=_seconds([s.t_ns for s in lidar], t0),
            range=np.array([s.range_m for s in lidar], dtype=np.float64),
            status=np.array([int(s.status) for s in lidar], dtype=np.uint8),
        ),
        calibration=calibration if calibration is not None else Calibration(),
        mag=MagSamples(
            t=_seconds([s.t_ns for s in mag], t0),
            field=np.array([s.field for s in mag], dtype=np.float64).reshape(-1, 3),
        )
        if mag
        else None,
        pressure=PressureSamples(
            t=_seconds([s.t_ns for s in pressure], t0), pascal=np.array([s.pascal for s in pressure])
        )
        if pressure
        else None,
        t0_ns=t0,
        source="drivers",
    )
