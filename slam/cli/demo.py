"""`hulidar demo [--out DIR]`: simulate the bundled demo walk, process it, score it."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import click

from slam.config import load_config
from slam.errors import HulidarError
from slam.methods import DEFAULT_METHOD
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.sim.writer import write_sim

from .evaluate import evaluate_folder, table
from .process import process_recording

SCENARIO = "demo"


def run_demo(out: Path, echo: bool = True) -> dict[str, Path]:
    """Simulate, process and evaluate the demo walk under ``out``; the paths it wrote."""
    started = time.perf_counter()
    sim_dir, out_dir = out / "sim", out / "out"
    if (sim_dir / "walk").exists():
        if not (sim_dir / "truth.json").is_file():
            raise HulidarError(f"{sim_dir}: exists and is not an earlier demo's; choose another --out")
        shutil.rmtree(sim_dir)  # an earlier demo's simulation: made again, byte for byte
    spec = load_scenario(SCENARIO)
    if echo:
        click.echo(f"simulating {spec.name} into {sim_dir}", err=True)
    write_sim(simulate(spec), sim_dir)
    config = load_config()
    report = process_recording(sim_dir / "walk", out_dir, config, DEFAULT_METHOD, echo=echo)
    columns = evaluate_folder(out_dir, config, simdir=sim_dir)
    if echo:
        click.echo(table(columns))
        click.echo(
            f"demo: {report['duration_s']:.0f} s walk, {report['counts']['points']} points "
            f"({report['method']}), {time.perf_counter() - started:.1f} s in all"
        )
        click.echo(f"point cloud: {out_dir / 'map.ply'}")
        click.echo(f"top view:    {out_dir / 'top.png'}  (over the floor plan: {out_dir / 'eval_top.png'})")
    return {"ply": out_dir / "map.ply", "top": out_dir / "top.png", "eval_top": out_dir / "eval_top.png"}


@click.command()
@click.option(
    "--out", "out", default="demo-out", show_default=True, type=click.Path(file_okay=False, path_type=Path)
)
def command(out: Path) -> None:
    """Simulate a head sweep in the paper's U-shaped room, map it, and score the map."""
    run_demo(out)
