"""Simulate, process and evaluate scenarios over several seeds; one table row per run.

    .venv/bin/python tools/sweep_seeds.py [--scenarios sweep_u,sweep_office] [--seeds 1-8]
        [--jobs 2] [--no-paper] [--config FILE] [--work DIR]

For each scenario and seed: `hulidar simulate` (kept in DIR/<scenario>_s<seed> and
reused when --work is given), the smoother (the default method of
`hulidar process`) and, unless --no-paper, the paper method, each scored as `hulidar
evaluate` scores it. Prints, per run, the map error over the noise floor, its mean and
p95 (cm), the position error's mean and max (cm), the yaw error's mean and final value
(deg), the gyro scale estimated less the simulator's truth per axis (%) and the true z
scale, then the worst and mean of each column per scenario. Runs in
parallel processes (--jobs), each single-threaded.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

SCENARIOS = "sweep_u,sweep_t,sweep_office,sweep_office_clutter"


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


# The figures kept per run: (key, column header, format).
FIGURES = (
    ("ratio", "ratio", "6.3f"),
    ("map", "map cm", "6.2f"),
    ("p95", "p95 cm", "6.2f"),
    ("pos", "pos cm", "6.2f"),
    ("pos_max", "pos max", "7.2f"),
    ("yaw_mean", "yaw mean", "8.3f"),
    ("yaw", "yaw fin", "7.3f"),
)


def _figures(figures: dict[str, Any]) -> dict[str, float]:
    trajectory, every = figures["trajectory"], figures["map"]["all"]
    return {
        "ratio": figures["ratio_to_noise_floor"],
        "map": every["mean_cm"],
        "p95": every["p95_cm"],
        "pos": trajectory["position_mean_cm"],
        "pos_max": trajectory["position_max_cm"],
        "yaw_mean": trajectory["yaw_mean_deg"],
        "yaw": abs(trajectory["yaw_final_deg"]),
    }


def _cells(figures: dict[str, float]) -> str:
    return " ".join(f"{figures[key]:{fmt}}" for key, _, fmt in FIGURES)


def _header() -> str:
    return " ".join(f"{title:>{fmt.split('.')[0]}s}" for _, title, fmt in FIGURES)


def one_run(
    scenario: str, seed: int, paper: bool, config_file: str | None, work: str | None
) -> dict[str, Any]:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from slam import paper as paper_method
    from slam import smoother
    from slam.config import load_config
    from slam.evaluate import evaluate_result, load_truth
    from slam.io import load_walk
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    config = load_config(config_file)
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(work) / f"{scenario}_s{seed}" if work else Path(scratch)
        if not (tmp / "lidar_truth.npz").exists():
            write_sim(simulate(load_scenario(scenario), seed=seed), tmp)
        walk = load_walk(Path(tmp) / "walk", config)
        truth = load_truth(tmp, walk.t0_ns)
        info = json.loads((Path(tmp) / "truth.json").read_text())
        t0 = time.perf_counter()
        result = smoother.run(walk, config)
        seconds = time.perf_counter() - t0
        row: dict[str, Any] = {"scenario": scenario, "seed": seed, "method": result.method, "s": seconds}
        row["smoother"] = _figures(evaluate_result(result, truth, walk)[0])
        row["gyro_scale"] = result.report.get("gyro_scale")
        row["gyro_scale_true"] = info["gyro_scale"]
        if paper:
            row["paper"] = _figures(evaluate_result(paper_method.run(walk, config), truth, walk)[0])
    return row


def _line(row: dict[str, Any], paper: bool) -> str:
    if row["gyro_scale"] is None:
        scale = "   -      -      -   "
    else:
        scale = " ".join(
            f"{(a - b) * 100:+6.2f}" for a, b in zip(row["gyro_scale"], row["gyro_scale_true"], strict=True)
        )
    text = (
        f"{row['scenario']:22s} {row['seed']:4d}  {_cells(row['smoother'])}"
        f"  {scale}  {(row['gyro_scale_true'][2] - 1) * 100:+6.2f}  {row['s']:5.1f}"
    )
    if paper:
        text += f"   {_cells(row['paper'])}"
    if row["method"] != "smoother":
        text += f"  ({row['method']})"
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=SCENARIOS)
    parser.add_argument("--seeds", default="1-8", help="e.g. 1-8 or 3,7")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--no-paper", action="store_true")
    parser.add_argument("--config", default=None)
    parser.add_argument("--work", default=None, help="where simulated walks are kept and reused")
    args = parser.parse_args()
    paper = not args.no_paper
    jobs = [(sc, seed) for sc in args.scenarios.split(",") for seed in parse_seeds(args.seeds)]
    head = f"{'scenario':22s} {'seed':>4s}  {_header()}"
    head += f"  {'scale error x, y, z %':>20s}  {'z true':>6s}  {'s':>5s}"
    if paper:
        head += f"   paper: {_header()}"
    print(head)
    print("-" * len(head))
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(one_run, sc, seed, paper, args.config, args.work) for sc, seed in jobs]
        for future in futures:
            row = future.result()
            rows.append(row)
            print(_line(row, paper), flush=True)
    print("-" * len(head))
    for sc in args.scenarios.split(","):
        mine = [r for r in rows if r["scenario"] == sc]
        for name in ("smoother", "paper") if paper else ("smoother",):
            worst = {k: max(r[name][k] for r in mine) for k, _, _ in FIGURES}
            mean = {k: sum(r[name][k] for r in mine) / len(mine) for k, _, _ in FIGURES}
            print(f"{sc:16s} {name:8s} worst {_cells(worst)} | mean {_cells(mean)}")


if __name__ == "__main__":
    main()
