"""Benewake TF-family lidars on a UART (TFmini Plus, TFmini-S, TF-Luna, TF02-Pro, TFmini):
the 9-byte frame parser, the per-model validity rules and the configuration commands
(SENSORS.md section 2)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import serial
from numpy.typing import NDArray

from drivers.clock import Clock, monotonic_ns, serial_frame_stamps, uart_byte_ns
from drivers.errors import DeviceError
from drivers.samples import RangeSample
from slam.walk import RangeStatus

HEADER = 0x59
FRAME_LEN = 9
BAUD = 115200

U16 = NDArray[np.uint16]


@dataclass(frozen=True)
class TfFrames:
    """Frames completed by one chunk of bytes, as arrays (one entry a frame)."""

    distance: U16  # Dist_L | Dist_H << 8, as sent
    strength: U16
    temp_raw: U16
    end: NDArray[np.int64]  # byte offset in the chunk just past the frame's last byte

    def __len__(self) -> int:
        return len(self.end)


_EMPTY = TfFrames(*(np.zeros(0, dtype=np.uint16) for _ in range(3)), end=np.zeros(0, dtype=np.int64))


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
        a = np.frombuffer(buf, dtype=np.uint8)
        n = len(a)
        if n < FRAME_LEN:
            self._tail = buf
            return _EMPTY
        last = n - FRAME_LEN  # the last start whose frame is complete
        head = np.flatnonzero((a[: last + 1] == HEADER) & (a[1 : last + 2] == HEADER))
        csum = np.concatenate(([0], np.cumsum(a, dtype=np.int64)))
        good = ((csum[head + 8] - csum[head]) & 0xFF) == a[head + 8]
        starts: list[int] = []
        resume = 0
        for p in head[good].tolist():
            if p >= resume:
                starts.append(p)
                resume = p + FRAME_LEN
        taken = np.array(starts, dtype=np.int64)

        bad = head[~good]
        if len(bad) and len(taken):
            k = np.searchsorted(taken, bad, side="right") - 1
            inside = (k >= 0) & (bad < taken[np.maximum(k, 0)] + FRAME_LEN)
            self.bad_checksum += int(np.count_nonzero(~inside))
        else:
            self.bad_checksum += len(bad)
        keep_from = max(resume, last + 1)
        self._tail = buf[keep_from:]
        self.frames += len(taken)
        self.skipped_bytes += keep_from - FRAME_LEN * len(taken)
        if not len(taken):
            return _EMPTY
        word = a.astype(np.uint16)
        return TfFrames(
            distance=word[taken + 2] | (word[taken + 3] << 8),
            strength=word[taken + 4] | (word[taken + 5] << 8),
            temp_raw=word[taken + 6] | (word[taken + 7] << 8),
            end=taken + FRAME_LEN - base,
        )


# ---------------------------------------------------------------------------- models

StatusRule = Callable[[U16, U16], NDArray[np.uint8]]


def _status(
    ok_min_cm: int, weak: NDArray[np.bool_], invalid: NDArray[np.bool_], dist: NDArray
) -> NDArray[np.uint8]:
    out = np.full(dist.shape, RangeStatus.OK, dtype=np.uint8)
    out[dist < ok_min_cm] = RangeStatus.TOO_CLOSE
    out[weak] = RangeStatus.NO_RETURN
    out[invalid] = RangeStatus.INVALID
    return out


def _plus(dist: U16, strength: U16) -> NDArray[np.uint8]:
    # Dist = 0 when Strength < 100 (weak) or = 65535 (overexposed) [S12 Plus manual 5.4]
    return _status(10, (strength < 100) | (dist == 0), strength == 0xFFFF, dist)


def _mini_s(dist: U16, strength: U16) -> NDArray[np.uint8]:
    # Dist as int16: -1 weak (Strength <= 100), -2 saturation, -4 ambient saturation [S12 Table 8]
    signed = dist.astype(np.int16)
    return _status(10, (signed == -1) | (signed == 0), signed < -1, signed)


def _luna(dist: U16, amp: U16) -> NDArray[np.uint8]:
    # Amp < 100 unreliable (Dist -> dummy_dist, 0); 0xFFFF or > 32768 overexposure [S13 6.4, 6.8]
    return _status(20, (amp < 100) | (dist == 0), amp > 32768, dist)


def _tf02_pro(dist: U16, strength: U16) -> NDArray[np.uint8]:
    # Strength < 60 -> Dist 4500, and 4500 beyond 45 m [S17]
    return _status(10, (strength < 60) | (dist >= 4500) | (dist == 0), np.zeros(dist.shape, bool), dist)


def _mini(dist: U16, strength: U16) -> NDArray[np.uint8]:
    # no flag byte: only the 0.3-12 m range is known [S15][S16]
    return _status(30, (dist == 0) | (dist > 1200), np.zeros(dist.shape, bool), dist)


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


def temperature_c(temp_raw: U16) -> NDArray[np.float64]:
    """Chip temperature of the Plus, S, Luna and TF02-Pro: raw/8 - 256 (degrees C)."""
    return temp_raw.astype(np.float64) / 8.0 - 256.0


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
        self.period_ns = int(1e9 / self.model.default_rate_hz)
        self._last_frame_ns: int | None = None  # None until reading starts: probe() judges silence
        self._last_stamp_ns = 0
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
            self.period_ns = int(1e9 / rate_hz)
        if self.model.name != "TFmini":
            self._send(output_command(True))

    def probe(self, timeout_s: float = 1.5) -> None:
        """Wait for the first good frames; a port without them is an error saying why."""
        deadline = self.clock() + int(timeout_s * 1e9)
        got = 0
        while self.clock() < deadline:
            got += len(self.read())
            if got >= 2:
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
        self._last_frame_ns = self.clock()

    def read(self) -> list[RangeSample]:
        """The frames that arrived since the last call (waits up to the port timeout)."""
        try:
            chunk = self.port.read(max(self.port.in_waiting, FRAME_LEN))
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(
                f"{self.name}: the port failed ({exc}): the device was unplugged or lost power"
            ) from None
        t_read = self.clock()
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
        return self.samples(frames, t_read, len(chunk))

    def samples(self, frames: TfFrames, t_read_ns: int, n_read: int) -> list[RangeSample]:
        stamps = serial_frame_stamps(t_read_ns, frames.end, n_read, self.baud, FRAME_LEN, self.period_ns)
        # dating back by the period must not overtake the frames of the previous read
        wire_ns = round(FRAME_LEN * uart_byte_ns(self.baud))
        stamps = np.maximum(stamps, self._last_stamp_ns + wire_ns * np.arange(1, len(stamps) + 1))
        self._last_stamp_ns = int(stamps[-1])
        status = self.model.status(frames.distance, frames.strength)
        metres = frames.distance.astype(np.int16 if self.model.name == "TFmini-S" else np.int32) * 0.01
        temp = temperature_c(frames.temp_raw) if self.model.has_temperature else np.full(len(frames), np.nan)
        return [
            RangeSample(t, r if s == RangeStatus.OK else float("nan"), RangeStatus(s), d, g, 0, c)
            for t, r, s, d, g, c in zip(
                stamps.tolist(),
                metres.tolist(),
                status.tolist(),
                frames.distance.tolist(),
                frames.strength.tolist(),
                temp.tolist(),
                strict=True,
            )
        ]
