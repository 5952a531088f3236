"""TDK InvenSense ICM-20948 with its AK09916 magnetometer read through the internal I2C
master (Waveshare 10-DOF IMU (D); SENSORS.md section 3).

Registers are in four banks selected by writing ``bank << 4`` to 0x7F. The AK09916 is
not on the host's bus: slave 0 of the internal master writes its registers once, then
copies ST1..ST2 into EXT_SLV_SENS_DATA at every sample, read with the accel and gyro
data in one burst.
"""

from __future__ import annotations

import struct
import time

import numpy as np

from drivers.clock import Clock, monotonic_ns
from drivers.errors import DeviceError
from drivers.i2c import I2CDevice, check_id
from drivers.inertial import AK09916_TO_IMU, MAG_T_PER_LSB, full_scale, temperature_c
from drivers.samples import ImuSample, MagSample

BANK_SEL = 0x7F
# bank 0
WHO_AM_I, USER_CTRL, PWR_MGMT_1, PWR_MGMT_2, INT_STATUS_1 = 0x00, 0x03, 0x06, 0x07, 0x1A
ACCEL_XOUT_H, EXT_SLV_SENS_DATA_00 = 0x2D, 0x3B
ID_VALUE = 0xEA
I2C_MST_EN = 0x20
RAW_DATA_RDY = 0x01
# bank 2
GYRO_SMPLRT_DIV, GYRO_CONFIG_1, ACCEL_SMPLRT_DIV_1, ACCEL_SMPLRT_DIV_2, ACCEL_CONFIG = (
    0x00,
    0x01,
    0x10,
    0x11,
    0x14,
)
# bank 3
I2C_MST_CTRL, I2C_SLV0_ADDR, I2C_SLV0_REG, I2C_SLV0_CTRL, I2C_SLV0_DO = 0x01, 0x03, 0x04, 0x05, 0x06
# AK09916
AK_ADDRESS, AK_WIA2, AK_ST1, AK_CNTL2, AK_CNTL3 = 0x0C, 0x01, 0x10, 0x31, 0x32
AK_WIA2_VALUE = 0x09
AK_100HZ = 0x08
AK_HOFL = 0x08
AK_BLOCK = 9  # ST1, HXL..HZH, TMPS, ST2 (reading ST2 releases the data)

BASE_RATE_HZ = 1125.0  # ODR = 1125 Hz / (1 + div) with the DLPF on [S24]
DATA_LEN = 14  # accel 6, gyro 6, temp 2


def rate_divider(device: str, rate_hz: float, base_hz: float) -> int:
    div = round(base_hz / rate_hz - 1)
    if div < 0 or abs(base_hz / (1 + div) - rate_hz) > 0.01 * rate_hz:
        raise DeviceError(
            f"{device}: sample rate {rate_hz:g} Hz is not available: use {base_hz:g}/(1+n) Hz, "
            f"e.g. {base_hz / 2:g}, {base_hz / 3:g}, {base_hz / 5:g}"
        )
    return div


