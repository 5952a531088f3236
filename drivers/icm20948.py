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
from drivers.inertial import AK09916_TO_IMU, MAG_T_PER_LSB, Fifo, full_scale
from drivers.samples import ImuSample, MagSample

BANK_SEL = 0x7F
# bank 0
WHO_AM_I, USER_CTRL, PWR_MGMT_1, PWR_MGMT_2 = 0x00, 0x03, 0x06, 0x07
ACCEL_XOUT_H, EXT_SLV_SENS_DATA_00 = 0x2D, 0x3B
# FIFO registers (bank 0), not in SENSORS.md: SparkFun ICM-20948 Arduino library, ICM_20948_REGISTERS.h
FIFO_EN_2, FIFO_RST, FIFO_MODE, FIFO_COUNTH, FIFO_R_W = 0x67, 0x68, 0x69, 0x70, 0x72
FIFO_ACCEL_GYRO = 0x1E  # ACCEL_FIFO_EN | GYRO_Z/Y/X_FIFO_EN
INT_STATUS_2, FIFO_OVERFLOW = 0x1B, 0x1F  # FIFO_OVERFLOW_INT, cleared on read
USER_FIFO_EN = 0x40
ID_VALUE = 0xEA
I2C_MST_EN = 0x20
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


def rate_divider(device: str, rate_hz: float, base_hz: float) -> int:
    div = round(base_hz / rate_hz - 1)
    if div < 0 or abs(base_hz / (1 + div) - rate_hz) > 0.01 * rate_hz:
        raise DeviceError(
            f"{device}: sample rate {rate_hz:g} Hz is not available: use {base_hz:g}/(1+n) Hz, "
            f"e.g. {base_hz / 2:g}, {base_hz / 3:g}, {base_hz / 5:g}"
        )
    return div


class Icm20948:
    """Accel and gyro through the FIFO (read in bursts, so a late poll loses nothing
    until 42 samples have piled up), and the magnetometer block at every poll."""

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
        self.device.write(USER_CTRL, USER_FIFO_EN | (I2C_MST_EN if magnetometer else 0))
        self.device.write(FIFO_MODE, 0x00)  # stream
        self.device.write(FIFO_EN_2, FIFO_ACCEL_GYRO)
        self.fifo = Fifo(
            device,
            (FIFO_COUNTH, FIFO_R_W, INT_STATUS_2, FIFO_OVERFLOW),
            self._reset_fifo,
            self.rate_hz,
            (self.accel_lsb, self.gyro_lsb),
            clock,
        )
        self._last_mag = self.device.read(EXT_SLV_SENS_DATA_00, AK_BLOCK)[1:7] if magnetometer else b""
        self.fifo.clear()

    def _reset_fifo(self) -> None:
        self.device.write(FIFO_RST, 0x1F)
        self.device.write(FIFO_RST, 0x00)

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

    def decode_mag(self, block: bytes, t_ns: int) -> MagSample | None:
        """The AK09916 block (ST1, HXL..HZH little-endian, TMPS, ST2) in the IMU frame, if
        it holds a new measurement. The internal master re-reads the AK09916 at every IMU
        sample and so clears ST1.DRDY in the copy within one sample period: a new
        measurement is told by its values changing instead (noise makes repeats rare).
        None too on a magnetic overflow (ST2 HOFL)."""
        data = block[1:7]
        if data == self._last_mag or block[8] & AK_HOFL:
            return None
        self._last_mag = data
        raw = np.array(struct.unpack("<3h", data), dtype=np.float64)
        field = AK09916_TO_IMU @ raw * MAG_T_PER_LSB
        return MagSample(t_ns, (float(field[0]), float(field[1]), float(field[2])))

    def poll(self) -> tuple[list[ImuSample], MagSample | None]:
        """What the FIFO holds (returns at once), and a new magnetometer sample if any."""
        samples = self.fifo.read()
        mag = None
        if self.magnetometer:
            mag = self.decode_mag(self.device.read(EXT_SLV_SENS_DATA_00, AK_BLOCK), self.clock())
        return samples, mag
