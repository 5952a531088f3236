"""`hulidar process BAG --out DIR`: a recording to the map, trajectory, steps and report."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import click
import numpy as np

from slam.config import Config, load_config
from slam.errors import HulidarError
from slam.io import load_walk
from slam.mapper import FLOOR_LABELS
from slam.methods import DEFAULT_METHOD, METHODS
from slam.outputs import write_outputs
from slam.paper import apply_detector
from slam.plots import floor_profile, top_view
from slam.result import ProcessResult

DETECTORS = ("smoother", "paper")
_MIN_PROFILE_POINTS = 100
# The floor profile is drawn for a walk: a head that travelled this far (m) from where it
# started; a standing sweep has no path to profile (and it costs a third of the plotting).
_MIN_PROFILE_TRAVEL_M = 1.0


def process_recording(
    bag: str | Path,
    out: str | Path,
    config: Config,
    method: str = DEFAULT_METHOD,
    detector: str | None = None,
    echo: bool = False,
    plots: bool = True,
) -> dict[str, Any]:
    """Load, estimate, write every output and (with ``plots``) the PNGs; the report as
    written."""
    started = time.perf_counter()

    def say(msg: str) -> None:
        if echo:
            click.echo(msg, err=True)

    if method not in METHODS:
        raise HulidarError(f"unknown method {method!r}; choose one of {', '.join(sorted(METHODS))}")
    if detector == "smoother" and method == "paper":
        raise HulidarError(
            "--detector smoother needs --method smoother (the paper method has its own detector)"
        )
    say(f"reading {bag}")
    walk = load_walk(bag, config, progress=echo)
    t_loaded = time.perf_counter()
    say(f"  {len(walk.imu)} IMU and {len(walk.lidar)} lidar samples over {walk.duration_s:.1f} s")
    say(f"estimating with the {method} method")
    result = METHODS[method](walk, config)
    if detector == "paper":
        result = apply_detector(result, config.paper)
    t_estimated = time.perf_counter()
    method_timings = result.report.get("timings_s", {})
    timings = {
        "load": t_loaded - started,
        "estimate": method_timings.get("estimate", t_estimated - t_loaded),
        "map": method_timings.get("map", 0.0),
        "method_total": t_estimated - t_loaded,
    }
    say(f"writing {out}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = "/".join(Path(bag).resolve().parts[-2:])
    if plots:
        top_view(out / "top.png", result, title=f"{name}: map from above ({result.method})")
        if _walked(result) and np.count_nonzero(np.isin(result.labels, FLOOR_LABELS)) >= _MIN_PROFILE_POINTS:
            floor_profile(out / "profile.png", result, config.paper.window_s)
    extra = {"config": config.source, "detector": detector or result.report.get("detector", result.method)}
    extra["timings_s"] = {**method_timings, **timings, "plots": time.perf_counter() - t_estimated}
    return write_outputs(out, walk, result, extra, started=started)


def _walked(result: ProcessResult) -> bool:
    xy = result.trajectory.position[:, :2]
    return bool(len(xy)) and float(np.max(np.linalg.norm(xy - xy[0], axis=1))) >= _MIN_PROFILE_TRAVEL_M


@click.command()
@click.argument("bag", type=click.Path(path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(path_type=Path), help="output folder")
@click.option("--config", "config_file", type=click.Path(path_type=Path), help="YAML laid over the defaults")
@click.option("--method", default=DEFAULT_METHOD, show_default=True, type=click.Choice(sorted(METHODS)))
@click.option(
    "--detector",
    type=click.Choice(DETECTORS),
    default=None,
    help="step detector: the method's own (default) or the paper's sliding-window gradient",
)
@click.option(
    "--plots/--no-plots",
    default=True,
    show_default=True,
    help="draw top.png (and, for a walk, profile.png)",
)
def command(
    bag: Path, out: Path, config_file: Path | None, method: str, detector: str | None, plots: bool
) -> None:
    """Process the recording BAG into OUT: map.ply, trajectory.tum, steps.csv, report.json."""
    config = load_config(config_file)
    report = process_recording(bag, out, config, method, detector, echo=True, plots=plots)
    counts = report["counts"]
    click.echo(
        f"{report['method']}: {counts['points']} points, {counts['keyframes']} poses, "
        f"{counts['steps']} steps from {report['duration_s']:.1f} s of recording "
        f"in {report['processing_s']:.1f} s"
    )
    view = f"  top view: {out / 'top.png'}" if plots else ""
    click.echo(f"map: {out / 'map.ply'}{view}  report: {out / 'report.json'}")
