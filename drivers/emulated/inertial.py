"""Register models of the ICM-20948 (+AK09916 behind its internal I2C master) and the
MPU-9255 (+AK8963 in bypass), serving a Walk's IMU and magnetometer samples as raw counts
at the walk's times."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers import icm20948 as icm
from drivers import mpu9255 as mpu
from drivers.clock import Clock, monotonic_ns
from drivers.emulated.bus import RegisterDevice
from drivers.emulated.feed import Timeline
from drivers.inertial import (
    ACCEL_FS,
    AK09916_TO_IMU,
    AK8963_TO_IMU,
    DEG,
    FIFO_SIZE,
    GYRO_FS,
    MAG_T_PER_LSB,
    G,
)
from slam.walk import ImuSamples, MagSamples

_GYRO_SENS = {bits: sens for bits, sens in GYRO_FS.values()}
_ACCEL_SENS = {bits: sens for bits, sens in ACCEL_FS.values()}


def _int16(values: NDArray[np.float64]) -> NDArray[np.int16]:
    return np.clip(np.round(values), -32768, 32767).astype(np.int16)


def imu_counts(
    imu: ImuSamples, gyro_bits: int, accel_bits: int
) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
    """The walk's gyro (rad/s) and accel (m/s^2) as the counts the chip would output."""
    return _int16(imu.gyro / DEG * _GYRO_SENS[gyro_bits]), _int16(imu.accel / G * _ACCEL_SENS[accel_bits])


class _Magnetometer(RegisterDevice):
    """An AKM magnetometer: ST1.DRDY when a sample newer than the last released one is
    there; reading ST2 releases it."""

    ST1 = 0x10
    DATA = 0x11
    ST2 = 0x18

    def __init__(self, counts: NDArray[np.int16], line: Timeline | None) -> None:
        super().__init__()
        self.counts = counts
        self.line = line
        self.mode = 0
        self.released = -1
        self.reads = 0

    def refresh(self) -> None:
        i = self.line.index() if self.line is not None and self.mode else -1
        if i > self.released:
            self.regs[self.ST1] = 0x01
            self.regs[self.DATA : self.DATA + 6] = self.counts[i].astype("<i2").tobytes()
        else:
            self.regs[self.ST1] = 0x00
        self._newest = i

    def on_read(self, register: int, length: int) -> bytes:
        if register <= self.ST1 < register + length or register <= self.DATA < register + length:
            self.refresh()
        out = super().on_read(register, length)
        if register <= self.ST2 < register + length and self.regs[self.ST1] & 0x01:
            self.released = self._newest
            self.reads += 1
        return out


def _mag_counts(mag: MagSamples | None, to_imu: NDArray[np.float64], adjust: NDArray[np.float64]) -> NDArray:
    if mag is None:
        return np.zeros((0, 3), dtype=np.int16)
    chip = mag.field @ to_imu  # rows: (to_imu.T @ f).T, to_imu orthogonal
    return _int16(chip / MAG_T_PER_LSB / adjust)


class Ak09916Model(_Magnetometer):
    def __init__(self, mag: MagSamples | None, start_ns: int, clock: Clock, wia2: int = icm.AK_WIA2_VALUE):
        super().__init__(
            _mag_counts(mag, AK09916_TO_IMU, np.ones(3)), Timeline(mag.t, start_ns, clock) if mag else None
        )
        self.regs[0x00], self.regs[0x01] = 0x48, wia2

    def on_write(self, register: int, value: int) -> None:
        super().on_write(register, value)
        if register == icm.AK_CNTL2:
            self.mode = value
        elif register == icm.AK_CNTL3 and value & 0x01:
            self.mode = 0


class Ak8963Model(_Magnetometer):
    ST1, DATA, ST2 = mpu.AK_ST1, mpu.AK_HXL, 0x09

    def __init__(self, mag: MagSamples | None, start_ns: int, clock: Clock, host: Mpu9255Model) -> None:
        self.asa = np.array([0xB0, 0xB2, 0xA5], dtype=np.float64)
        adjust = (self.asa - 128.0) / 256.0 + 1.0
        super().__init__(
            _mag_counts(mag, AK8963_TO_IMU, adjust), Timeline(mag.t, start_ns, clock) if mag else None
        )
        self.host = host
        self.regs[mpu.AK_WIA] = mpu.AK_WIA_VALUE
        self.asa_reads_outside_fuse_mode = 0

    def answers(self) -> bool:
        return bool(self.host.regs[mpu.INT_PIN_CFG] & mpu.BYPASS_EN)

    def on_write(self, register: int, value: int) -> None:
        super().on_write(register, value)
        if register == mpu.AK_CNTL1:
            self.mode = value if value != mpu.AK_FUSE_ROM else 0
            self.regs[mpu.AK_ASA : mpu.AK_ASA + 3] = (
                self.asa.astype(np.uint8).tobytes() if value == mpu.AK_FUSE_ROM else bytes(3)
            )


