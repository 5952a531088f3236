"""How fast the virtual cane processes a 2-minute walk, against the time it spans.

Simulates a walk of about two minutes round the loop corridor (ICM-20948, lidar sigma
2 cm, 1.1 m/s, 4 cm head bob, beam 37 deg down) and times, in this process, the
smoother's walking graph (slam.walk_graph: estimate, then map and steps) and, as the
baseline, the paper method on the same walk; prints each against the walk's duration,
the walking graph's stages, and its step and position figures beside the paper's.

    .venv/bin/python tools/bench_walk.py [--seed 6]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from slam import paper, walk_graph
from slam.evaluate import step_errors
from slam.sim.run import simulate
from slam.sim.scenario import SCENARIO_DIR, load_scenario

BASE = "walk_flat_100m"
# one lap and a half of the loop (about 130 m): two minutes at 1.1 m/s
WAYPOINTS = [[31.0, 1.0], [31.0, 21.0], [1.0, 21.0], [1.0, 1.0], [31.0, 1.0], [31.0, 8.0]]


def two_minute_walk(seed: int, folder: Path) -> Path:
    spec = yaml.safe_load((SCENARIO_DIR / f"{BASE}.yaml").read_text())
    spec["description"] = "bench: two minutes round the loop corridor"
    spec["seed"] = seed
    spec["motion"]["phases"][0]["waypoints"] = WAYPOINTS
    spec["motion"]["phases"][0]["stops"] = {}
    path = folder / "bench_walk_2min.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=6)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sim = simulate(load_scenario(two_minute_walk(args.seed, Path(tmp))))
    duration = sim.walk.duration_s
    print(f"walk: {duration:.1f} s, {len(sim.walk.imu)} IMU and {len(sim.walk.lidar)} lidar samples")

    t0 = time.perf_counter()
    ours = walk_graph.run(sim.walk, sim.config)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    theirs = paper.run(sim.walk, sim.config)
    t_paper = time.perf_counter() - t0

    print(f"{'':28}{'walking graph':>16}{'paper':>12}")
    print(f"{'processing (s)':28}{t_ours:16.2f}{t_paper:12.2f}")
    print(f"{'times real time':28}{duration / t_ours:16.2f}{duration / t_paper:12.2f}")
    print(f"{'walking graph / paper':28}{t_ours / t_paper:16.2f}")
    for result, name in ((ours, "walking graph"), (theirs, "paper")):
        _, p = sim.truth.at(result.trajectory.t)
        e = result.trajectory.position - p
        f = step_errors(result.steps, sim.steps, sim.truth)
        print(
            f"{name}: position error mean {np.mean(np.hypot(e[:, 0], e[:, 1])):.2f} m horizontal, "
            f"{np.mean(np.abs(e[:, 2])) * 100:.1f} cm vertical; {f['false_alarms']} false steps "
            f"over {f['walked_m']:.0f} m"
        )
    stages = ours.report["timings_s"]
    print("walking graph stages (s): " + ", ".join(f"{k} {v:.2f}" for k, v in stages.items()))


if __name__ == "__main__":
    main()
