"""Benewake TF-family lidars on a UART (TFmini Plus, TFmini-S, TF-Luna, TF02-Pro, TFmini):
the 9-byte frame parser, the per-model validity rules and the configuration commands
(SENSORS.md section 2)."""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import serial

from drivers.clock import Clock, FrameClock, monotonic_ns, uart_byte_ns
from drivers.errors import DeviceError
from drivers.samples import RangeSample
from slam.walk import RangeStatus

HEADER = 0x59
_HEADER2 = bytes([HEADER, HEADER])
_FIELDS = struct.Struct("<HHH")  # distance, strength, temperature
FRAME_LEN = 9
BAUD = 115200


@dataclass(frozen=True)
class TfFrames:
    """Frames completed by one chunk of bytes (one entry a frame).

    Plain lists, as all of this path is plain Python: a read holds a few frames, and
    numpy's per-call cost (some 20 us) would outweigh the per-frame work (tools/bench_parsers.py)."""

    distance: list[int]  # Dist_L | Dist_H << 8, as sent
    strength: list[int]
    temp_raw: list[int]
    end: list[int]  # byte offset in the chunk just past the frame's last byte

    def __len__(self) -> int:
        return len(self.end)


_EMPTY = TfFrames([], [], [], [])


@dataclass
class TfFrameParser:
    """Streaming parser of the standard 9-byte frames, fed byte chunks of any size.

    A frame is ``59 59`` followed by 6 data bytes and a checksum (low byte of the sum of
    the first 8). Frames are taken greedily in stream order: the first header whose
    checksum holds wins, and the scan resumes after it, so a chunked stream gives exactly
    the frames of the whole stream. Command replies (``5A ...``) and noise are skipped.
    """

    frames: int = 0
    bad_checksum: int = 0  # headers whose checksum failed, outside any good frame
    skipped_bytes: int = 0  # bytes not part of a good frame
    _tail: bytes = field(default=b"", repr=False)

    def feed(self, chunk: bytes) -> TfFrames:
        buf = self._tail + bytes(chunk)
        base = len(self._tail)
        n = len(buf)
        last = n - FRAME_LEN  # the last start whose frame is complete
        starts: list[int] = []
        p = 0
        find = buf.find
        # bytes.find scans in C; Python runs once per header, not per byte
        while (q := find(_HEADER2, p)) >= 0 and q <= last:
            if sum(buf[q : q + 8]) & 0xFF == buf[q + 8]:
                starts.append(q)
                p = q + FRAME_LEN
            else:
                self.bad_checksum += 1
                p = q + 1
        keep_from = max(p, last + 1)
        self._tail = buf[keep_from:]
        self.frames += len(starts)
        self.skipped_bytes += max(keep_from, 0) - FRAME_LEN * len(starts)
        if not starts:
            return _EMPTY
        dist, strength, temp = zip(*(_FIELDS.unpack_from(buf, q + 2) for q in starts), strict=True)
        shift = FRAME_LEN - base
        return TfFrames(list(dist), list(strength), list(temp), [q + shift for q in starts])


# ---------------------------------------------------------------------------- models

StatusRule = Callable[[int, int], RangeStatus]
OK, NO_RETURN, TOO_CLOSE, INVALID = (
    RangeStatus.OK,
    RangeStatus.NO_RETURN,
    RangeStatus.TOO_CLOSE,
    RangeStatus.INVALID,
)
_NAN = float("nan")


def _plus(dist: int, strength: int) -> RangeStatus:
    # Dist = 0 when Strength < 100 (weak) or = 65535 (overexposed) [S12 Plus manual 5.4]
    if strength == 0xFFFF:
        return INVALID
    if strength < 100 or dist == 0:
        return NO_RETURN
    return TOO_CLOSE if dist < 10 else OK


def _mini_s(dist: int, strength: int) -> RangeStatus:
    # Dist as int16: -1 weak (Strength <= 100), -2 saturation, -4 ambient saturation [S12 Table 8]
    signed = dist - 0x10000 if dist & 0x8000 else dist
    if signed < -1:
        return INVALID
    if signed in (-1, 0):
        return NO_RETURN
    return TOO_CLOSE if signed < 10 else OK