class _Imu(RegisterDevice):
    """Common to both IMUs: a FIFO of 512 bytes filled with accel and gyro (12 bytes a
    sample, big-endian) at the walk's sample times while enabled; when full, the oldest
    bytes are overwritten (stream mode), misaligning what is left, as on the chip."""

    def __init__(self, imu: ImuSamples, start_ns: int, clock: Clock) -> None:
        super().__init__()
        self.imu = imu
        self.line = Timeline(imu.t, start_ns, clock)
        self.fifo = bytearray()
        self.filled = -1  # index of the last sample put in the FIFO
        self.overwritten = 0  # samples lost to overflows
        self.overflowed = False  # the chip's FIFO overflow flag, cleared when read
        self._counts: dict[tuple[int, int], bytes] = {}

    def fifo_bytes(self, gyro_bits: int, accel_bits: int) -> bytes:
        key = (gyro_bits, accel_bits)
        if key not in self._counts:
            gyro, accel = imu_counts(self.imu, gyro_bits, accel_bits)
            self._counts[key] = np.hstack([accel, gyro]).astype(">i2").tobytes()
        return self._counts[key]

    def fifo_on(self) -> bool:
        raise NotImplementedError

    def ranges(self) -> tuple[int, int]:
        raise NotImplementedError

    def fifo_reset(self) -> None:
        self.fifo.clear()
        self.filled = self.line.index()

    def fifo_sync(self) -> None:
        i = self.line.index()
        if not self.fifo_on():
            self.filled = i
            return
        if i > self.filled:
            data = self.fifo_bytes(*self.ranges())
            self.fifo += data[12 * (self.filled + 1) : 12 * (i + 1)]
            self.filled = i
            if len(self.fifo) > FIFO_SIZE:
                self.overwritten += (len(self.fifo) - FIFO_SIZE + 11) // 12
                self.overflowed = True
                del self.fifo[: len(self.fifo) - FIFO_SIZE]

    def fifo_count(self) -> bytes:
        self.fifo_sync()
        return bytes([(len(self.fifo) >> 8) & 0x1F, len(self.fifo) & 0xFF])

    def overflow_status(self, flag: int) -> bytes:
        self.fifo_sync()
        out, self.overflowed = bytes([flag if self.overflowed else 0]), False
        return out

    def fifo_pop(self, n: int) -> bytes:
        self.fifo_sync()
        out = bytes(self.fifo[:n]) + bytes(max(0, n - len(self.fifo)))
        del self.fifo[:n]
        return out


