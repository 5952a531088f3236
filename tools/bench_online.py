"""Benchmark of the online mode: bundled walks replayed as fast as possible on one core.

    .venv/bin/python tools/bench_online.py [--scenario sweep_u ...] [--work DIR] [--plot PNG]

Each scenario is simulated (`hulidar simulate`, unless DIR/<name> exists already), then
replayed through `slam.online.session.LiveSession` at --rate max, pinned to CPU 0. Printed
per walk: the realtime factor, the update times (mean, p50, p95, max), the step-warning
latency against the true steps (from the sample time the beam crosses the true edge),
the map error against the plan, and the ratio of the whole online loop to an IMU-only
replay of the same walk in the same process (the cost of the lidar, planes and steps).
The PNG shows every update's time over each session. Targets (issue 6): x2 real time and
p95 < 50 ms (goals x10, 5 ms); step warning p95 <= 0.3 s.

    .venv/bin/python tools/bench_online.py --scenario sweep_u --profile DIR

profiles the replay (cProfile around ``LiveSession.run``, the IMU-only baseline left out)
and prints its top entries by own time and by cumulative time, per keyframe (the figures
printed for that walk then carry the profiler's overhead).

    .venv/bin/python tools/bench_online.py --long MINUTES

replays a long standing sweep (tools/scenarios/sweep_u_long.yaml, stretched to MINUTES)
and prints minute by minute the resident memory, the CPU time per keyframe (blind to the
other processes on the core, unlike the update times, also printed), the landmarks and
plane tracks, and the map and yaw error of that minute (flat memory and flat update time
are the claim; the map itself is spooled to disk, slam.online.spool).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from slam.config import load_config
from slam.evaluate import evaluate_result, load_truth, map_errors
from slam.io import load_walk
from slam.online.latency import LatencySummary
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.walk import LidarSamples

ROOT = Path(__file__).resolve().parent.parent
HULIDAR = str(Path(sys.executable).with_name("hulidar"))
DEFAULT_SCENARIOS = ("sweep_u", "sweep_office", "walk_steps")
MATCH_S = 1.0


def _simulate(scenario: str, out: Path) -> Path:
    if not (out / "walk").exists():
        subprocess.run([HULIDAR, "simulate", scenario, "--out", str(out)], check=True, capture_output=True)
    return out


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _alert_latencies(session: LiveSession, truth_steps: list) -> list[float]:
    """For each warning that matches a true step (same direction, its edge crossed
    within ``MATCH_S`` of the true crossing), the time from the beam crossing the true
    edge to the warning (on the session's clock)."""
    out = []
    for w in session.watch.warnings:
        issued = w.step.t + w.latency_s
        near = [s for s in truth_steps if s.direction == w.step.direction and abs(s.t - w.step.t) < MATCH_S]
        if near:
            out.append(issued - min(near, key=lambda s: abs(s.t - w.step.t)).t)
    return out


def bench_walk(name: str, simdir: Path, profile: Path | None = None) -> dict:
    config = load_config()
    walk = load_walk(simdir / "walk", config)
    truth = load_truth(simdir, walk.t0_ns)

    session = LiveSession(ReplaySource(walk, None), config)
    updates: list[float] = []
    session.estimator.on_update = updates.append
    if profile is None:
        session.run()
    else:
        profiler = cProfile.Profile()
        profiler.runcall(session.run)
        profiler.dump_stats(profile)
        _print_profile(profile, session.estimator.updates.n)
    result = session.result()
    online = session.online_report()

    no_lidar = replace(walk, lidar=LidarSamples(np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.uint8)))
    baseline = LiveSession(ReplaySource(no_lidar, None), config)
    baseline.run()

    figures, _ = evaluate_result(result, truth, walk)
    alerts = _alert_latencies(session, truth.steps or [])
    steps = figures.get("steps", {})
    return {
        "name": name,
        "duration_s": walk.duration_s,
        "online": online,
        "imu_only_loop_s": baseline.loop_s,
        "map_mean_cm": figures["map"]["all"]["mean_cm"],
        "yaw_mean_deg": figures.get("trajectory", {}).get("yaw_mean_deg", float("nan")),
        "true_alert_latency_s": alerts,
        "steps": steps,
        "update_s": np.array(updates),
    }


