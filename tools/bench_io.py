"""How fast recordings are read, against the time they span.

Writes a 2-minute walk (375 Hz IMU, 500 Hz lidar, 100 Hz magnetometer, 25 Hz pressure;
arrays made with numpy here, nothing simulated) with write_walk to a temp dir, in
sqlite3 and mcap storage, then times read_walk and `hulidar info` (a subprocess, so its
start-up counts) and prints each against the recording's duration. The baseline in the
same process is rosbags itself walking the raw messages without decoding them.

    .venv/bin/python tools/bench_io.py [--seconds 120]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from slam.bag import TYPESTORE, read_walk, write_walk
from slam.config import load_config
from slam.walk import ImuSamples, LidarSamples, MagSamples, PressureSamples, Walk, status_from_ranges

TARGET = 50.0  # times real time that reading should reach


def make_walk(seconds: float) -> Walk:
    rng = np.random.default_rng(0)
    ti = np.arange(0, seconds, 1 / 375)
    tl = np.arange(0, seconds, 1 / 500) + 0.0007
    ranges = 2.0 + np.sin(tl) + rng.normal(0, 0.02, len(tl))
    ranges[rng.random(len(tl)) < 0.01] = np.inf
    tm, tp = np.arange(0, seconds, 1 / 100), np.arange(0, seconds, 1 / 25)
    return Walk(
        imu=ImuSamples(
            ti,
            rng.normal(0, 0.1, (len(ti), 3)),
            rng.normal(0, 0.5, (len(ti), 3)) + np.array([0.0, 0.0, 9.81]),
        ),
        lidar=LidarSamples(tl, ranges, status_from_ranges(ranges)),
        mag=MagSamples(tm, rng.normal(0, 3e-5, (len(tm), 3))),
        pressure=PressureSamples(tp, 101325 + rng.normal(0, 2, len(tp))),
        t0_ns=1_700_000_000_000_000_000,
    )


def timed(fn: object, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - start)
    return best


def line(what: str, seconds: float, duration: float) -> str:
    return f"{what:<34} {seconds:6.3f} s = {duration / seconds:6.0f}x real time"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="length of the walk")
    args = parser.parse_args()
    config = load_config()
    walk = make_walk(args.seconds)
    duration = walk.duration_s
    n = len(walk.imu) + len(walk.lidar) + len(walk.mag) + len(walk.pressure)
    print(f"walk: {duration:.0f} s, {n} messages ({len(walk.imu)} IMU, {len(walk.lidar)} lidar)")
    slowest = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for storage in ("sqlite3", "mcap"):
            path = Path(tmp) / storage
            start = time.perf_counter()
            write_walk(walk, path, config, storage=storage)
            print(line(f"write {storage}", time.perf_counter() - start, duration))

            def raw(path: Path = path) -> None:
                with AnyReader([path], default_typestore=TYPESTORE) as reader:
                    for _ in reader.messages():
                        pass

            t_raw = timed(raw)
            t_read = timed(lambda path=path: read_walk(path, config))
            cmd = [sys.executable, "-m", "slam", "info", str(path)]
            t_info = timed(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True), repeat=2)
            print(line(f"  baseline: rosbags raw {storage}", t_raw, duration))
            print(
                line(f"  read {duration:.0f} s walk ({storage})", t_read, duration)
                + f"  ({t_read / t_raw:.1f}x the raw walk)"
            )
            print(line(f"  hulidar info ({storage})", t_info, duration))
            slowest = min(slowest, duration / t_read)
    verdict = "ok" if slowest >= TARGET else f"BELOW the {TARGET:.0f}x aim"
    print(f"slowest read: {slowest:.0f}x real time ({verdict})")


if __name__ == "__main__":
    main()
