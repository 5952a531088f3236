"""InvenSense MPU-9255 (MPU-9250 register map) with its AK8963 magnetometer in bypass
mode (Waveshare 10-DOF IMU (B)/(C); SENSORS.md section 3).

With INT_PIN_CFG bypass on, the AK8963 appears on the host's bus at 0x0C and is read
directly; its sensitivity adjustment (ASA, from fuse ROM) is applied to every sample.
"""

from __future__ import annotations

import struct
import time

import numpy as np

from drivers.clock import Clock, monotonic_ns
from drivers.i2c import I2CAddress, I2CDevice, check_id
from drivers.icm20948 import rate_divider
from drivers.inertial import AK8963_TO_IMU, MAG_T_PER_LSB, Fifo, full_scale
from drivers.samples import ImuSample, MagSample

SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG, ACCEL_CONFIG_2 = 0x19, 0x1A, 0x1B, 0x1C, 0x1D
INT_PIN_CFG, PWR_MGMT_1, WHO_AM_I = 0x37, 0x6B, 0x75
# FIFO registers: RM-MPU-9250A-00 (SENSORS.md: 512 B, 0x72-0x74)
FIFO_EN, USER_CTRL, FIFO_COUNTH, FIFO_R_W = 0x23, 0x6A, 0x72, 0x74
FIFO_ACCEL_GYRO = 0x78  # GYRO_X/Y/Z_OUT | ACCEL
INT_STATUS, FIFO_OVERFLOW = 0x3A, 0x10  # FIFO_OFLOW_INT, cleared on read
USER_FIFO_EN, USER_FIFO_RST = 0x40, 0x04
IDS = {0x71: "MPU-9250", 0x73: "MPU-9255"}
BYPASS_EN = 0x02
BASE_RATE_HZ = 1000.0  # 1 kHz / (1 + SMPLRT_DIV) with the DLPF on [S31]

AK_ADDRESS, AK_WIA, AK_ST1, AK_HXL, AK_CNTL1, AK_ASA = 0x0C, 0x00, 0x02, 0x03, 0x0A, 0x10
AK_WIA_VALUE = 0x48
AK_FUSE_ROM, AK_POWER_DOWN, AK_16BIT_100HZ = 0x0F, 0x00, 0x16
AK_HOFL = 0x08


class Ak8963:
    """The magnetometer at 0x0C (once bypass is on), 16-bit output at 100 Hz."""

    def __init__(self, device: I2CDevice) -> None:
        self.device = device
        check_id(device, AK_WIA, {AK_WIA_VALUE: "AK8963"})
        device.write(AK_CNTL1, AK_POWER_DOWN)
        time.sleep(0.01)
        device.write(AK_CNTL1, AK_FUSE_ROM)
        time.sleep(0.01)
        asa = np.frombuffer(device.read(AK_ASA, 3), dtype=np.uint8).astype(np.float64)
        # H_adj = H * ((ASA - 128) / 256 + 1), then 0.15 uT/LSB, then into the IMU axes
        self.to_imu = AK8963_TO_IMU @ np.diag((asa - 128.0) / 256.0 + 1.0) * MAG_T_PER_LSB
        device.write(AK_CNTL1, AK_POWER_DOWN)
        time.sleep(0.01)
        device.write(AK_CNTL1, AK_16BIT_100HZ)

    def decode(self, data: bytes, t_ns: int) -> MagSample | None:
        """HXL..HZH (little-endian) and ST2; an overflowed sample is dropped (ST2 HOFL)."""
        if data[6] & AK_HOFL:
            return None
        field = self.to_imu @ np.array(struct.unpack_from("<3h", data), dtype=np.float64)
        return MagSample(t_ns, (float(field[0]), float(field[1]), float(field[2])))

    def poll(self, t_ns: int) -> MagSample | None:
        if not self.device.read(AK_ST1, 1)[0] & 0x01:
            return None
        return self.decode(self.device.read(AK_HXL, 7), t_ns)  # reading ST2 releases the data


class Mpu9255:
    """Accel and gyro through the FIFO, read in bursts; the magnetometer when it has news."""

    def __init__(
        self,
        device: I2CDevice,
        rate_hz: float = 500.0,
        gyro_dps: float = 500,
        accel_g: float = 4,
        dlpf_cfg: int = 3,
        magnetometer: bool = True,
        clock: Clock = monotonic_ns,
    ) -> None:
        self.device = device
        self.clock = clock
        self.name = f"MPU-9255 at {device.where}"
        gbits, self.gyro_lsb, abits, self.accel_lsb = full_scale(self.name, gyro_dps, accel_g)
        div = rate_divider(self.name, rate_hz, BASE_RATE_HZ)
        self.rate_hz = BASE_RATE_HZ / (1 + div)
        self.period_ns = int(1e9 / self.rate_hz)
        self.chip = check_id(device, WHO_AM_I, IDS)
        device.write(PWR_MGMT_1, 0x00)
        time.sleep(0.01)
        device.write(PWR_MGMT_1, 0x01)  # PLL clock
        device.write(CONFIG, dlpf_cfg)
        device.write(SMPLRT_DIV, div)
        device.write(GYRO_CONFIG, gbits << 3)
        device.write(ACCEL_CONFIG, abits << 3)
        device.write(ACCEL_CONFIG_2, 0x03)
        device.write(INT_PIN_CFG, BYPASS_EN)
        self.mag: Ak8963 | None = None
        if magnetometer:
            where = I2CAddress(device.where.bus, AK_ADDRESS)
            self.mag = Ak8963(I2CDevice(device.bus, where, f"AK8963 magnetometer of the {self.name}"))
        device.write(FIFO_EN, FIFO_ACCEL_GYRO)
        self.fifo = Fifo(
            device,
            (FIFO_COUNTH, FIFO_R_W, INT_STATUS, FIFO_OVERFLOW),
            self._reset_fifo,
            self.rate_hz,
            (self.accel_lsb, self.gyro_lsb),
            clock,
        )
        self.fifo.clear()

    def _reset_fifo(self) -> None:
        self.device.write(USER_CTRL, USER_FIFO_RST)
        self.device.write(USER_CTRL, USER_FIFO_EN)

    def poll(self) -> tuple[list[ImuSample], MagSample | None]:
        """What the FIFO holds (returns at once), and a new magnetometer sample if any."""
        samples = self.fifo.read()
        mag = self.mag.poll(self.clock()) if self.mag is not None else None
        return samples, mag
