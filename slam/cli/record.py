"""`hulidar record`: the config's devices into a ROS 2 bag, flushed as it goes.

One thread a device reads samples into a queue; the main thread writes them to the bag,
commits every half second and shows the live rates and losses. Ctrl-C (or SIGTERM)
ends the recording with a clean close; a device that fails or a disk that fills ends it
with an error, keeping what was recorded; a power cut loses at most the last half second.
"""

from __future__ import annotations

import contextlib
import gc
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

import click

from drivers.devices import Factories, Source, open_sources, pump
from drivers.errors import DeviceError
from drivers.samples import ImuSample, MagSample, PressureSample, RangeSample, Sample
from slam.bag_stream import BagWriteError, StreamingBagWriter
from slam.config import Config, load_config
from slam.errors import HulidarError
from slam.mounting import calibration_from_config
from slam.walk import RangeStatus

FLUSH_S = 0.5
STATUS_S = 1.0
_REP117 = {
    RangeStatus.NO_RETURN: float("inf"),
    RangeStatus.TOO_CLOSE: float("-inf"),
    RangeStatus.INVALID: float("nan"),
}


@dataclass
class Recording:
    """What a recording wrote, for the summary line and the tests."""

    path: Path
    counts: dict[str, int]
    seconds: float
    drops: dict[str, int]
    offset_ns: int  # bag stamp = host monotonic stamp + offset_ns
    reason: str = "stopped"
    status_lines: list[str] = field(default_factory=list)


def _streams(sources: list[Source], config: Config) -> tuple[str, ...]:
    kinds = {s.kind for s in sources}
    out: list[str] = []
    if "imu" in kinds:
        out.append("imu")
    if "lidar" in kinds:
        out.append("lidar")
    if "imu" in kinds and config.devices.imu is not None and config.devices.imu.magnetometer:
        out.append("mag")
    if "barometer" in kinds:
        out.append("pressure")
    return tuple(out)


class _Writer:
    """Driver samples into bag messages: host stamps mapped to wall time, the IMU's
    still-period calibration subtracted, ranges REP-117 encoded."""

    def __init__(self, bag: StreamingBagWriter, config: Config, offset_ns: int) -> None:
        self.bag = bag
        self.offset_ns = offset_ns
        cal = config.imu_calibration
        self.gyro_bias, self.accel_offset = cal.gyro_bias, cal.accel_offset

    def write(self, s: Sample) -> None:
        t = s.t_ns + self.offset_ns
        if isinstance(s, ImuSample):
            b, o = self.gyro_bias, self.accel_offset
            g, a = s.gyro, s.accel
            self.bag.imu(t, (g[0] - b[0], g[1] - b[1], g[2] - b[2]), (a[0] - o[0], a[1] - o[1], a[2] - o[2]))
        elif isinstance(s, RangeSample):
            self.bag.range(t, s.range_m if s.status == RangeStatus.OK else _REP117[s.status])
        elif isinstance(s, MagSample):
            self.bag.mag(t, s.field)
        elif isinstance(s, PressureSample):
            self.bag.pressure(t, s.pascal)


# the sensor profile (configs/sensors/) each driver's datasheet figures are in
_PROFILES = {
    "tfmini_plus": ("lidar_profile", "tfmini_plus"),
    "lidarlite_v3": ("lidar_profile", "lidarlite_v3"),
    "lidarlite_v3hp": ("lidar_profile", "lidarlite_v3"),
    "icm20948": ("imu_profile", "icm20948"),
    "mpu9255": ("imu_profile", "mpu9255"),
}


def profile_warnings(config: Config) -> list[str]:
    """Devices whose config profile is another sensor's: the bag's range limits and the
    IMU's ranges and rate come from the profiles, so a mismatch is worth a word."""
    out = []
    for kind, spec in (("lidar", config.devices.lidar), ("imu", config.devices.imu)):
        if spec is None or spec.driver not in _PROFILES:
            continue
        key, name = _PROFILES[spec.driver]
        want = getattr(load_config(overrides={key: name}), key).name
        have = getattr(config, key).name
        if have != want:
            out.append(
                f"devices.{kind} is a {spec.driver} but {key} is {have!r}: ranges and rates come from "
                f"the profile; set `{key}: {name}` unless that is meant"
            )
    return out


def status_line(elapsed: float, rates: dict[str, float], drops: dict[str, int], size_mb: float) -> str:
    parts = [f"{k} {v:6.1f} Hz" for k, v in rates.items()]
    lost = ", ".join(f"{k} {v}" for k, v in drops.items() if v) or "none"
    return f"{elapsed:7.1f} s  " + "  ".join(parts) + f"  | dropped: {lost}  | {size_mb:.1f} MB"


def record(
    config: Config,
    out: str | Path,
    seconds: float | None = None,
    make: Factories | None = None,
    on_status: Callable[[str], None] | None = None,
    stop: threading.Event | None = None,
    flush_s: float = FLUSH_S,
) -> Recording:
    """Record until ``seconds`` have passed, ``stop`` is set, or Ctrl-C."""
    out = Path(out)
    if out.exists():
        raise HulidarError(f"{out} exists already: choose a new --out (a recording never overwrites one)")
    make = make or Factories()
    # Device threads wake every few ms (FIFO reads, serial batches, LIDAR-Lite busy polls):
    # let them have the interpreter within 0.5 ms, not the default 5 ms.
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    # A collection of the whole heap holds every thread: one of 190 ms (in a test process,
    # under load) outlasted the IMU's FIFO (112 ms at 375 Hz). The objects that exist before
    # the recording are left out of the collections while it runs.
    gc.freeze()
    try:
        return _record(config, out, seconds, make, on_status, stop or threading.Event(), flush_s)
    finally:
        gc.unfreeze()
        sys.setswitchinterval(switch)


