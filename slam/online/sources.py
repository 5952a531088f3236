"""Where live samples come from: a recording replayed with its own timing (or faster, or
as fast as possible), or the helmet's sensors through the drivers.

Every source yields ``Sample`` tuples in arrival order (which a device may not keep in
time order; see slam.online.reorder), times in s relative to the source's ``t0_ns``.
``clock()`` says what sample time it is now, so that a latency measured against it is the
latency a wearer would see at that rate.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple, Protocol

import numpy as np

from slam.config import Config
from slam.errors import InputError
from slam.walk import Calibration, ImuSamples, LidarSamples, Walk

IMU = 0
LIDAR = 1
CHUNK = 4096


class Sample(NamedTuple):
    t: float  # s, relative to the source's t0_ns
    kind: int  # IMU or LIDAR
    # IMU: (gx, gy, gz, ax, ay, az); LIDAR: (range, status)
    data: tuple[float, ...]


class Source(Protocol):
    t0_ns: int
    calibration: Calibration
    name: str
    reorder_delay_s: float  # how late a sample may arrive and still be put in its place

    def __iter__(self) -> Iterator[Sample]: ...

    def clock(self) -> float:
        """The sample time it is now (s)."""
        ...

    def seen(self, t_end: float) -> Walk:
        """The recording as far as it was delivered (up to ``t_end``), for the outputs."""
        ...

    def close(self) -> None:
        """Stop delivering (Ctrl-C): the iteration ends after the current sample."""
        ...


def interleave(walk: Walk) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All IMU and lidar samples of ``walk`` merged by time (IMU first at equal times):
    times, kinds and (N, 6) payload rows."""
    n_imu, n_lid = len(walk.imu), len(walk.lidar)
    t = np.concatenate([walk.imu.t, walk.lidar.t])
    kind = np.concatenate([np.full(n_imu, IMU, np.int8), np.full(n_lid, LIDAR, np.int8)])
    data = np.zeros((n_imu + n_lid, 6))
    data[:n_imu, :3] = walk.imu.gyro
    data[:n_imu, 3:] = walk.imu.accel
    data[n_imu:, 0] = walk.lidar.range
    data[n_imu:, 1] = walk.lidar.status
    order = np.lexsort((kind, t))
    return t[order], kind[order], data[order]


class ReplaySource:
    """A walk replayed at ``rate`` times its own speed (``None``: as fast as possible).

    ``sample_clock``: ``clock()`` is the newest sample's time, so that a latency measured
    against it counts the samples a result waited for and not the processing: the same
    on any machine under any load (for tests; the CLI's figures count the processing)."""

    reorder_delay_s = 0.02  # delivered in time order

    def __init__(self, walk: Walk, rate: float | None = 1.0, sample_clock: bool = False) -> None:
        if rate is not None and rate <= 0:
            raise InputError(f"--rate must be positive or 'max', got {rate}")
        self.walk = walk
        self.rate = rate
        self.sample_clock = sample_clock
        self._closed = False
        self.t0_ns = walk.t0_ns
        self.calibration = walk.calibration
        self.name = walk.source
        self._t, self._kind, self._data = interleave(walk)
        self._latest = float(self._t[0]) if len(self._t) else 0.0
        self._wall0 = time.perf_counter()

    def clock(self) -> float:
        if self.sample_clock:
            return self._latest
        if self.rate is None:  # as if the processing kept pace: the newest sample's time plus the work since
            return self._latest + (time.perf_counter() - self._wall_latest)
        return float(self._t[0]) + (time.perf_counter() - self._wall0) * self.rate

    def close(self) -> None:
        self._closed = True

    def seen(self, t_end: float) -> Walk:
        w = self.walk
        imu, lidar = w.imu.t <= t_end, w.lidar.t <= t_end
        return replace(
            w,
            imu=ImuSamples(w.imu.t[imu], w.imu.gyro[imu], w.imu.accel[imu]),
            lidar=LidarSamples(w.lidar.t[lidar], w.lidar.range[lidar], w.lidar.status[lidar]),
        )

    def __iter__(self) -> Iterator[Sample]:
        if not len(self._t):
            return
        self._wall0 = time.perf_counter()
        first = float(self._t[0])
        # As Python numbers a chunk at a time: a whole walk's rows as lists cost ~200 B a sample.
        for c0 in range(0, len(self._t), CHUNK):
            c1 = c0 + CHUNK
            rows = self._data[c0:c1].tolist()
            for t, kind, row in zip(self._t[c0:c1].tolist(), self._kind[c0:c1].tolist(), rows, strict=True):
                if self._closed:
                    return
                if self.rate is not None:  # the samples already due go out at once; sleep when ahead
                    ahead = (t - first) / self.rate - (time.perf_counter() - self._wall0)
                    if ahead > 1e-3:
                        time.sleep(ahead)
                self._latest, self._wall_latest = t, time.perf_counter()
                yield Sample(t, kind, tuple(row) if kind == IMU else (row[0], row[1]))


def parse_source(spec: str, config: Config, rate: float | None, spool_dir: Path | None = None) -> Source:
    """``bag:PATH`` (any recording slam.io reads) or ``device:CONFIG`` (what it delivers
    kept in ``spool_dir``)."""
    kind, _, target = spec.partition(":")
    if not target:
        raise InputError(f"--source {spec!r}: expected bag:PATH or device:CONFIG")
    if kind == "bag":
        from slam.io import load_walk

        return ReplaySource(load_walk(target, config), rate)
    if kind == "device":
        from slam.online.device import DeviceSource

        return DeviceSource(Path(target), spool_dir=spool_dir)
    raise InputError(f"--source {spec!r}: unknown kind {kind!r} (bag or device)")
