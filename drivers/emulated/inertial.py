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
from drivers.inertial import ACCEL_FS, AK09916_TO_IMU, AK8963_TO_IMU, DEG, GYRO_FS, MAG_T_PER_LSB, G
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
    """Common to both IMUs: a sample is 'ready' when newer than the last one read out."""

    def __init__(self, imu: ImuSamples, start_ns: int, clock: Clock) -> None:
        super().__init__()
        self.imu = imu
        self.line = Timeline(imu.t, start_ns, clock)
        self.last_read = -1
        self.skipped = 0  # samples the driver never read (polled too late)
        self._counts: dict[tuple[int, int], tuple[NDArray[np.int16], NDArray[np.int16]]] = {}

    def counts(self, gyro_bits: int, accel_bits: int) -> tuple[NDArray[np.int16], NDArray[np.int16]]:
        key = (gyro_bits, accel_bits)
        if key not in self._counts:
            self._counts[key] = imu_counts(self.imu, gyro_bits, accel_bits)
        return self._counts[key]

    def ready(self) -> bool:
        return self.awake() and self.line.index() > self.last_read

    def take(self) -> int:
        i = self.line.index()
        if i > self.last_read:
            self.skipped += max(0, i - self.last_read - 1)
            self.last_read = i
        return i

    def awake(self) -> bool:
        raise NotImplementedError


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

    def awake(self) -> bool:
        return not self.banks[0][icm.PWR_MGMT_1] & 0x40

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
        b[register] = value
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
        end = register + length
        if self.bank == 0:
            if register == icm.INT_STATUS_1:
                b[icm.INT_STATUS_1] = icm.RAW_DATA_RDY if self.ready() else 0
            if register < icm.EXT_SLV_SENS_DATA_00 and end > icm.ACCEL_XOUT_H:
                self._fill_data(b)
            if end > icm.EXT_SLV_SENS_DATA_00:
                self._fill_external(b)
        return bytes(b[(register + i) & 0x7F] for i in range(length))

    def _fill_data(self, b: bytearray) -> None:
        i = self.take() if self.awake() else -1
        if i < 0:
            b[icm.ACCEL_XOUT_H : icm.EXT_SLV_SENS_DATA_00] = bytes(14)
            return
        bank2 = self.banks[2]
        gyro, accel = self.counts((bank2[icm.GYRO_CONFIG_1] >> 1) & 3, (bank2[icm.ACCEL_CONFIG] >> 1) & 3)
        temp = np.array([round((25.0 - 21.0) * 333.87)], dtype=np.int16)
        b[icm.ACCEL_XOUT_H : icm.EXT_SLV_SENS_DATA_00] = (
            np.concatenate([accel[i], gyro[i], temp]).astype(">i2").tobytes()
        )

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

    def on_read(self, register: int, length: int) -> bytes:
        if register == mpu.INT_STATUS:
            self.regs[mpu.INT_STATUS] = mpu.RAW_DATA_RDY if self.ready() else 0
        if register <= mpu.ACCEL_XOUT_H < register + length:
            i = self.take() if self.awake() else -1
            if i >= 0:
                gyro, accel = self.counts(
                    (self.regs[mpu.GYRO_CONFIG] >> 3) & 3, (self.regs[mpu.ACCEL_CONFIG] >> 3) & 3
                )
                temp = np.array([round((25.0 - 21.0) * 333.87)], dtype=np.int16)
                self.regs[mpu.ACCEL_XOUT_H : mpu.ACCEL_XOUT_H + 14] = (
                    np.concatenate([accel[i], temp, gyro[i]]).astype(">i2").tobytes()
                )
        return super().on_read(register, length)
