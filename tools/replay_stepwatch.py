"""The step watch alone, fed again what a live session fed it: a change to the watch
(slam/online/stepwatch.py, slam/online/floor_edge.py) measured in seconds on the same
estimate, instead of minutes of replays through the smoother.

    .venv/bin/python tools/replay_stepwatch.py record --work DIR [--scenarios ...] [--seeds 1-3] [--own-seed]
    .venv/bin/python tools/replay_stepwatch.py replay --work DIR [--scenarios ...] [--seeds 1-3] [--own-seed]

record: each walk (simulated into DIR/<scenario>_<seed>, as tools/sweep_online_steps.py
keeps them, and reused) replayed through the live session as fast as possible, and every
call it made to its step watch saved to DIR/<scenario>_<seed>/stepwatch.pkl: the
samples, the final keyframes, and each check with the window's poses, the bias and how
far the session's clock ran ahead of the newest sample (the estimator's processing).
Record again after the estimator changes. replay: a new watch fed those calls, scored
as tools/sweep_online_steps.py scores the live session (the same table); its clock is
the newest sample's time, plus the recorded lead, plus the watch's own time.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gtsam
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_online import _alert_latencies
from sweep_online_steps import SCENARIOS, _line, kept_simulation, runs

from slam.config import load_config
from slam.evaluate import load_truth, step_errors
from slam.io import load_walk
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.online.stepwatch import StepWatch

RECORDING = "stepwatch.pkl"


class _Recording:
    """Stands in for the session's watch: passes every call on and keeps it."""

    def __init__(self, watch: StepWatch, clock: Any) -> None:
        self.watch, self.clock = watch, clock
        self.calls: list[tuple[Any, ...]] = []
        self.newest = 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.watch, name)

    def add_imu(self, t: float, data: tuple[float, ...]) -> None:
        self.calls.append(("imu", t, tuple(data)))
        self.newest = t
        self.watch.add_imu(t, data)

    def add_lidar(self, t: float, data: tuple[float, ...]) -> None:
        self.calls.append(("lidar", t, tuple(data)))
        self.newest = t
        self.watch.add_lidar(t, data)

    def add_pose(self, t: float, quaternion: np.ndarray, position: np.ndarray) -> None:
        self.calls.append(("pose", t, np.array(quaternion), np.array(position)))
        self.watch.add_pose(t, quaternion, position)

    def check(self, poses: list, bias: gtsam.imuBias.ConstantBias | None = None) -> list:
        kept = None if bias is None else (np.array(bias.accelerometer()), np.array(bias.gyroscope()))
        lead = self.clock() - self.newest
        window = [(t, np.array(q), np.array(p)) for t, q, p in poses]
        self.calls.append(("check", window, kept, lead, self.newest))
        return self.watch.check(poses, bias)


def record(simdir: Path) -> None:
    config = load_config()
    walk = load_walk(simdir / "walk", config)
    session = LiveSession(ReplaySource(walk, None), config)
    recording = _Recording(session.watch, session.source.clock)
    session.watch = recording  # type: ignore[assignment]
    session.run()
    with open(simdir / RECORDING, "wb") as f:
        pickle.dump({"t0_ns": walk.t0_ns, "calls": recording.calls}, f)


def replay(simdir: Path) -> tuple[StepWatch, int, float]:
    """The watch fed the recorded calls; the walk's time origin and the mean cost of a
    check (s)."""
    config = load_config()
    with open(simdir / RECORDING, "rb") as f:
        rec = pickle.load(f)
    now = {"base": 0.0, "wall": 0.0}
    watch = StepWatch(
        config,
        load_walk(simdir / "walk", config).calibration,
        lambda: now["base"] + time.perf_counter() - now["wall"],
    )
    cost = []
    for call in rec["calls"]:
        if call[0] == "imu":
            watch.add_imu(call[1], call[2])
        elif call[0] == "lidar":
            watch.add_lidar(call[1], call[2])
        elif call[0] == "pose":
            watch.add_pose(call[1], call[2], call[3])
        else:
            _, poses, kept, lead, newest = call
            bias = None if kept is None else gtsam.imuBias.ConstantBias(kept[0], kept[1])
            now["base"], now["wall"] = newest + lead, time.perf_counter()
            watch.check(poses, bias)
            cost.append(time.perf_counter() - now["wall"])
    return watch, rec["t0_ns"], float(np.mean(cost)) if cost else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["record", "replay"])
    parser.add_argument("--work", required=True, help="where the simulated walks and recordings are kept")
    parser.add_argument("--scenarios", default=SCENARIOS)
    parser.add_argument("--seeds", default="1-3", help="e.g. 1-3 or 2,5")
    parser.add_argument("--own-seed", action="store_true", help="each scenario's own seed too")
    args = parser.parse_args()
    latencies: list[float] = []
    for scenario, seed in runs(args.scenarios, args.seeds, args.own_seed):
        if args.what == "replay" and not (Path(args.work) / f"{scenario}_{seed}" / RECORDING).exists():
            # nothing to replay: not simulated either (minutes)
            print(f"{scenario:16s} {seed:4d}  not recorded: run record --work {args.work} first", flush=True)
            continue
        simdir = kept_simulation(Path(args.work), scenario, seed)
        if args.what == "record":
            record(simdir)
            print(f"{simdir / RECORDING}", flush=True)
            continue
        watch, t0_ns, cost = replay(simdir)
        truth = load_truth(simdir, t0_ns)
        figures = step_errors([w.step for w in watch.warnings], truth.steps or [], truth.trajectory)
        latency = _alert_latencies(SimpleNamespace(watch=watch), truth.steps or [])  # type: ignore[arg-type]
        latencies += latency
        row = {"scenario": scenario, "seed": seed, "steps": figures, "latency": latency}
        print(f"{_line(row)}  {cost * 1e3:.2f} ms per check", flush=True)
    if latencies:
        p50, p95 = np.percentile(latencies, [50, 95])
        print(f"warning latency over every run: p50 {p50:.2f} s, p95 {p95:.2f} s (n={len(latencies)})")


if __name__ == "__main__":
    main()
