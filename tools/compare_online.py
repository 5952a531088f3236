"""The online map against the batch smoother's on simulated walks, one row per scenario.

    .venv/bin/python tools/compare_online.py [--scenarios sweep_u,sweep_office] [--seed 3|own]
        [--work DIR] [--cpu 0] [--set online.lag_s=1.0 ...]

For each scenario (at --seed, or at its own bundled seed with --seed own): `hulidar
simulate` (kept in DIR/<scenario>_s<seed> when --work is given), the smoother (the default
method of `hulidar process`) and a replay through the live session at --rate max, both
scored as `hulidar evaluate` scores them. Printed: the map error mean of each (cm), their
ratio (issue 6 asks for 1.2 at most), the final yaw errors (deg) and the online resets.
--set lays config values over the online run's (the batch keeps the default config).
Pinned to one CPU: GTSAM's threads otherwise make
the online estimate differ from run to run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from online_window_shares import config_overrides

SCENARIOS = "sweep_u,sweep_office,sweep_t,sweep_office_clutter,demo,sweep_willow"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=SCENARIOS)
    parser.add_argument("--seed", default="3", help="a seed, or 'own': each scenario's bundled seed")
    parser.add_argument("--work", type=Path, default=None, help="where simulated walks are kept")
    parser.add_argument("--cpu", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], help="section.key=value, for the online run")
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.cpu})
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from slam import smoother
    from slam.config import load_config
    from slam.evaluate import evaluate_result, load_truth
    from slam.io import load_walk
    from slam.online.session import LiveSession
    from slam.online.sources import ReplaySource
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    config = load_config()
    online_config = load_config(overrides=config_overrides(args.set) or None)
    work = args.work or Path(tempfile.mkdtemp())
    head = f"{'scenario':22s} {'batch cm':>8s} {'online cm':>9s} {'ratio':>6s} {'yaw b°':>7s} {'yaw o°':>7s}"
    print(head + " resets")
    for name in args.scenarios.split(","):
        seed = load_scenario(name).seed if args.seed == "own" else int(args.seed)
        folder = work / f"{name}_s{seed}"
        if not (folder / "walk").exists():
            write_sim(simulate(load_scenario(name), seed=seed), folder)
        walk = load_walk(folder / "walk", config)
        truth = load_truth(folder, walk.t0_ns)
        batch = evaluate_result(smoother.run(walk, config), truth, walk)[0]
        session = LiveSession(ReplaySource(walk, None), online_config)
        session.run()
        online = evaluate_result(session.result(), truth, walk)[0]
        b, o = batch["map"]["all"]["mean_cm"], online["map"]["all"]["mean_cm"]
        print(
            f"{name:22s} {b:8.3f} {o:9.3f} {o / b:6.3f} {abs(batch['trajectory']['yaw_final_deg']):7.3f}"
            f" {abs(online['trajectory']['yaw_final_deg']):7.3f} {session.online_report()['recoveries']:6d}",
            flush=True,
        )


if __name__ == "__main__":
    main()
