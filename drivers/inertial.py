"""What the InvenSense IMUs (MPU-9255, ICM-20948) and their AKM magnetometers share:
full-scale settings, scaling to SI, the magnetometer axes (SENSORS.md section 3)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from drivers.clock import FrameClock
from drivers.errors import DeviceError
from drivers.i2c import I2CDevice
from drivers.samples import ImuSample

G = 9.80665
DEG = math.pi / 180.0

# full-scale range -> (FS_SEL bits, LSB per unit) [S27][S28]
GYRO_FS: dict[int, tuple[int, float]] = {250: (0, 131.0), 500: (1, 65.5), 1000: (2, 32.8), 2000: (3, 16.4)}
ACCEL_FS: dict[int, tuple[int, float]] = {2: (0, 16384.0), 4: (1, 8192.0), 8: (2, 4096.0), 16: (3, 2048.0)}
MAG_T_PER_LSB = 0.15e-6  # 0.15 uT/LSB, 16-bit output

# The magnetometer dies are mounted in other axes than the accel/gyro die; these take
# magnetometer-frame vectors into the IMU frame (REP-145: one frame for all the data).
AK09916_TO_IMU = np.diag([1.0, -1.0, -1.0])  # ICM-20948: Y and Z negated [S20]
AK8963_TO_IMU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # x<->y, z negated [S23]


def full_scale(device: str, gyro_dps: float, accel_g: float) -> tuple[int, float, int, float]:
    """(gyro FS bits, rad/s per LSB, accel FS bits, m/s^2 per LSB) for the named ranges."""
    if int(gyro_dps) not in GYRO_FS or int(accel_g) not in ACCEL_FS:
        raise DeviceError(
            f"{device}: ranges gyro {gyro_dps:g} dps / accel {accel_g:g} g are not available: "
            f"use gyro {sorted(GYRO_FS)} dps and accel {sorted(ACCEL_FS)} g"
        )
    gbits, gsens = GYRO_FS[int(gyro_dps)]
    abits, asens = ACCEL_FS[int(accel_g)]
    return gbits, DEG / gsens, abits, G / asens


FIFO_SAMPLE_BYTES = 12  # accel xyz then gyro xyz, big-endian int16 (register order)
FIFO_SIZE = 512  # bytes, both chips' datasheets (the ICM-20948 may hold more: 512 is safe)


def decode_fifo(data: bytes, accel_lsb: float, gyro_lsb: float) -> list[list[float]]:
    """Rows of (accel x y z in m/s^2, gyro x y z in rad/s), one a whole FIFO sample."""
    scale = np.array([accel_lsb] * 3 + [gyro_lsb] * 3)
    return (np.frombuffer(data, dtype=">i2").reshape(-1, 6) * scale).tolist()


class Fifo:
    """The accel/gyro FIFO of either chip, read in bursts: the byte count, whole samples,
    then the overflow flag (an overflow before or during the read overwrote the oldest
    bytes, so the burst may be misaligned: it is dropped and the FIFO reset; the gap it
    leaves in the stamps counts the loss)."""

    def __init__(
        self,
        device: I2CDevice,
        registers: tuple[int, int, int, int],  # count (high byte), data, status, overflow mask
        reset: Callable[[], None],
        odr_hz: float,
        lsb: tuple[float, float],  # accel m/s^2, gyro rad/s per count
        clock: Callable[[], int],
    ) -> None:
        self.device = device
        self.count_reg, self.data_reg, self.status_reg, self.overflow_mask = registers
        self.reset = reset
        self.stamper = FrameClock(1e9 / odr_hz)
        self.accel_lsb, self.gyro_lsb = lsb
        self.clock = clock
        self.overflows = 0

    def clear(self) -> None:
        """Empty the FIFO; the samples it held are lost, so the stamps start again (a
        continuation would date the next burst a whole FIFO early)."""
        self.reset()
        self.device.read(self.status_reg, 1)
        self.stamper.restart()

    def read(self) -> list[ImuSample]:
        t_before = self.clock()
        raw = self.device.read(self.count_reg, 2)
        t_after = self.clock()
        count = (raw[0] & 0x1F) << 8 | raw[1]
        if count < FIFO_SAMPLE_BYTES:
            return []
        n = count // FIFO_SAMPLE_BYTES
        data = self.device.read(self.data_reg, n * FIFO_SAMPLE_BYTES)
        if (
            count > FIFO_SIZE - FIFO_SAMPLE_BYTES
            or self.device.read(self.status_reg, 1)[0] & self.overflow_mask
        ):
            self.overflows += 1
            self.clear()
            return []
        rows = decode_fifo(data, self.accel_lsb, self.gyro_lsb)
        # the newest sample is on average half a period old when the count is read
        period = self.stamper.period_ns
        anchor = (t_before + t_after) / 2 - period / 2
        return fifo_samples(rows, self.stamper.stamps(anchor, n, trust=t_after - t_before < period))


def fifo_samples(rows: list[list[float]], stamps: list[int]) -> list[ImuSample]:
    return [ImuSample(t, (r[3], r[4], r[5]), (r[0], r[1], r[2])) for t, r in zip(stamps, rows, strict=True)]
