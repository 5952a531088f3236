"""Register models of the BMP280 and BMP180, with Bosch's datasheet calibration, serving
a Walk's pressures as the raw ADC values that compensate back to them."""

from __future__ import annotations

import struct
from collections.abc import Callable

from drivers import bmp180, bmp280
from drivers.clock import Clock, monotonic_ns
from drivers.emulated.bus import RegisterDevice
from drivers.emulated.feed import Timeline
from slam.walk import PressureSamples

# Bosch's worked examples (BMP280 datasheet 3.12; BMP180 datasheet 3.5)
BMP280_EXAMPLE = bmp280.Bmp280Calibration(
    27504, 26435, -1000, 36477, -10685, 3024, 2855, 140, -7, 15500, -14600, 6000
)
BMP280_ADC_T = 519888  # 25.08 degC
BMP180_EXAMPLE = bmp180.Bmp180Calibration(408, -72, -14383, 32741, 32757, 23153, 6190, 4, -32768, -8711, 2868)
BMP180_UT = 27898  # 15.0 degC


def invert(compensated: Callable[[int], int], target: int, lo: int, hi: int) -> int:
    """The raw value in [lo, hi] whose compensation comes closest to ``target``
    (compensation is monotonic in the raw value, either way)."""
    rising = compensated(hi) > compensated(lo)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if (compensated(mid) < target) == rising:
            lo = mid
        else:
            hi = mid
    return min((lo, hi), key=lambda r: abs(compensated(r) - target))


class _PressureFeed:
    def __init__(
        self, pressure: PressureSamples | None, start_ns: int, clock: Clock, default_pa: float
    ) -> None:
        self.pressure = pressure
        self.line = Timeline(pressure.t, start_ns, clock) if pressure is not None else None
        self.default_pa = default_pa

    def now(self) -> float:
        if self.pressure is None or self.line is None:
            return self.default_pa
        return float(self.pressure.pascal[max(self.line.index(), 0)])


class Bmp280Model(RegisterDevice):
    def __init__(
        self,
        pressure: PressureSamples | None,
        start_ns: int,
        clock: Clock = monotonic_ns,
        chip_id: int = bmp280.ID_VALUE,
        default_pa: float = 101325.0,
    ) -> None:
        super().__init__()
        self.feed = _PressureFeed(pressure, start_ns, clock, default_pa)
        self.regs[bmp280.CHIP_ID] = chip_id
        c = BMP280_EXAMPLE
        self.regs[bmp280.CALIB : bmp280.CALIB + 24] = struct.pack(
            "<HhhHhhhhhhhh", c.T1, c.T2, c.T3, c.P1, c.P2, c.P3, c.P4, c.P5, c.P6, c.P7, c.P8, c.P9
        )

    def on_read(self, register: int, length: int) -> bytes:
        if register == bmp280.DATA and self.regs[bmp280.CTRL_MEAS] & 0x03 == 0x03:
            target = round(self.feed.now() * 256)
            adc_p = invert(
                lambda r: bmp280.compensate(BMP280_EXAMPLE, BMP280_ADC_T, r)[2], target, 0, (1 << 20) - 1
            )
            t = BMP280_ADC_T
            self.regs[bmp280.DATA : bmp280.DATA + 6] = bytes(
                [
                    adc_p >> 12,
                    (adc_p >> 4) & 0xFF,
                    (adc_p & 0xF) << 4,
                    t >> 12,
                    (t >> 4) & 0xFF,
                    (t & 0xF) << 4,
                ]
            )
        return super().on_read(register, length)


class Bmp180Model(RegisterDevice):
    def __init__(
        self,
        pressure: PressureSamples | None,
        start_ns: int,
        clock: Clock = monotonic_ns,
        chip_id: int = bmp180.ID_VALUE,
        default_pa: float = 101325.0,
    ) -> None:
        super().__init__()
        self.feed = _PressureFeed(pressure, start_ns, clock, default_pa)
        self.clock = clock
        self.regs[bmp180.CHIP_ID] = chip_id
        c = BMP180_EXAMPLE
        self.regs[bmp180.CALIB : bmp180.CALIB + 22] = struct.pack(
            ">hhhHHHhhhhh", c.AC1, c.AC2, c.AC3, c.AC4, c.AC5, c.AC6, c.B1, c.B2, c.MB, c.MC, c.MD
        )
        self.ready_ns = 0
        self.result = b"\x00\x00\x00"
        self.early_reads = 0  # reads before the conversion finished (a driver bug)

    def on_write(self, register: int, value: int) -> None:
        super().on_write(register, value)
        if register != bmp180.CTRL:
            return
        now = self.clock()
        if value == bmp180.START_TEMP:
            self.ready_ns = now + bmp180.TEMP_WAIT_NS
            self.result = bytes([BMP180_UT >> 8, BMP180_UT & 0xFF, 0])
        elif value & 0x3F == bmp180.START_PRESSURE:
            oss = value >> 6
            self.ready_ns = now + bmp180.PRESSURE_WAIT_NS[oss]
            up = invert(
                lambda r: bmp180.compensate(BMP180_EXAMPLE, BMP180_UT, r, oss)[1],
                round(self.feed.now()),
                1 << (12 + oss),  # below it, up < B3 and the unsigned arithmetic wraps
                (1 << (16 + oss)) - 1,
            )
            self.result = (up << (8 - oss)).to_bytes(3, "big")

    def on_read(self, register: int, length: int) -> bytes:
        if register == bmp180.DATA:
            if self.clock() < self.ready_ns:
                self.early_reads += 1
            else:
                self.regs[bmp180.DATA : bmp180.DATA + 3] = self.result
        return super().on_read(register, length)
