"""Simulate, process and evaluate scenarios over several seeds; one table row per run.

    .venv/bin/python tools/sweep_seeds.py [--scenarios sweep_u,sweep_office] [--seeds 1-8]
        [--jobs 2] [--no-paper] [--config FILE]

For each scenario and seed: `hulidar simulate`, the smoother (the default method of
`hulidar process`) and, unless --no-paper, the paper method, each scored as `hulidar
evaluate` scores it. Prints, per run, the map error over the noise floor, the final yaw
error (deg), the mean position error (cm) and the gyro z scale estimated beside the
simulator's truth, then the worst and mean of each column per scenario. Runs in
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


def _figures(figures: dict[str, Any]) -> dict[str, float]:
    return {
        "ratio": figures["ratio_to_noise_floor"],
        "yaw": abs(figures["trajectory"]["yaw_final_deg"]),
        "pos": figures["trajectory"]["position_mean_cm"],
    }


def one_run(scenario: str, seed: int, paper: bool, config_file: str | None) -> dict[str, Any]:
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
    with tempfile.TemporaryDirectory() as tmp:
        sim = simulate(load_scenario(scenario), seed=seed)
        write_sim(sim, tmp)
        walk = load_walk(Path(tmp) / "walk", config)
        truth = load_truth(tmp, walk.t0_ns)
        info = json.loads((Path(tmp) / "truth.json").read_text())
        t0 = time.perf_counter()
        result = smoother.run(walk, config)
        seconds = time.perf_counter() - t0
        row: dict[str, Any] = {"scenario": scenario, "seed": seed, "method": result.method, "s": seconds}
        row["smoother"] = _figures(evaluate_result(result, truth, walk)[0])
        row["gz_scale"] = result.report.get("gyro_scale", [None] * 3)[2]
        row["gz_scale_true"] = info["gyro_scale"][2]
        if paper:
            row["paper"] = _figures(evaluate_result(paper_method.run(walk, config), truth, walk)[0])
    return row


def _line(row: dict[str, Any], paper: bool) -> str:
    s = row["smoother"]
    scale = "   -   " if row["gz_scale"] is None else f"{(row['gz_scale'] - 1) * 100:+6.2f}%"
    text = (
        f"{row['scenario']:22s} {row['seed']:4d}  {s['ratio']:6.3f} {s['yaw']:7.3f} {s['pos']:6.2f}"
        f"  {scale} {(row['gz_scale_true'] - 1) * 100:+6.2f}%  {row['s']:5.1f}"
    )
    if paper:
        p = row["paper"]
        text += f"   {p['ratio']:6.3f} {p['yaw']:7.3f} {p['pos']:6.2f}"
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
    args = parser.parse_args()
    paper = not args.no_paper
    jobs = [(sc, seed) for sc in args.scenarios.split(",") for seed in parse_seeds(args.seeds)]
    head = f"{'scenario':22s} {'seed':>4s}  {'ratio':>6s} {'yaw°':>7s} {'pos cm':>6s}"
    head += f"  {'gz scale':>7s} {'truth':>7s}  {'s':>5s}"
    if paper:
        head += f"   {'paper':>6s} {'yaw°':>7s} {'pos cm':>6s}"
    print(head)
    print("-" * len(head))
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(one_run, sc, seed, paper, args.config) for sc, seed in jobs]
        for future in futures:
            row = future.result()
            rows.append(row)
            print(_line(row, paper), flush=True)
    print("-" * len(head))
    for sc in args.scenarios.split(","):
        mine = [r for r in rows if r["scenario"] == sc]
        for name in ("smoother", "paper") if paper else ("smoother",):
            worst = {k: max(r[name][k] for r in mine) for k in ("ratio", "yaw", "pos")}
            mean = {k: sum(r[name][k] for r in mine) / len(mine) for k in ("ratio", "yaw", "pos")}
            print(
                f"{sc:22s} {name:8s} worst ratio {worst['ratio']:.3f} yaw {worst['yaw']:.3f}"
                f" pos {worst['pos']:.2f}"
                f" | mean ratio {mean['ratio']:.3f} yaw {mean['yaw']:.3f} pos {mean['pos']:.2f}"
            )


if __name__ == "__main__":
    main()
