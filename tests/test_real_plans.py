"""The smoother in a real building's geometry: sweeps in the Willow Garage office's plan."""

from __future__ import annotations

import numpy as np
import pytest

from slam.cli.evaluate import evaluate_folder
from slam.cli.process import process_recording
from slam.config import load_config
from slam.floorplan import load_floorplan
from slam.sim.run import simulate
from slam.sim.scenario import PLAN_DIR, load_scenario
from slam.sim.writer import write_sim


def test_the_derived_plans_are_walls_of_a_building():
    for name, walls, metres in (("willow_office", 40, 120.0), ("intel_lab", 150, 350.0)):
        plan = load_floorplan(PLAN_DIR / f"{name}.json")
        length = np.hypot(*(plan.walls[:, 1] - plan.walls[:, 0]).T)
        assert len(plan.walls) > walls and length.sum() > metres and length.min() >= 0.3
        assert np.isfinite(plan.floor_z(np.array([plan.start[:2]]))).all()


@pytest.mark.slow
def test_the_smoother_maps_sweeps_in_the_willow_office(tmp_path):
    sim = tmp_path / "sim"
    r = simulate(load_scenario("sweep_willow"))
    assert r.info["lidar_clutter_fraction"] == 0.0
    assert np.mean(r.lidar_truth["kind"] == 2) > 0.5  # most rays meet the map's walls
    write_sim(r, sim)
    out = tmp_path / "out"
    config = load_config()
    process_recording(sim / "walk", out, config, "smoother")
    figures = evaluate_folder(out, config, sim, compare_paper=False)["smoother"]
    floor = figures["noise_floor"]["mean_cm"]
    assert figures["map"]["all_but_outliers"]["mean_cm"] < 1.6 * floor  # 2.14 cm over 1.55 cm
    assert figures["trajectory"]["yaw_mean_deg"] < 1.0
