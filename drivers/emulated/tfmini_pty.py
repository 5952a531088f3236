"""A TF-family lidar on a pseudo-terminal: the driver opens the slave side like any
serial port, this emulator writes 9-byte frames at their times on the master side, with
optional faults (garbage, split frames, bad checksums) and, when told, a stall or a
hang-up."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import select
import tty
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from drivers.clock import Clock, monotonic_ns, uart_byte_ns
from drivers.emulated.feed import Timeline
from slam.walk import LidarSamples, RangeStatus

TEMP_25C = (25 + 256) * 8  # raw/8 - 256 = 25 degC


def encode_frames(distance: NDArray, strength: NDArray, temp_raw: int | NDArray = TEMP_25C) -> bytes:
    """Standard 9-byte frames, one per entry, as one byte string."""
    n = len(distance)
    out = np.zeros((n, 9), dtype=np.uint8)
    out[:, 0:2] = 0x59
    for col, values in ((2, distance), (4, strength), (6, np.broadcast_to(temp_raw, (n,)))):
        v = np.asarray(values, dtype=np.int64) & 0xFFFF
        out[:, col], out[:, col + 1] = v & 0xFF, v >> 8
    out[:, 8] = out[:, :8].sum(axis=1, dtype=np.int64) & 0xFF
    return out.tobytes()


def frames_from_walk(lidar: LidarSamples) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(distance cm, strength) a TFmini Plus sends for the walk's ranges and statuses."""
    dist = np.clip(np.round(np.nan_to_num(lidar.range) * 100), 0, 65535).astype(np.int64)
    strength = np.full(len(lidar), 1000, dtype=np.int64)
    st = lidar.status
    dist[st == RangeStatus.NO_RETURN], strength[st == RangeStatus.NO_RETURN] = 0, 50
    dist[st == RangeStatus.INVALID], strength[st == RangeStatus.INVALID] = 0, 0xFFFF
    dist[st == RangeStatus.TOO_CLOSE] = 5
    return dist, strength


@dataclass(frozen=True)
class Faults:
    garbage_rate: float = 0.0  # chance of 1-12 random bytes before a frame
    split_frames: bool = False  # write frames in random pieces
    bad_checksum_rate: float = 0.0
    seed: int = 0


class TfminiPty:
    """Serves ``(t_s, distance_cm, strength)`` frames from ``start_ns`` on ``clock``, each
    sent at ``t_s`` (its first byte) as on a UART at ``baud``."""

    def __init__(
        self,
        t_s: NDArray[np.float64],
        distance: NDArray,
        strength: NDArray,
        start_ns: int | None = None,
        clock: Clock = monotonic_ns,
        faults: Faults = Faults(),
        baud: int = 115200,
    ) -> None:
        self.clock = clock
        self.start_ns = clock() if start_ns is None else start_ns
        # a pty has no wire: each frame is written when its last byte would have arrived
        self.line = Timeline(t_s, self.start_ns + round(9 * uart_byte_ns(baud)), clock)
        self.frames = encode_frames(distance, strength)
        self.faults = faults
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self._received = bytearray()
        self._corrupted: list[int] = []
        self._rng = np.random.default_rng(faults.seed)
        # The sensor runs in a process of its own, as real hardware would: sharing the
        # interpreter with the recorder would make both late.
        ctx = multiprocessing.get_context("fork")
        self._stop = ctx.Event()
        self._stalled = ctx.Event()
        self._hung_up = ctx.Event()
        self._sent = ctx.Value("q", 0)
        self._events = ctx.SimpleQueue()  # ("rx", bytes) and ("bad", frame index) from the child
        self._proc = ctx.Process(target=self._run, name="tfmini-pty", daemon=True)

    @classmethod
    def from_walk(cls, lidar: LidarSamples, **kwargs: object) -> TfminiPty:
        dist, strength = frames_from_walk(lidar)
        return cls(lidar.t, dist, strength, **kwargs)  # type: ignore[arg-type]

    def __enter__(self) -> TfminiPty:
        self._proc.start()
        os.close(self.master)  # the child's copy is the only one: its close is a hang-up
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stall(self) -> None:
        """Stop sending from now on (the port stays open). Told by the test when the
        recorder is up, not at a time: its start-up takes what the machine's load makes it."""
        self._stalled.set()

    def hang_up(self) -> None:
        """Close the master side now (the device unplugged)."""
        self._hung_up.set()

    def close(self) -> None:
        self._stop.set()
        if self._proc.is_alive():
            self._proc.join(timeout=2)
        if self._proc.is_alive():
            self._proc.kill()
        # the process's events reach the queue through its feeder thread, later than the
        # frames reach the line: only once it has ended is every one of them in
        self._drain()
        with contextlib.suppress(OSError):
            os.close(self.slave)

    def _drain(self) -> None:
        while not self._events.empty():
            kind, value = self._events.get()
            if kind == "rx":
                self._received += value
            else:
                self._corrupted.append(value)

    @property
    def sent(self) -> int:
        """Frames written so far."""
        return int(self._sent.value)

    @property
    def received(self) -> bytes:
        """What the driver sent (commands)."""
        self._drain()
        return bytes(self._received)

    @property
    def corrupted(self) -> list[int]:
        """Indices of the frames sent with a bad checksum."""
        self._drain()
        return list(self._corrupted)

    def _frame_bytes(self, i: int) -> bytes:
        frame = bytearray(self.frames[9 * i : 9 * i + 9])
        f, rng = self.faults, self._rng
        if f.bad_checksum_rate and rng.random() < f.bad_checksum_rate:
            frame[8] ^= 0x5A
            self._events.put(("bad", i))
        if f.garbage_rate and rng.random() < f.garbage_rate:
            frame[:0] = rng.integers(0, 256, int(rng.integers(1, 13)), dtype=np.uint8).tobytes()
        return bytes(frame)

    def _write(self, data: bytes) -> None:
        if not self.faults.split_frames:
            os.write(self.master, data)
            return
        cuts = np.sort(self._rng.integers(0, len(data), max(1, len(data) // 5)))
        for piece in np.split(np.frombuffer(data, dtype=np.uint8), cuts):
            if len(piece):
                os.write(self.master, piece.tobytes())

    def _run(self) -> None:
        next_i = 0
        while not self._stop.is_set():
            now = self.clock()
            if self._hung_up.is_set():
                os.close(self.master)
                return
            # wait for the next frame's time (or a command), not a fixed tick: frames go out on time
            wait = (self.line.t_ns[next_i] - now) / 1e9 if next_i < len(self.line) else 0.01
            ready, _, _ = select.select([self.master], [], [], min(max(wait, 0.0), 0.01))
            if ready:
                with contextlib.suppress(OSError):
                    self._events.put(("rx", os.read(self.master, 4096)))
            if self._stalled.is_set():
                continue
            due = self.line.index(now)
            if due >= next_i:
                data = b"".join(self._frame_bytes(i) for i in range(next_i, due + 1))
                with self._sent.get_lock():
                    self._sent.value += due + 1 - next_i
                next_i = due + 1
                try:
                    self._write(data)
                except OSError:
                    return