def _luna(dist: int, amp: int) -> RangeStatus:
    # Amp < 100 unreliable (Dist -> dummy_dist, 0); 0xFFFF or > 32768 overexposure [S13 6.4, 6.8]
    if amp > 32768:
        return INVALID
    if amp < 100 or dist == 0:
        return NO_RETURN
    return TOO_CLOSE if dist < 20 else OK


def _tf02_pro(dist: int, strength: int) -> RangeStatus:
    # Strength < 60 -> Dist 4500, and 4500 beyond 45 m [S17]
    if strength < 60 or dist >= 4500 or dist == 0:
        return NO_RETURN
    return TOO_CLOSE if dist < 10 else OK


def _mini(dist: int, strength: int) -> RangeStatus:
    # no flag byte: only the 0.3-12 m range is known [S15][S16]
    if dist == 0 or dist > 1200:
        return NO_RETURN
    return TOO_CLOSE if dist < 30 else OK


@dataclass(frozen=True)
class TfModel:
    name: str
    status: StatusRule
    has_temperature: bool = True
    max_rate_hz: int = 1000
    rate_base_hz: int = 1000  # rates must be rate_base/n
    default_rate_hz: int = 100


MODELS: dict[str, TfModel] = {
    "tfmini_plus": TfModel("TFmini Plus", _plus),
    "tfmini_s": TfModel("TFmini-S", _mini_s),
    "tf_luna": TfModel("TF-Luna", _luna, max_rate_hz=250, rate_base_hz=500),
    "tf02_pro": TfModel("TF02-Pro", _tf02_pro),
    "tfmini": TfModel("TFmini", _mini, has_temperature=False, max_rate_hz=100, rate_base_hz=100),
}


def temperature_c(temp_raw: int) -> float:
    """Chip temperature of the Plus, S, Luna and TF02-Pro: raw/8 - 256 (degrees C)."""
    return temp_raw / 8.0 - 256.0


# ---------------------------------------------------------------------------- commands


def command(cmd_id: int, payload: bytes = b"") -> bytes:
    """``5A Len ID payload Sum``: Len counts every byte, Sum is the low byte of the sum."""
    body = bytes([0x5A, len(payload) + 4, cmd_id]) + payload
    return body + bytes([sum(body) & 0xFF])


def frame_rate_command(hz: int) -> bytes:
    """Output rate in Hz (0 = trigger mode), u16 little-endian."""
    return command(0x03, int(hz).to_bytes(2, "little"))


def output_command(on: bool) -> bytes:
    return command(0x07, bytes([1 if on else 0]))


def trigger_command() -> bytes:
    return command(0x04)


def save_command() -> bytes:
    """Settings are volatile until saved."""
    return command(0x11)


def format_cm_command() -> bytes:
    return command(0x05, b"\x01")


def check_rate(model: TfModel, hz: int) -> None:
    if not 1 <= hz <= model.max_rate_hz or model.rate_base_hz % hz:
        raise DeviceError(
            f"{model.name}: frame rate {hz} Hz is not available: use {model.rate_base_hz}/n Hz "
            f"up to {model.max_rate_hz} Hz"
        )


# ---------------------------------------------------------------------------- driver