class Icm20948Model(_Imu):
    """Four banks of 128 registers; the internal master's slave 0 talks to the AK09916."""

    def __init__(
        self,
        imu: ImuSamples,
        mag: MagSamples | None,
        start_ns: int,
        clock: Clock = monotonic_ns,
        who_am_i: int = icm.ID_VALUE,
        ak_wia2: int = icm.AK_WIA2_VALUE,
    ) -> None:
        super().__init__(imu, start_ns, clock)
        self.who_am_i = who_am_i
        self.ak = Ak09916Model(mag, start_ns, clock, ak_wia2)
        self._reset()

    def _reset(self) -> None:
        self.banks = [bytearray(128) for _ in range(4)]
        self.bank = 0
        self.banks[0][icm.WHO_AM_I] = self.who_am_i
        self.banks[0][icm.PWR_MGMT_1] = 0x41  # asleep after reset
        self.fifo_reset()

    def awake(self) -> bool:
        return not self.banks[0][icm.PWR_MGMT_1] & 0x40

    def fifo_on(self) -> bool:
        b = self.banks[0]
        return (
            self.awake()
            and bool(b[icm.USER_CTRL] & icm.USER_FIFO_EN)
            and b[icm.FIFO_EN_2] == icm.FIFO_ACCEL_GYRO
        )

    def ranges(self) -> tuple[int, int]:
        bank2 = self.banks[2]
        return (bank2[icm.GYRO_CONFIG_1] >> 1) & 3, (bank2[icm.ACCEL_CONFIG] >> 1) & 3

    def _master_on(self) -> bool:
        return bool(self.banks[0][icm.USER_CTRL] & icm.I2C_MST_EN)

    def on_write(self, register: int, value: int) -> None:
        register &= 0x7F
        if register == icm.BANK_SEL:
            self.bank = (value >> 4) & 0x03
            return
        b = self.banks[self.bank]
        if self.bank == 0 and register == icm.PWR_MGMT_1 and value & 0x80:
            self._reset()
            return
        if self.bank == 0:
            self.fifo_sync()  # what came before a configuration change was stored under the old one
        b[register] = value
        if self.bank == 0 and register == icm.FIFO_RST and value & 0x1F:
            self.fifo_reset()
        slv_addr = b[icm.I2C_SLV0_ADDR]
        writes_ak = not slv_addr & 0x80 and slv_addr & 0x7F == icm.AK_ADDRESS
        if (
            self.bank == 3
            and register == icm.I2C_SLV0_CTRL
            and value & 0x80
            and self._master_on()
            and writes_ak
        ):
            self.ak.write(bytes([b[icm.I2C_SLV0_REG], b[icm.I2C_SLV0_DO]]))

    def on_read(self, register: int, length: int) -> bytes:
        b = self.banks[self.bank]
        if self.bank == 0:
            if register == icm.FIFO_COUNTH:
                return self.fifo_count()[:length]
            if register == icm.FIFO_R_W:
                return self.fifo_pop(length)
            if register == icm.INT_STATUS_2:
                return self.overflow_status(icm.FIFO_OVERFLOW)
            if register + length > icm.EXT_SLV_SENS_DATA_00 and register < icm.FIFO_EN_2:
                self._fill_external(b)
        return bytes(b[(register + i) & 0x7F] for i in range(length))

    def _fill_external(self, b: bytearray) -> None:
        bank3 = self.banks[3]
        ctrl, addr = bank3[icm.I2C_SLV0_CTRL], bank3[icm.I2C_SLV0_ADDR]
        if not (self._master_on() and ctrl & 0x80 and addr & 0x80 and addr & 0x7F == icm.AK_ADDRESS):
            return
        n = ctrl & 0x0F
        self.ak.write(bytes([bank3[icm.I2C_SLV0_REG]]))
        b[icm.EXT_SLV_SENS_DATA_00 : icm.EXT_SLV_SENS_DATA_00 + n] = self.ak.read(n, repeated_start=True)


class Mpu9255Model(_Imu):
    def __init__(
        self,
        imu: ImuSamples,
        mag: MagSamples | None,
        start_ns: int,
        clock: Clock = monotonic_ns,
        who_am_i: int = 0x73,
    ) -> None:
        super().__init__(imu, start_ns, clock)
        self.regs[mpu.WHO_AM_I] = who_am_i
        self.regs[mpu.PWR_MGMT_1] = 0x40
        self.ak = Ak8963Model(mag, start_ns, clock, self)

    def awake(self) -> bool:
        return not self.regs[mpu.PWR_MGMT_1] & 0x40

    def fifo_on(self) -> bool:
        r = self.regs
        return (
            self.awake()
            and bool(r[mpu.USER_CTRL] & mpu.USER_FIFO_EN)
            and r[mpu.FIFO_EN] == mpu.FIFO_ACCEL_GYRO
        )

    def ranges(self) -> tuple[int, int]:
        return (self.regs[mpu.GYRO_CONFIG] >> 3) & 3, (self.regs[mpu.ACCEL_CONFIG] >> 3) & 3

    def on_write(self, register: int, value: int) -> None:
        self.fifo_sync()
        super().on_write(register, value)
        if register == mpu.USER_CTRL and value & mpu.USER_FIFO_RST:
            self.fifo_reset()

    def on_read(self, register: int, length: int) -> bytes:
        if register == mpu.FIFO_COUNTH:
            return self.fifo_count()[:length]
        if register == mpu.FIFO_R_W:
            return self.fifo_pop(length)
        if register == mpu.INT_STATUS:
            return self.overflow_status(mpu.FIFO_OVERFLOW)
        return super().on_read(register, length)
