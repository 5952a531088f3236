"""A Garmin LIDAR-Lite v3 / v3HP register model (SENSORS.md section 1), including its
known faults: NACKs while busy, zeros on repeated-start reads."""

from __future__ import annotations

from collections.abc import Callable

from drivers.clock import Clock, monotonic_ns
from drivers.emulated.bus import RegisterDevice
from drivers.lidarlite import BUSY, HEALTH, NO_PEAK, OVERFLOW_HP, PROCESS_ERROR, SIGNAL_STRENGTH, STATUS
from slam.walk import RangeStatus

# what the beam sees at a time: (status, range in m)
RangeAt = Callable[[int], tuple[RangeStatus, float]]


class LidarLiteModel(RegisterDevice):
    def __init__(
        self,
        range_at: RangeAt,
        version: str = "v3",
        clock: Clock = monotonic_ns,
        acquisition_s: float = 0.002,
        nack_while_busy: bool = True,
    ) -> None:
        super().__init__()
        self.range_at = range_at
        self.version = version
        self.clock = clock
        self.acquisition_ns = int(acquisition_s * 1e9)
        self.nack_while_busy = nack_while_busy
        self.busy_until = 0
        self.resetting_until = 0
        self.commands: list[int] = []  # every value written to ACQ_COMMAND
        self.repeated_start_reads = 0
        self.regs[STATUS] = HEALTH if version == "v3" else 0
        self._pending: tuple[RangeStatus, float] | None = None

    def answers(self) -> bool:
        now = self.clock()
        if now < self.resetting_until:
            return False
        return not (self.nack_while_busy and now < self.busy_until and (now // 100_000) % 2)

    def on_write(self, register: int, value: int) -> None:
        self.regs[register] = value
        if register != 0x00:
            return
        self.commands.append(value)
        now = self.clock()
        if value == 0x00:
            self.resetting_until = now + 22_000_000
            return
        if self.version == "v3" and value not in (0x03, 0x04):
            return
        self._pending = self.range_at(now)
        self.busy_until = now + self.acquisition_ns

    def _finish(self) -> None:
        if self._pending is None or self.clock() < self.busy_until:
            return
        state, metres = self._pending
        self._pending = None
        status = HEALTH if self.version == "v3" else 0
        d_cm, strength = round(metres * 100), 120
        if state == RangeStatus.NO_RETURN:
            d_cm, strength = 1, 10
            status |= NO_PEAK if self.version == "v3" else 0
        elif state == RangeStatus.INVALID:
            status |= PROCESS_ERROR if self.version == "v3" else OVERFLOW_HP
        elif state == RangeStatus.TOO_CLOSE:
            d_cm = 3
        self.regs[STATUS] = status
        self.regs[0x0F], self.regs[0x10] = (d_cm >> 8) & 0xFF, d_cm & 0xFF
        self.regs[SIGNAL_STRENGTH] = strength

    def on_read(self, register: int, length: int) -> bytes:
        self._finish()
        if register == STATUS:
            busy = BUSY if self.clock() < self.busy_until else 0
            return bytes([self.regs[STATUS] | busy])
        if register == 0x8F:  # v3: bit7 asks for auto-increment from 0x0F
            register = 0x0F if self.version == "v3" else register
        return super().on_read(register, length)

    def read(self, length: int, repeated_start: bool) -> bytes:
        if repeated_start:  # not supported by the device: readings of 0 [S6]
            self.repeated_start_reads += 1
            return bytes(length)
        return super().read(length, repeated_start)