class TfLidar:
    """A TF-family lidar on an open serial port: configures it, then turns the byte
    stream into RangeSamples stamped on the host clock."""

    BATCH_NS = 10_000_000

    @property
    def batched(self) -> bool:
        """Whether reads wait for BATCH_NS of frames (rates above 100 Hz)."""
        return self.frame_clock.period_ns < self.BATCH_NS

    def __init__(
        self,
        port: serial.SerialBase,
        model: str,
        url: str,
        baud: int = BAUD,
        clock: Clock = monotonic_ns,
        stall_s: float = 1.0,
    ) -> None:
        if model not in MODELS:
            raise DeviceError(f"unknown TF lidar model {model!r}: use one of {', '.join(MODELS)}")
        self.model = MODELS[model]
        self.port = port
        self.url = url
        self.baud = baud
        self.clock = clock
        self.stall_ns = int(stall_s * 1e9)
        self.parser = TfFrameParser()
        self.frame_clock = FrameClock(1e9 / self.model.default_rate_hz)
        self._last_frame_ns: int | None = None  # None until reading starts: probe() judges silence
        self.name = f"{self.model.name} at {url}"

    def _send(self, data: bytes) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(
                f"{self.name}: cannot write to the port ({exc}): is it still connected?"
            ) from None

    def configure(self, rate_hz: int | None = None) -> None:
        """Set the frame rate (not saved: the sensor returns to its own at power-up) and
        make sure output is on."""
        if rate_hz is not None and self.model.name != "TFmini":
            check_rate(self.model, rate_hz)
            self._send(frame_rate_command(rate_hz))
            self.frame_clock = FrameClock(1e9 / rate_hz)
        if self.model.name != "TFmini":
            self._send(output_command(True))

    def probe(self, timeout_s: float = 1.5) -> None:
        """Wait for the first good frames; a port without them is an error saying why."""
        deadline = self.clock() + int(timeout_s * 1e9)
        got = 0
        while self.clock() < deadline:
            got += len(self.read())
            if got >= 2:
                self._last_frame_ns = self.clock()  # from now on, silence is a stall
                return
        p = self.parser
        raise DeviceError(
            f"{self.name}: no {self.model.name} frames within {timeout_s:g} s ({p.skipped_bytes} bytes of "
            f"other data, {p.bad_checksum} bad checksums): check the power, TX/RX wiring, the baud rate "
            f"({self.baud}) and that the sensor is in UART mode with output on"
        )

    def discard_input(self) -> None:
        """Drop what waited in the buffers (its arrival times are lost): call it when
        regular reading starts."""
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(f"{self.name}: the port failed ({exc})") from None
        self.parser = TfFrameParser()
        self.frame_clock.restart()
        self._last_frame_ns = self.clock()

    def read(self) -> list[RangeSample]:
        """The frames that arrived since the last call (waits up to the port timeout).

        At high frame rates it first lets 10 ms of frames gather: a read a frame would
        cost more than the frames (tools/bench_parsers.py)."""
        try:
            if self.batched and self.port.in_waiting < FRAME_LEN * self.BATCH_NS / self.frame_clock.period_ns:
                time.sleep(self.BATCH_NS / 1e9)
            chunk = self.port.read(max(self.port.in_waiting, FRAME_LEN))
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(
                f"{self.name}: the port failed ({exc}): the device was unplugged or lost power"
            ) from None
        t_read = self.clock()
        bad_before = self.parser.bad_checksum
        frames = self.parser.feed(chunk)
        if not len(frames):
            if self._last_frame_ns is not None and t_read - self._last_frame_ns > self.stall_ns:
                raise DeviceError(
                    f"{self.name}: no frames for {(t_read - self._last_frame_ns) / 1e9:.1f} s: the sensor "
                    "stalled or lost power: check its supply and cable"
                )
            return []
        if self._last_frame_ns is not None:
            self._last_frame_ns = t_read
        return self.samples(frames, t_read, len(chunk), self.parser.bad_checksum - bad_before)

    def samples(self, frames: TfFrames, t_read_ns: int, n_read: int, missed: int = 0) -> list[RangeSample]:
        """RangeSamples of the frames of a chunk of ``n_read`` bytes read at ``t_read_ns``
        (``missed``: frames lost in it to bad checksums)."""
        n = len(frames)
        # the newest frame left the sensor when its first byte went on the wire; after a
        # batching wait it had been waiting half a frame period on average
        byte_ns = uart_byte_ns(self.baud)
        anchor = t_read_ns - (n_read - frames.end[-1] + FRAME_LEN) * byte_ns
        if self.batched:
            anchor -= self.frame_clock.period_ns / 2
        stamps = self.frame_clock.stamps(anchor, n, missed)
        rule, temp = self.model.status, self.model.has_temperature
        out = []
        for t, d, g, c in zip(stamps, frames.distance, frames.strength, frames.temp_raw, strict=True):
            state = rule(d, g)  # only positive distances are OK, on the TFmini-S too
            out.append(
                RangeSample(
                    t, d * 0.01 if state == OK else _NAN, state, d, g, 0, temperature_c(c) if temp else _NAN
                )
            )
        return out
