"""`hulidar evaluate OUT --truth SIMDIR` (or `--floorplan PLAN`): score a processed walk."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import click

from slam.config import Config, load_config
from slam.evaluate import Truth, evaluate_result, load_truth
from slam.floorplan import load_floorplan
from slam.io import load_walk
from slam.outputs import LABEL_NAMES, read_outputs, write_outputs
from slam.paper import run as run_paper
from slam.plots import floor_profile, top_view, view_3d
from slam.result import ProcessResult
from slam.walk import Walk

# (section, key, row title, format)
ROWS = [
    ("map.all", "mean_cm", "map error mean (cm)", "{:.2f}"),
    ("map.all", "median_cm", "map error median (cm)", "{:.2f}"),
    ("map.all", "p95_cm", "map error p95 (cm)", "{:.2f}"),
    ("map.all", "max_cm", "map error max (cm)", "{:.1f}"),
    ("map.all", "n", "map points", "{:d}"),
    *[
        (f"map.per_label.{name}", "mean_cm", f"  on {name.replace('_', ' ')} (cm)", "{:.2f}")
        for name in LABEL_NAMES.values()
    ],
    ("map.all_but_outliers", "mean_cm", "map error mean, outliers out (cm)", "{:.2f}"),
    ("noise_floor", "mean_cm", "noise floor mean (cm)", "{:.2f}"),
    ("", "ratio_to_noise_floor", "mean / noise floor", "{:.3f}"),
    ("", "ratio_to_noise_floor_outliers_out", "mean, outliers out / noise floor", "{:.3f}"),
    ("outliers_in_map", "fraction", "outliers kept in map", "{:.3f}"),
    ("trajectory", "position_mean_cm", "position error mean (cm)", "{:.2f}"),
    ("trajectory", "position_max_cm", "position error max (cm)", "{:.2f}"),
    ("trajectory", "height_mean_cm", "head height error mean (cm)", "{:.2f}"),
    ("trajectory", "yaw_mean_deg", "yaw error mean (deg)", "{:.3f}"),
    ("trajectory", "yaw_final_deg", "yaw error final (deg)", "{:.3f}"),
    ("steps", "true", "true steps", "{:d}"),
    ("steps", "detected", "detected steps", "{:d}"),
    ("steps", "precision", "step precision", "{:.3f}"),
    ("steps", "recall", "step recall", "{:.3f}"),
    ("steps", "height_error_mean_mm", "step height error (mm)", "{:.1f}"),
    ("steps", "along_path_error_mean_m", "step along-path error (m)", "{:.3f}"),
    ("steps", "edge_error_mean_m", "step edge position error (m)", "{:.3f}"),
    ("steps", "smallest_found_m", "smallest true step found (cm)", "cm"),
    ("steps", "false_alarms_per_100m", "false alarms per 100 m", "{:.2f}"),
]


def _lookup(figures: dict[str, Any], section: str, key: str) -> Any:
    node: Any = figures
    for part in [p for p in section.split(".") if p] + [key]:
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _cell(value: Any, fmt: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isnan(value):
        return "n/a"
    if fmt == "cm":
        return f"{value * 100:.1f}"
    return fmt.format(value)


def table(columns: dict[str, dict[str, Any]]) -> str:
    """The figures of each column (a method) side by side, one metric a row."""
    lines = []
    for section, key, title, fmt in ROWS:
        cells = [_cell(_lookup(fig, section, key), fmt) for fig in columns.values()]
        if any(c != "-" for c in cells):
            lines.append((title, cells))
    width = max(len(t) for t, _ in lines) if lines else 10
    cols = [max(12, len(name)) for name in columns]
    head = f"{'':<{width}}  " + "  ".join(f"{n:>{w}}" for n, w in zip(columns, cols, strict=True))
    body = [
        f"{t:<{width}}  " + "  ".join(f"{c:>{w}}" for c, w in zip(cells, cols, strict=True))
        for t, cells in lines
    ]
    return "\n".join([head, "-" * len(head), *body])


def _plots(out: Path, result: ProcessResult, truth: Truth, dist: Any, config: Config, tag: str = "") -> None:
    name = result.method
    top_view(out / f"eval_top{tag}.png", result, truth.plan, title=f"{name}: map over the floor plan")
    top_view(
        out / f"eval_error{tag}.png",
        result,
        truth.plan,
        title=f"{name}: point-to-surface error",
        values=dist * 100.0,
        values_label="error (cm)",
    )
    view_3d(out / f"eval_3d{tag}.png", result, title=f"{name}: 3-D map", plan=truth.plan)
    if truth.steps:
        floor_profile(out / f"eval_profile{tag}.png", result, config.paper.window_s)


def evaluate_folder(
    out: Path,
    config: Config,
    simdir: Path | None = None,
    plan_file: Path | None = None,
    compare_paper: bool = True,
) -> dict[str, dict[str, Any]]:
    """Figures of OUT (and of the paper method on the same walk, with ``simdir``) against
    a simulated walk's truth or a floor plan; plots and OUT/evaluation.json."""
    walk: Walk | None = None
    if simdir is not None:
        if (simdir / "walk").exists():
            walk = load_walk(simdir / "walk", config)
        truth = load_truth(simdir, walk.t0_ns if walk is not None else None)
        result, _ = read_outputs(out, truth.t0_ns)
    else:
        assert plan_file is not None
        truth = Truth(load_floorplan(plan_file))
        result, _ = read_outputs(out)
    columns: dict[str, dict[str, Any]] = {}
    figures, dist = evaluate_result(result, truth, walk)
    columns[result.method] = figures
    _plots(out, result, truth, dist, config)
    if compare_paper and walk is not None and result.method != "paper":
        paper = run_paper(walk, config)
        write_outputs(out / "paper", walk, paper)
        paper_figures, paper_dist = evaluate_result(paper, truth, walk)
        columns["paper"] = paper_figures
        _plots(out, paper, truth, paper_dist, config, tag="_paper")
    (out / "evaluation.json").write_text(json.dumps(columns, indent=2, default=float) + "\n")
    return columns


@click.command()
@click.argument("out", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option(
    "--truth",
    "simdir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    help="a simulated walk's folder",
)
@click.option(
    "--floorplan",
    "plan_file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="a floor plan JSON",
)
@click.option(
    "--compare-paper/--no-compare-paper",
    default=True,
    show_default=True,
    help="with --truth: also run the paper's method on the same walk and show its figures beside",
)
@click.option("--config", "config_file", type=click.Path(path_type=Path), help="YAML laid over the defaults")
def command(
    out: Path, simdir: Path | None, plan_file: Path | None, compare_paper: bool, config_file: Path | None
) -> None:
    """Score the processed walk in OUT against a simulated walk's truth or a floor plan."""
    if (simdir is None) == (plan_file is None):
        raise click.UsageError("give exactly one of --truth SIMDIR and --floorplan PLAN")
    config = load_config(config_file)
    columns = evaluate_folder(out, config, simdir, plan_file, compare_paper)
    click.echo(table(columns))
    click.echo(
        f"figures: {out / 'evaluation.json'}  top view: {out / 'eval_top.png'}  3-D: {out / 'eval_3d.png'}"
    )
