"""How fast the simulator makes a 2-minute walk, against real time.

    .venv/bin/python tools/bench_sim.py [--repeat 3]

Times simulate() (motion, IMU, ray casting, truth) and write_sim() (the bag and the
truth files) for a walk of a little over 2 minutes (walk_flat_100m and 28 m more), and
prints each with its ratio to the recording's duration. Done when the total is under 10 s.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.sim.writer import write_sim


def two_minute_walk():
    base = load_scenario("walk_flat_100m")
    walk = base.motion.phases[0]
    longer = walk.model_copy(update={"waypoints": [*walk.waypoints, (31.0, 1.0)]})
    return base.model_copy(update={"motion": base.motion.model_copy(update={"phases": [longer]})})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = two_minute_walk()
    best_sim = best_write = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        result = simulate(scenario)
        t1 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            write_sim(result, Path(tmp) / "sim")
        t2 = time.perf_counter()
        best_sim, best_write = min(best_sim, t1 - t0), min(best_write, t2 - t1)
    duration = result.walk.duration_s
    total = best_sim + best_write
    print(f"walk of {duration:.1f} s: {len(result.walk.imu)} IMU, {len(result.walk.lidar)} lidar samples")
    for name, sec in (("simulate", best_sim), ("write_sim", best_write), ("total", total)):
        print(f"  {name:<10} {sec:6.2f} s   {duration / sec:7.1f}x real time")
    print(f"  {'ok' if total < 10.0 else 'TOO SLOW'}: a 2-minute walk in {total:.2f} s (goal < 10 s)")


if __name__ == "__main__":
    main()
