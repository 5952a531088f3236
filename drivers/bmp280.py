"""Bosch BMP280 barometer: probe, normal-mode setup, one-burst reads and Bosch's integer
compensation (``bmp280_compensate_T_int32`` / ``_P_int64``; SENSORS.md section 3)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from drivers.clock import Clock, monotonic_ns
from drivers.errors import DeviceError
from drivers.i2c import I2CDevice, check_id
from drivers.samples import PressureSample

CHIP_ID = 0xD0
RESET = 0xE0
STATUS = 0xF3
CTRL_MEAS = 0xF4
CONFIG = 0xF5
DATA = 0xF7
CALIB = 0x88
ID_VALUE = 0x58


@dataclass(frozen=True)
class Bmp280Calibration:
    T1: int
    T2: int
    T3: int
    P1: int
    P2: int
    P3: int
    P4: int
    P5: int
    P6: int
    P7: int
    P8: int
    P9: int

    @classmethod
    def from_bytes(cls, raw: bytes) -> Bmp280Calibration:
        """0x88..0x9F, 24 bytes little-endian: T1 and P1 unsigned, the rest signed."""
        return cls(*struct.unpack("<HhhHhhhhhhhh", raw[:24]))


def _div(a: int, b: int) -> int:
    """C's integer division (truncates toward zero), as Bosch's code relies on."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def compensate(cal: Bmp280Calibration, adc_t: int, adc_p: int) -> tuple[int, int, int]:
    """Bosch's integer compensation: (T in 0.01 degC, t_fine, p in Pa * 256 (Q24.8))."""
    var1 = (((adc_t >> 3) - (cal.T1 << 1)) * cal.T2) >> 11
    var2 = (((((adc_t >> 4) - cal.T1) * ((adc_t >> 4) - cal.T1)) >> 12) * cal.T3) >> 14
    t_fine = var1 + var2
    temp = (t_fine * 5 + 128) >> 8

    v1 = t_fine - 128000
    v2 = v1 * v1 * cal.P6
    v2 = v2 + ((v1 * cal.P5) << 17)
    v2 = v2 + (cal.P4 << 35)
    v1 = ((v1 * v1 * cal.P3) >> 8) + ((v1 * cal.P2) << 12)
    v1 = (((1 << 47) + v1) * cal.P1) >> 33
    if v1 == 0:
        return temp, t_fine, 0  # Bosch: avoid a division by zero
    p = 1048576 - adc_p
    p = _div(((p << 31) - v2) * 3125, v1)
    v1 = (cal.P9 * (p >> 13) * (p >> 13)) >> 25
    v2 = (cal.P8 * p) >> 19
    p = ((p + v1 + v2) >> 8) + (cal.P7 << 4)
    return temp, t_fine, p


def raw_adc(data: bytes) -> tuple[int, int]:
    """(adc_T, adc_P) from the 6-byte burst at 0xF7: press msb lsb xlsb, temp msb lsb xlsb."""
    adc_p = data[0] << 12 | data[1] << 4 | data[2] >> 4
    adc_t = data[3] << 12 | data[4] << 4 | data[5] >> 4
    return adc_t, adc_p


class Bmp280:
    """Normal mode, x16 pressure / x2 temperature oversampling, IIR filter 4, 62.5 ms
    standby (about 13 Hz); read in one burst so pressure and temperature are of one sample."""

    name = "BMP280"

    def __init__(self, device: I2CDevice, clock: Clock = monotonic_ns) -> None:
        self.device = device
        self.clock = clock
        check_id(device, CHIP_ID, {ID_VALUE: "BMP280"})
        device.write(RESET, 0xB6)
        self.calibration = Bmp280Calibration.from_bytes(device.read(CALIB, 24))
        if self.calibration.T1 == 0 or self.calibration.P1 == 0:  # unprogrammed or not read
            raise DeviceError(
                f"BMP280 at {device.where}: its calibration reads dig_T1/dig_P1 = 0: the chip does not "
                "answer properly (check the wiring) or is damaged"
            )
        device.write(CONFIG, (0b001 << 5) | (0b010 << 2))  # t_sb 62.5 ms, filter 4
        device.write(CTRL_MEAS, (0b010 << 5) | (0b101 << 2) | 0b11)  # osrs_t x2, osrs_p x16, normal
        self.period_ns = 75_000_000  # standby + conversion; a new value at most this often
        self._next_ns = self.clock()

    def poll(self) -> PressureSample | None:
        """A sample when one is due (cheap to call often)."""
        now = self.clock()
        if now < self._next_ns:
            return None
        self._next_ns = now + self.period_ns
        adc_t, adc_p = raw_adc(self.device.read(DATA, 6))
        temp, _, p = compensate(self.calibration, adc_t, adc_p)
        return PressureSample(self.clock(), p / 256.0, temp / 100.0)