def _print_profile(path: Path, keyframes: int, top: int = 20) -> None:
    stats = pstats.Stats(str(path)).stats  # type: ignore[attr-defined]
    rows = [(f"{Path(fn).name}:{line}({fun})", v[1], v[2], v[3]) for (fn, line, fun), v in stats.items()]
    for label, column in (("own", 2), ("cumulative", 3)):
        print(f"profile ({keyframes} keyframes), top {top} by {label} time: ms per keyframe, calls")
        for where, calls, own, cum in sorted(rows, key=lambda r: -r[column])[:top]:
            print(f"  {(own, cum)[column - 2] * 1e3 / keyframes:7.3f}  {calls:8d}  {where}")


def _print(r: dict) -> None:
    o, u = r["online"], r["online"]["update_ms"]
    alerts = np.array(r["true_alert_latency_s"])
    p95 = f"{np.percentile(alerts, 95):.2f} s (n={len(alerts)})" if len(alerts) else "n/a (no step warned)"
    print(
        f"{r['name']:14s} {r['duration_s']:6.1f} s  x{o['realtime_factor']:5.1f} real time  "
        f"update mean {u['mean']:5.2f} p50 {u['p50']:5.2f} p95 {u['p95']:5.2f} max {u['max']:6.1f} ms  "
        f"loop / IMU-only x{o['loop_s'] / max(r['imu_only_loop_s'], 1e-9):4.1f}  "
        f"map {r['map_mean_cm']:5.2f} cm  yaw {r['yaw_mean_deg']:.3f} deg  recoveries {o['recoveries']}"
    )
    s = r["steps"]
    if s:
        print(
            f"{'':14s} steps: {s.get('detected', '?')} warned of {s.get('true', '?')} true, "
            f"precision {s.get('precision', float('nan')):.2f} recall {s.get('recall', float('nan')):.2f}; "
            f"warning p95 after the beam crossed the edge: {p95}"
        )


