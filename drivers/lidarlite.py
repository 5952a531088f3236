"""Garmin LIDAR-Lite v3 / v3HP on I2C (SENSORS.md section 1).

Every read is a register write and a separate read transaction, each ending in STOP
(the LIDAR-Lite does not support repeated starts: on a Raspberry Pi a combined read
returns zeros), so this driver never uses smbus2's combined reads.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

from drivers.clock import Clock, monotonic_ns
from drivers.errors import DeviceError
from drivers.i2c import I2CDevice
from drivers.samples import RangeSample
from slam.walk import RangeStatus

ADDRESS = 0x62
ACQ_COMMAND = 0x00
STATUS = 0x01
SIG_COUNT_VAL = 0x02
ACQ_CONFIG_REG = 0x04
SIGNAL_STRENGTH = 0x0E
FULL_DELAY = 0x0F
REF_COUNT_VAL = 0x12
THRESHOLD_BYPASS = 0x1C

RESET = 0x00
MEASURE = 0x03
MEASURE_BIAS_CORRECTED = 0x04
BIAS_EVERY = 100  # "1 out of every 100 readings" [S1]
RESET_WAIT_S = 0.025  # re-initialisation takes about 22 ms
STUCK_ZEROS = 20  # consecutive zero readings: a known stuck state, fixed by a reset [S4]

# Garmin presets: SIG_COUNT_VAL, ACQ_CONFIG_REG, REF_COUNT_VAL, THRESHOLD_BYPASS [S1][S2]
PRESETS: dict[int, tuple[int, int, int, int]] = {
    0: (0x80, 0x08, 0x05, 0x00),  # balanced
    1: (0x1D, 0x08, 0x03, 0x00),  # short range, fast
    2: (0x80, 0x00, 0x03, 0x00),  # default range, higher speed short range
    3: (0xFF, 0x08, 0x05, 0x00),  # maximum range
    4: (0x80, 0x08, 0x05, 0x80),  # high sensitivity
    5: (0x80, 0x08, 0x05, 0xB0),  # low sensitivity
    6: (0x04, 0x01, 0x03, 0x00),  # v3HP short range, high speed
}

# STATUS bits (v3): b0 busy, b3 no peak, b5 health OK, b6 process error; v3HP: b1 overflow
BUSY, OVERFLOW_HP, NO_PEAK, HEALTH, PROCESS_ERROR = 0x01, 0x02, 0x08, 0x20, 0x40
MIN_SIGNAL_V3 = 24  # PX4 rejects v3 readings at or below it [S4]


def range_status(
    version: Literal["v3", "v3hp"], d_cm: int, status: int, strength: int, min_cm: int
) -> RangeStatus:
    """REP-117 status of one reading (SENSORS.md: d <= 1 cm, no peak, overflow, errors)."""
    if d_cm & 0x8000:
        return RangeStatus.INVALID  # high bit set: invalid [S4]
    if version == "v3":
        if status & PROCESS_ERROR or not status & HEALTH:
            return RangeStatus.INVALID
        if status & NO_PEAK or strength <= MIN_SIGNAL_V3:
            return RangeStatus.NO_RETURN
    elif status & OVERFLOW_HP:
        return RangeStatus.INVALID
    if d_cm <= 1:
        return RangeStatus.NO_RETURN  # "if the peak is not above the threshold, it reports 1 cm"
    if d_cm < min_cm:
        return RangeStatus.TOO_CLOSE
    return RangeStatus.OK


@dataclass
class LidarLiteCounters:
    readings: int = 0
    bias_corrections: int = 0
    busy_timeouts: int = 0
    resets: int = 0


class LidarLite:
    """Triggered measurements, stamped when BUSY clears (the end of the acquisition)."""

    def __init__(
        self,
        device: I2CDevice,
        version: Literal["v3", "v3hp"] = "v3",
        clock: Clock = monotonic_ns,
        preset: int = 0,
        min_range_m: float = 0.05,
        busy_timeout_s: float = 0.05,
    ) -> None:
        if preset not in PRESETS or (preset == 6 and version != "v3hp"):
            raise DeviceError(f"LIDAR-Lite {version}: no preset {preset} (0-5, and 6 on the v3HP)")
        self.device = device
        self.version = version
        self.clock = clock
        self.preset = preset
        self.min_cm = round(min_range_m * 100)
        self.busy_timeout_ns = int(busy_timeout_s * 1e9)
        self.counters = LidarLiteCounters()
        self._zeros = 0
        self._distance_reg = 0x8F if version == "v3" else FULL_DELAY  # v3 needs bit7 to auto-increment
        self.name = f"LIDAR-Lite {version} at {device.where}"
        self.reset()

    def _read(self, register: int, length: int = 1) -> bytes:
        out = self.device.read_split(register, length)
        assert out is not None
        return out

    def reset(self) -> None:
        """Re-initialise, then load the preset; a device that never comes back is an error."""
        self.device.write(ACQ_COMMAND, RESET)
        time.sleep(RESET_WAIT_S)
        deadline = self.clock() + 10 * int(RESET_WAIT_S * 1e9)
        while self.device.read_split(STATUS, 1, nack_ok=True) is None:
            if self.clock() > deadline:
                raise DeviceError(
                    f"{self.name}: no answer after a reset: check its power supply (5 V, 100 mA+)"
                )
            time.sleep(0.002)
        for register, value in zip(
            (SIG_COUNT_VAL, ACQ_CONFIG_REG, REF_COUNT_VAL, THRESHOLD_BYPASS),
            PRESETS[self.preset],
            strict=True,
        ):
            self.device.write(register, value)
        self.counters.resets += 1

    def _wait_idle(self) -> tuple[int, int] | None:
        """(STATUS, stamp) once BUSY clears; NACKs while busy are normal [S4]."""
        deadline = self.clock() + self.busy_timeout_ns
        while True:
            got = self.device.read_split(STATUS, 1, nack_ok=True)
            now = self.clock()
            if got is not None and not got[0] & BUSY:
                return got[0], now
            if now > deadline:
                return None
            time.sleep(0.0002)

    def measure(self) -> RangeSample | None:
        """One triggered reading; None when the device stays busy (counted, not fatal)."""
        if self.version == "v3hp" and self._wait_idle() is None:
            self.counters.busy_timeouts += 1
            return None
        bias = self.counters.readings % BIAS_EVERY == 0
        self.device.write(ACQ_COMMAND, MEASURE_BIAS_CORRECTED if bias or self.version == "v3hp" else MEASURE)
        done = self._wait_idle()
        if done is None:
            self.counters.busy_timeouts += 1
            return None
        status, t_ns = done
        raw = self._read(self._distance_reg, 2)
        strength = self._read(SIGNAL_STRENGTH)[0]
        self.counters.readings += 1
        self.counters.bias_corrections += bias
        d_cm = raw[0] << 8 | raw[1]
        self._zeros = self._zeros + 1 if d_cm == 0 else 0
        if self._zeros >= STUCK_ZEROS:
            self._zeros = 0
            self.reset()
        state = range_status(self.version, d_cm, status, strength, self.min_cm)
        metres = d_cm * 0.01 if state == RangeStatus.OK else float("nan")
        return RangeSample(t_ns, metres, state, d_cm, strength, status)
