"""How fast `hulidar process` maps a 120 s head sweep on one core, against real time.

    .venv/bin/python tools/bench_process.py [--repeat 2] [--core 0]

Simulates the office sweep stretched to 120 s, then runs `taskset -c CORE hulidar
process` on it (a fresh process: interpreter start-up, imports, reading the bag, the
estimate, the PNGs and the files all count) with the smoother and, as the baseline,
with the paper's method. Prints recording time over processing time for each (the
smoother's goal is 100, at least 20), by wall time and by the process's own CPU time
(which other work on a busy machine does not inflate), and the smoother's time per
stage from its report; the smoother also with ``--no-plots``. The best of ``--repeat`` runs counts.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.sim.writer import write_sim

DURATION_S = 120.0
HULIDAR = Path(sys.executable).with_name("hulidar")
# `hulidar process` as a person runs it (the top view drawn), without the PNGs, and the
# paper method as the baseline.
RUNS = {"smoother": [], "smoother --no-plots": ["--no-plots"], "paper": []}


def two_minute_sweep():
    base = load_scenario("sweep_office")
    sweep = base.motion.phases[0].model_copy(update={"duration_s": DURATION_S - base.motion.still_s})
    return base.model_copy(update={"motion": base.motion.model_copy(update={"phases": [sweep]})})


def timed_process(bag: Path, out: Path, args: list[str], core: int) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of one `hulidar process` run."""
    shutil.rmtree(out, ignore_errors=True)
    command = ["taskset", "-c", str(core), str(HULIDAR), "process", str(bag), "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([*command, *args], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--core", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sim = simulate(two_minute_sweep())
        write_sim(sim, Path(tmp) / "sim")
        duration = sim.walk.duration_s
        bag = Path(tmp) / "sim" / "walk"
        print(f"120 s sweep (office): {duration:.1f} s of recording, pinned to core {args.core}")
        print(f"  (load average {os.getloadavg()[0]:.1f}: the wall time includes other work on the core)")
        best: dict[str, float] = {}
        for method, extra in RUNS.items():
            command = ["--method", method.split()[0], *extra]
            runs = [timed_process(bag, Path(tmp) / method, command, args.core) for _ in range(args.repeat)]
            wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
            best[method] = wall
            print(
                f"  {method:19s} wall {wall:6.2f} s  (recording / wall = {duration / wall:5.1f}),"
                f"  CPU {cpu:6.2f} s  (recording / CPU = {duration / cpu:5.1f})"
            )
        report = json.loads((Path(tmp) / "smoother" / "report.json").read_text())
        print(f"  smoother / paper time: {best['smoother'] / best['paper']:.2f}")
        print("  smoother stages (s, last run):")
        for stage, seconds in report.get("timings_s", {}).items():
            print(f"    {stage:15s} {seconds:7.3f}")


if __name__ == "__main__":
    main()