def _plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(9, 2.2 * len(results)), squeeze=False)
    for ax, r in zip(axes[:, 0], results, strict=True):
        u = r["update_s"] * 1e3
        ax.plot(np.arange(len(u)), u, lw=0.5)
        ax.axhline(np.percentile(u, 95), color="r", lw=0.8, label=f"p95 {np.percentile(u, 95):.1f} ms")
        ax.set_ylabel("update ms")
        ax.set_title(
            f"{r['name']}: {r['duration_s']:.0f} s at x{r['online']['realtime_factor']:.1f}", fontsize=9
        )
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("keyframe")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _per_minute_accuracy(session: LiveSession, truth_dir: Path, walk) -> dict[int, tuple[float, float]]:  # type: ignore[no-untyped-def]
    """Per minute of the walk: the map error (cm, points of that minute against the plan)
    and the yaw error (deg, mean over that minute's keyframes)."""
    truth = load_truth(truth_dir, walk.t0_ns)
    result = session.result()
    _, dist = map_errors(result.points, result.labels, truth)
    traj = result.trajectory
    rot, _ = truth.trajectory.at(traj.t)
    yaw_err = np.abs(np.degrees(np.angle(np.exp(1j * (traj.yaw() - np.arctan2(rot[:, 1, 0], rot[:, 0, 0]))))))
    out = {}
    for m in range(int(walk.duration_s // 60) + 1):
        pts = (result.point_t >= 60 * m) & (result.point_t < 60 * (m + 1))
        kfs = (traj.t >= 60 * m) & (traj.t < 60 * (m + 1))
        if pts.any() and kfs.any():
            out[m] = (float(dist[pts].mean() * 100), float(yaw_err[kfs].mean()))
    return out


def long_run(minutes: float, work: Path) -> None:
    spec = yaml.safe_load((ROOT / "tools" / "scenarios" / "sweep_u_long.yaml").read_text())
    spec["motion"]["phases"][0]["duration_s"] = minutes * 60.0
    scenario = work / f"sweep_u_{minutes:g}min.yaml"
    scenario.write_text(yaml.safe_dump(spec))
    simdir = _simulate(str(scenario), work / scenario.stem)
    config = load_config()
    walk = load_walk(simdir / "walk", config)
    session = LiveSession(ReplaySource(walk, None), config)
    rows: list[tuple[float, float, int, float, int, int, LatencySummary]] = []
    state = {"next": 60.0}
    # the minute's update times in a summary of their own: a list of them would grow
    minute = [LatencySummary()]
    session.estimator.on_update = lambda wall_s: minute[0].add(wall_s)

    def status(st) -> None:  # type: ignore[no-untyped-def]
        if st.t >= state["next"]:
            state["next"] += 60.0
            est = session.estimator
            landmarks, tracks = sum(tr.active for tr in est.planes.tracks), len(est.planes.tracks)
            rows.append((st.t, _rss_mb(), est.updates.n, time.process_time(), landmarks, tracks, minute[0]))
            minute[0] = LatencySummary()

    session.status = status
    session.status_every_s = 0.2
    start_rss, start_cpu = _rss_mb(), time.process_time()
    session.run()
    rate = session.online_report()["realtime_factor"]
    accuracy = _per_minute_accuracy(session, simdir, walk)
    print(
        f"long sweep: {walk.duration_s / 60:.1f} min at x{rate:.1f}; RSS before the replay {start_rss:.0f} MB"
    )
    # CPU per keyframe (the whole loop's process time over the minute's keyframes) does
    # not see the other processes that share the core; the update times (wall) do.
    print(" minute  RSS MB  CPU ms/keyframe  update mean  p95 ms  landmarks  tracks  map cm  yaw deg")
    last, last_cpu = 0, start_cpu
    for t, rss, n, cpu, landmarks, tracks, seg in rows:
        cpu_ms = (cpu - last_cpu) * 1e3 / max(n - last, 1)
        last, last_cpu = n, cpu
        map_cm, yaw_deg = accuracy.get(int(t // 60) - 1, (float("nan"), float("nan")))
        if seg.n:
            ms = seg.stats()
            print(
                f" {t / 60:6.1f}  {rss:6.0f}  {cpu_ms:15.2f}  {ms['mean'] * 1e3:11.2f}  "
                f"{ms['p95'] * 1e3:6.2f}  {landmarks:9d}  {tracks:6d}  {map_cm:6.2f}  {yaw_deg:7.2f}"
            )
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    tracks = session.estimator.planes.tracks
    print(f"planes: {session.online_report()['planes']}, active at the end {sum(tr.active for tr in tracks)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", action="append", help="bundled scenario name (repeatable)")
    ap.add_argument("--work", type=Path, default=None, help="where simulated walks are kept")
    ap.add_argument("--plot", type=Path, default=Path("bench_online.png"))
    ap.add_argument("--long", type=float, default=None, help="minutes of the long sweep (memory)")
    ap.add_argument("--profile", type=Path, default=None, help="cProfile each replay: DIR/<scenario>.prof")
    args = ap.parse_args()
    os.sched_setaffinity(0, {0})  # one core, as on the helmet's computer
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_online_"))
    work.mkdir(parents=True, exist_ok=True)
    if args.profile:
        args.profile.mkdir(parents=True, exist_ok=True)
    print(f"pinned to CPU {sorted(os.sched_getaffinity(0))}; walks in {work}")
    if args.long is not None:
        long_run(args.long, work)
        return
    results = []
    for name in args.scenario or DEFAULT_SCENARIOS:
        t0 = time.perf_counter()
        profile = args.profile / f"{name}.prof" if args.profile else None
        r = bench_walk(name, _simulate(name, work / name), profile)
        _print(r)
        print(f"{'':14s} ({time.perf_counter() - t0:.0f} s for this walk)")
        results.append(r)
    _plot(results, args.plot)
    print(f"update times over each session: {args.plot}")


if __name__ == "__main__":
    main()
