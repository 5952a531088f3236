"""The online step warnings over the walking scenarios and seeds; one table row per run.

    .venv/bin/python tools/sweep_online_steps.py [--scenarios walk_steps,walk_ramp]
        [--seeds 1-3] [--own-seed] [--work DIR] [--jobs 1]

For each scenario and seed (--own-seed: and the scenario's own, from its YAML): the
walk simulated (kept in DIR/<scenario>_<seed> when --work is given, and reused),
replayed through the live session as fast as possible, and its warnings scored as
`hulidar evaluate` scores steps. Printed per run: warned, true and matched steps,
precision, recall, false alarms per 100 m, the mean height error of the matched steps,
the smallest step found, and the warning's latency after the beam crossed the true edge
(p50, p95; tools/bench_online.py's measure); then the latency p50 and p95
over all runs together (issue 6: p95 <= 0.3 s over the walking scenarios).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

SCENARIOS = "walk_steps,walk_stair_down,walk_flat_100m,walk_ramp"
sys.path.insert(0, str(Path(__file__).resolve().parent))
from sweep_seeds import parse_seeds  # noqa: E402


def kept_simulation(work: Path, scenario: str, seed: int) -> Path:
    """WORK/<scenario>_<seed>: the walk simulated there the first time, then reused."""
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    simdir = work / f"{scenario}_{seed}"
    if not (simdir / "walk").exists():
        write_sim(simulate(load_scenario(scenario), seed=seed), simdir)
    return simdir


def runs(scenarios: str, seeds: str, own_seed: bool) -> list[tuple[str, int]]:
    """(scenario, seed) for each scenario of the comma-separated ``scenarios``: the
    ``seeds`` (e.g. 1-3 or 2,5), then its own seed when ``own_seed`` and not among them."""
    from slam.sim.scenario import load_scenario

    out = []
    for scenario in scenarios.split(","):
        listed = parse_seeds(seeds)
        own = [load_scenario(scenario).seed] if own_seed else []
        out += [(scenario, seed) for seed in listed + [s for s in own if s not in listed]]
    return out


def one_run(scenario: str, seed: int, work: str) -> dict[str, Any]:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from bench_online import _alert_latencies

    from slam.config import load_config
    from slam.evaluate import evaluate_result, load_truth
    from slam.io import load_walk
    from slam.online.session import LiveSession
    from slam.online.sources import ReplaySource

    config = load_config()
    simdir = kept_simulation(Path(work), scenario, seed)
    walk = load_walk(simdir / "walk", config)
    truth = load_truth(simdir, walk.t0_ns)
    session = LiveSession(ReplaySource(walk, None), config)
    session.run()
    figures, _ = evaluate_result(session.result(), truth, walk)
    return {
        "scenario": scenario,
        "seed": seed,
        "steps": figures["steps"],
        "latency": _alert_latencies(session, truth.steps or []),
    }


def _line(row: dict[str, Any]) -> str:
    import numpy as np

    s, lat = row["steps"], np.array(row["latency"])
    p50, p95 = np.percentile(lat, [50, 95]) if len(lat) else (np.nan, np.nan)
    return (
        f"{row['scenario']:16s} {row['seed']:4d} {s['detected']:6d} {s['true']:5d} {s['matched']:5d}"
        f"  {s['precision']:5.2f} {s['recall']:5.2f} {s['false_alarms_per_100m']:7.1f}"
        f"  {s['height_error_mean_mm']:6.1f} {s['smallest_found_m'] * 100:6.1f}  {p50:5.2f} {p95:5.2f}"
        f"  {s['missed_heights_m']}"
    )


def main() -> None:
    import numpy as np

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=SCENARIOS)
    parser.add_argument("--seeds", default="1-3", help="e.g. 1-3 or 2,5")
    parser.add_argument("--own-seed", action="store_true", help="each scenario's own seed too")
    parser.add_argument("--work", default=None, help="where the simulated walks are kept")
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    work = args.work or tempfile.mkdtemp(prefix="online_steps_")
    jobs = runs(args.scenarios, args.seeds, args.own_seed)
    head = (
        f"{'scenario':16s} {'seed':>4s} {'warned':>6s} {'true':>5s} {'match':>5s}  {'prec':>5s} {'rec':>5s}"
        f" {'FA/100m':>7s}  {'dh mm':>6s} {'min cm':>6s}  {'p50 s':>5s} {'p95 s':>5s}  missed (m)"
    )
    print(head)
    print("-" * len(head))
    latencies: list[float] = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(one_run, *zip(*jobs, strict=True), [work] * len(jobs)):
            latencies += row["latency"]
            print(_line(row), flush=True)
    lat = np.array(latencies)
    if len(lat):
        p50, p95 = np.percentile(lat, [50, 95])
        print(
            f"warning latency over every run: p50 {p50:.2f} s, p95 {p95:.2f} s, "
            f"max {lat.max():.2f} s (n={len(lat)})"
        )


if __name__ == "__main__":
    main()
