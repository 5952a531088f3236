"""`hulidar simulate SCENARIO --out DIR`: a simulated walk (bag) with its ground truth."""

from __future__ import annotations

from typing import Literal

import click
from tqdm import tqdm

from slam.sim.run import simulate
from slam.sim.scenario import bundled_scenarios, load_scenario
from slam.sim.writer import write_sim


@click.command("simulate")
@click.argument("scenario", required=False)
@click.option(
    "--out", "out_dir", type=click.Path(file_okay=False), help="output folder (DIR/walk is the bag)"
)
@click.option("--seed", type=int, default=None, help="random seed (default: the scenario's)")
@click.option(
    "--ideal", is_flag=True, help="no noise, bias, scale error, dropout, outlier, jitter, quantisation"
)
@click.option("--storage", type=click.Choice(["sqlite3", "mcap"]), default="sqlite3", show_default=True)
@click.option("--list", "list_only", is_flag=True, help="name the bundled scenarios and exit")
def command(
    scenario: str | None,
    out_dir: str | None,
    seed: int | None,
    ideal: bool,
    storage: Literal["sqlite3", "mcap"],
    list_only: bool,
) -> None:
    """Simulate SCENARIO (a bundled name, see --list, or a scenario YAML file)."""
    if list_only:
        scenarios = bundled_scenarios()
        width = max(map(len, scenarios), default=0)
        for name, description in scenarios.items():
            click.echo(f"{name:<{width}}  {description}")
        return
    if scenario is None or out_dir is None:
        raise click.UsageError("give a SCENARIO and --out DIR (or --list)")
    spec = load_scenario(scenario)
    with tqdm(total=2, desc=f"simulating {spec.name}", unit="stage", delay=1.0, leave=False) as bar:
        result = simulate(spec, seed=seed, ideal=ideal)
        bar.update()
        write_sim(result, out_dir, storage)
        bar.update()
    walk = result.walk
    click.echo(
        f"{spec.name}: {walk.duration_s:.1f} s, {len(walk.imu)} IMU and {len(walk.lidar)} lidar samples, "
        f"{len(result.steps)} steps -> {out_dir}"
    )