class Icm20948:
    """Polls the data-ready flag; each new sample is read in one burst (accel, gyro,
    temperature, magnetometer block) and stamped at the middle of the polls between
    which it became ready."""

    def __init__(
        self,
        device: I2CDevice,
        rate_hz: float = 375.0,
        gyro_dps: float = 500,
        accel_g: float = 4,
        dlpf_cfg: int = 2,
        magnetometer: bool = True,
        clock: Clock = monotonic_ns,
    ) -> None:
        self.device = device
        self.clock = clock
        self.magnetometer = magnetometer
        self.name = f"ICM-20948 at {device.where}"
        self._bank = -1
        gbits, self.gyro_lsb, abits, self.accel_lsb = full_scale(self.name, gyro_dps, accel_g)
        div = rate_divider(self.name, rate_hz, BASE_RATE_HZ)
        self.rate_hz = BASE_RATE_HZ / (1 + div)
        self.period_ns = int(1e9 / self.rate_hz)

        self.bank(0)
        check_id(device, WHO_AM_I, {ID_VALUE: "ICM-20948"})
        device.write(PWR_MGMT_1, 0x80)  # reset
        time.sleep(0.01)
        self._bank = -1
        self.bank(0)
        device.write(PWR_MGMT_1, 0x01)  # wake, best clock
        device.write(PWR_MGMT_2, 0x00)  # accel and gyro on
        self.bank(2)
        device.write(GYRO_SMPLRT_DIV, div)
        device.write(GYRO_CONFIG_1, (dlpf_cfg << 3) | (gbits << 1) | 0x01)
        device.write(ACCEL_SMPLRT_DIV_1, div >> 8)
        device.write(ACCEL_SMPLRT_DIV_2, div & 0xFF)
        device.write(ACCEL_CONFIG, (dlpf_cfg << 3) | (abits << 1) | 0x01)
        if magnetometer:
            self._start_magnetometer()
        self.bank(0)
        self._read_len = DATA_LEN + (AK_BLOCK if magnetometer else 0)
        self._last_poll_ns = self.clock()

    def bank(self, n: int) -> None:
        if n != self._bank:
            self.device.write(BANK_SEL, n << 4)
            self._bank = n

    def _slv0(self, address: int, register: int, ctrl: int, value: int | None = None) -> None:
        self.bank(3)
        self.device.write(I2C_SLV0_ADDR, address)
        self.device.write(I2C_SLV0_REG, register)
        if value is not None:
            self.device.write(I2C_SLV0_DO, value)
        self.device.write(I2C_SLV0_CTRL, ctrl)
        time.sleep(0.01)  # the master runs the transfer at the next sample

    def _start_magnetometer(self) -> None:
        self.bank(0)
        self.device.write(USER_CTRL, I2C_MST_EN)
        self.bank(3)
        self.device.write(I2C_MST_CTRL, 0x4D)
        self._slv0(AK_ADDRESS | 0x80, AK_WIA2, 0x81)
        self.bank(0)
        wia2 = self.device.read(EXT_SLV_SENS_DATA_00, 1)[0]
        if wia2 != AK_WIA2_VALUE:
            raise DeviceError(
                f"AK09916 magnetometer behind the {self.name}: WIA2 reads 0x{wia2:02x}, expected "
                f"0x{AK_WIA2_VALUE:02x}: set `magnetometer: false` if the board has none"
            )
        self._slv0(AK_ADDRESS, AK_CNTL3, 0x81, 0x01)  # soft reset
        self._slv0(AK_ADDRESS, AK_CNTL2, 0x81, AK_100HZ)
        self._slv0(AK_ADDRESS | 0x80, AK_ST1, 0x80 | AK_BLOCK)  # from now on, every sample

    def decode(self, data: bytes, t_ns: int) -> tuple[ImuSample, MagSample | None]:
        """One burst from ACCEL_XOUT_H (big-endian accel, gyro, temp; then the AK09916
        block, little-endian) to SI samples in the IMU frame."""
        ax, ay, az, gx, gy, gz, temp = struct.unpack_from(">7h", data)
        a, g = self.accel_lsb, self.gyro_lsb
        imu = ImuSample(t_ns, (gx * g, gy * g, gz * g), (ax * a, ay * a, az * a), temperature_c(temp))
        if len(data) < DATA_LEN + AK_BLOCK or not data[DATA_LEN] & 0x01 or data[DATA_LEN + 8] & AK_HOFL:
            return imu, None
        raw = np.array(struct.unpack_from("<3h", data, DATA_LEN + 1), dtype=np.float64)
        field = AK09916_TO_IMU @ raw * MAG_T_PER_LSB
        return imu, MagSample(t_ns, (float(field[0]), float(field[1]), float(field[2])))

    def poll(self) -> tuple[ImuSample, MagSample | None] | None:
        """The new sample, if one is ready (returns at once otherwise)."""
        status = self.device.read(INT_STATUS_1, 1)[0]
        now = self.clock()
        before, self._last_poll_ns = self._last_poll_ns, now
        if not status & RAW_DATA_RDY:
            return None
        t_ns = max((before + now) // 2, now - self.period_ns // 2)
        return self.decode(self.device.read(ACCEL_XOUT_H, self._read_len), t_ns)
