"""Whole emulated buses as the helmet carries them, fed from a Walk: the Waveshare IMU
boards (accel/gyro chip at 0x68, magnetometer, barometer at 0x77) and a LIDAR-Lite."""

from __future__ import annotations

from typing import Literal

import numpy as np

from drivers.clock import Clock, monotonic_ns
from drivers.emulated.barometers import Bmp180Model, Bmp280Model
from drivers.emulated.bus import EmulatedBus, RegisterDevice
from drivers.emulated.feed import Timeline
from drivers.emulated.inertial import Icm20948Model, Mpu9255Model
from drivers.emulated.lidarlite import LidarLiteModel, RangeAt
from drivers.lidarlite import ADDRESS as LIDARLITE_ADDRESS
from slam.walk import LidarSamples, RangeStatus, Walk


def imu_board(
    walk: Walk,
    start_ns: int,
    chip: Literal["icm20948", "mpu9255"] = "icm20948",
    clock: Clock = monotonic_ns,
    who_am_i: int | None = None,
) -> EmulatedBus:
    """Waveshare (D) (ICM-20948 + BMP280) or (B) (MPU-9255 + BMP180), serving the walk from
    ``start_ns`` (the host time of the walk's t = 0)."""
    devices: dict[int, RegisterDevice] = {}
    if chip == "icm20948":
        imu = Icm20948Model(walk.imu, walk.mag, start_ns, clock, **_id(who_am_i))
        devices[0x68] = imu
        devices[0x77] = Bmp280Model(walk.pressure, start_ns, clock)
    else:
        mpu = Mpu9255Model(walk.imu, walk.mag, start_ns, clock, **_id(who_am_i))
        devices[0x68], devices[0x0C] = mpu, mpu.ak
        devices[0x77] = Bmp180Model(walk.pressure, start_ns, clock)
    return EmulatedBus(devices)


def _id(who_am_i: int | None) -> dict[str, int]:
    return {} if who_am_i is None else {"who_am_i": who_am_i}


def range_at(lidar: LidarSamples, start_ns: int, clock: Clock = monotonic_ns) -> RangeAt:
    """What the beam of the walk sees at a host time: the newest sample before it."""
    line = Timeline(lidar.t, start_ns, clock)

    def at(now_ns: int) -> tuple[RangeStatus, float]:
        i = max(line.index(now_ns), 0)
        return RangeStatus(int(lidar.status[i])), float(np.nan_to_num(lidar.range[i]))

    return at


def lidarlite_bus(walk: Walk, start_ns: int, version: str = "v3", clock: Clock = monotonic_ns) -> EmulatedBus:
    model = LidarLiteModel(range_at(walk.lidar, start_ns, clock), version, clock)
    return EmulatedBus({LIDARLITE_ADDRESS: model})
