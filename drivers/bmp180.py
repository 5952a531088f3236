"""Bosch BMP180 barometer: probe, the temperature-then-pressure conversion cycle and
Bosch's integer algorithm (B5/X1/X2; SENSORS.md section 3)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from drivers.clock import Clock, monotonic_ns
from drivers.errors import DeviceError
from drivers.i2c import I2CDevice, check_id
from drivers.samples import PressureSample

CHIP_ID = 0xD0
ID_VALUE = 0x55
CALIB = 0xAA
CTRL = 0xF4
DATA = 0xF6
START_TEMP = 0x2E
START_PRESSURE = 0x34
TEMP_WAIT_NS = 4_500_000
PRESSURE_WAIT_NS = {0: 4_500_000, 1: 7_500_000, 2: 13_500_000, 3: 25_500_000}


@dataclass(frozen=True)
class Bmp180Calibration:
    AC1: int
    AC2: int
    AC3: int
    AC4: int
    AC5: int
    AC6: int
    B1: int
    B2: int
    MB: int
    MC: int
    MD: int

    @classmethod
    def from_bytes(cls, raw: bytes) -> Bmp180Calibration:
        """0xAA..0xBF: 11 big-endian words, AC4..AC6 unsigned."""
        return cls(*struct.unpack(">hhhHHHhhhhh", raw[:22]))


def _div(a: int, b: int) -> int:
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def compensate(cal: Bmp180Calibration, ut: int, up: int, oss: int) -> tuple[int, int]:
    """(temperature in 0.1 degC, pressure in Pa) from the raw UT and UP; a ValueError when
    the calibration and readings make Bosch's algorithm divide by zero (a damaged chip)."""
    x1 = ((ut - cal.AC6) * cal.AC5) >> 15
    if x1 + cal.MD == 0:
        raise ValueError("X1 + MD = 0")
    x2 = _div(cal.MC << 11, x1 + cal.MD)
    b5 = x1 + x2
    temp = (b5 + 8) >> 4
    b6 = b5 - 4000
    x1 = (cal.B2 * ((b6 * b6) >> 12)) >> 11
    x2 = (cal.AC2 * b6) >> 11
    x3 = x1 + x2
    b3 = _div(((cal.AC1 * 4 + x3) << oss) + 2, 4)
    x1 = (cal.AC3 * b6) >> 13
    x2 = (cal.B1 * ((b6 * b6) >> 12)) >> 16
    x3 = (x1 + x2 + 2) >> 2
    b4 = (cal.AC4 * ((x3 + 32768) & 0xFFFFFFFF)) >> 15
    if b4 == 0:
        raise ValueError("B4 = 0")
    b7 = ((up - b3) & 0xFFFFFFFF) * (50000 >> oss)
    p = _div(b7 * 2, b4) if b7 < 0x80000000 else _div(b7, b4) * 2
    x1 = (p >> 8) * (p >> 8)
    x1 = (x1 * 3038) >> 16
    x2 = (-7357 * p) >> 16
    return temp, p + ((x1 + x2 + 3791) >> 4)


class Bmp180:
    """One temperature and one pressure conversion a cycle, run as a state machine so that
    the caller's loop never sleeps on the barometer."""

    name = "BMP180"

    def __init__(self, device: I2CDevice, clock: Clock = monotonic_ns, oss: int = 3) -> None:
        self.device = device
        self.clock = clock
        self.oss = oss
        check_id(device, CHIP_ID, {ID_VALUE: "BMP180"})
        raw = device.read(CALIB, 22)
        words = [raw[i] << 8 | raw[i + 1] for i in range(0, 22, 2)]
        if any(w in (0x0000, 0xFFFF) for w in words):  # "none of the words has the value 0 or 0xFFFF"
            raise DeviceError(
                f"BMP180 at {device.where}: its calibration EEPROM reads 0x0000/0xFFFF words: the chip "
                "does not answer properly (check the wiring) or is damaged"
            )
        self.calibration = Bmp180Calibration.from_bytes(raw)
        self._ut: int | None = None
        self._ready_ns = 0
        self._start_temperature()

    def _start_temperature(self) -> None:
        self.device.write(CTRL, START_TEMP)
        self._ut = None
        self._ready_ns = self.clock() + TEMP_WAIT_NS

    def poll(self) -> PressureSample | None:
        if self.clock() < self._ready_ns:
            return None
        if self._ut is None:
            raw = self.device.read(DATA, 2)
            self._ut = raw[0] << 8 | raw[1]
            self.device.write(CTRL, START_PRESSURE + (self.oss << 6))
            self._ready_ns = self.clock() + PRESSURE_WAIT_NS[self.oss]
            return None
        raw = self.device.read(DATA, 3)
        t_ns = self.clock()
        up = (raw[0] << 16 | raw[1] << 8 | raw[2]) >> (8 - self.oss)
        try:
            temp, pascal = compensate(self.calibration, self._ut, up, self.oss)
        except ValueError as exc:
            raise DeviceError(
                f"BMP180 at {self.device.where}: readings that cannot be compensated ({exc})"
            ) from None
        self._start_temperature()
        return PressureSample(t_ns, float(pascal), temp / 10.0)