def _record(
    config: Config,
    out: Path,
    seconds: float | None,
    make: Factories,
    on_status: Callable[[str], None] | None,
    stop: threading.Event,
    flush_s: float,
) -> Recording:
    sources = open_sources(config, make)  # fails before the bag exists
    offset_ns = time.time_ns() - make.clock()
    streams = _streams(sources, config)
    try:
        bag = StreamingBagWriter(
            out,
            config.topics,
            calibration_from_config(config),
            streams,
            custom_data={"hulidar.devices": ", ".join(s.name for s in sources)},
        )
    except BagWriteError:
        for s in sources:
            s.close()
        raise
    writer = _Writer(bag, config, offset_ns)
    samples: queue.Queue = queue.Queue()
    threads = [threading.Thread(target=pump, args=(s, samples, stop), daemon=True) for s in sources]
    for th in threads:
        th.start()
    started = time.monotonic()
    next_flush, next_status = started + flush_s, started + STATUS_S
    last_counts = dict(bag.counts)
    result = Recording(out, bag.counts, 0.0, {}, offset_ns)
    failure: HulidarError | None = None
    try:
        while not stop.is_set():
            now = time.monotonic()
            if seconds is not None and now - started >= seconds:
                result.reason = "time"
                break
            try:
                got = samples.get(timeout=0.05)
            except queue.Empty:
                got = []
            if isinstance(got, DeviceError):
                failure = got
                break
            for sample in got:
                writer.write(sample)
            if now >= next_flush:
                bag.flush()
                next_flush = now + flush_s
            if now >= next_status:
                dt = now - next_status + STATUS_S
                rates = {k: (bag.counts[k] - last_counts[k]) / dt for k in bag.counts}
                last_counts = dict(bag.counts)
                next_status = now + STATUS_S
                line = status_line(now - started, rates, {s.name: s.drops for s in sources}, _size_mb(out))
                result.status_lines.append(line)
                if on_status:
                    on_status(line)
    except KeyboardInterrupt:
        result.reason = "interrupted"
    except BagWriteError as exc:
        failure = exc
    finally:
        stop.set()
        for th in threads:
            th.join(timeout=1.0)
        for s in sources:
            s.close()
    # what the threads had read when they stopped still goes in
    while not isinstance(failure, BagWriteError):
        try:
            got = samples.get_nowait()
        except queue.Empty:
            break
        if isinstance(got, list):
            for sample in got:
                writer.write(sample)
    result.seconds = (bag.last_ns - bag.first_ns) / 1e9 if bag.first_ns is not None else 0.0
    result.drops = {s.name: s.drops for s in sources}
    if isinstance(failure, BagWriteError):
        bag.abort()
        raise failure
    bag.close()
    if failure is not None:
        raise DeviceError(f"{failure} (the recording stopped; {result.seconds:.1f} s kept in {out})")
    return result


def _size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.glob("*") if f.is_file()) / 1e6


@contextlib.contextmanager
def _signals_stop(stop: threading.Event) -> Iterator[list[int]]:
    """SIGINT and SIGTERM set ``stop`` (the list yielded names the one caught): the
    recording loop then ends between two samples. A KeyboardInterrupt raised wherever the
    signal lands could cut a bag write in two (a message in the database but not in
    metadata.yaml's counts). A second signal meets the handler from before (Ctrl-C raises,
    SIGTERM ends the process), for a close that hangs."""
    caught: list[int] = []
    wanted = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in wanted}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        caught.append(signum)
        stop.set()
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    for sig in wanted:
        signal.signal(sig, on_signal)
    try:
        yield caught
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@click.command(name="record")
@click.option(
    "--config", "config_path", type=click.Path(dir_okay=False), required=True, help="with a devices: section"
)
@click.option("--out", type=click.Path(file_okay=False), required=True, help="the bag directory to create")
@click.option("--seconds", type=float, default=None, help="stop after this long (default: Ctrl-C)")
@click.pass_context
def command(ctx: click.Context, config_path: str, out: str, seconds: float | None) -> None:
    """Record the devices named in the config into a ROS 2 bag (Ctrl-C ends it)."""
    config = load_config(config_path)
    for warning in profile_warnings(config):
        click.echo(f"warning: {warning}", err=True)
    tty = sys.stderr.isatty()

    def show(line: str) -> None:
        click.echo(("\r" + line) if tty else line, err=True, nl=not tty)

    make = ctx.obj.get("factories") if isinstance(ctx.obj, dict) else None
    stop = threading.Event()
    with _signals_stop(stop) as caught:
        rec = record(config, out, seconds, make, show, stop)
    if tty:
        click.echo("", err=True)
    counts = ", ".join(f"{k} {v}" for k, v in rec.counts.items())
    reason = "interrupted" if caught else rec.reason
    click.echo(f"{rec.path}: {rec.seconds:.1f} s recorded ({counts}); {reason}")
