"""The evaluation's figures on cases whose answer is known, and on a simulated walk."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from slam.cli.evaluate import command as evaluate_command
from slam.config import load_config
from slam.evaluate import Truth, error_stats, map_errors, step_errors, trajectory_errors
from slam.floorplan import Box, plan_from_json
from slam.result import Label, Step
from slam.trajectory import Trajectory

ROOM = {
    "walls": [[[0, 0], [4, 0]], [[4, 0], [4, 3]], [[4, 3], [0, 3]], [[0, 3], [0, 0]]],
    "floor": [{"z": -1.5, "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]}],
    "ceiling_z": 1.0,
}


def test_points_two_cm_off_a_wall_give_two_cm():
    truth = Truth(plan_from_json(ROOM))
    y = np.linspace(0.5, 2.5, 200)
    z = np.linspace(-1.0, 0.5, 200)
    points = np.column_stack([np.full(200, 3.98), y, z])  # 2 cm inside the wall x = 4
    labels = np.full(200, Label.WALL, dtype=np.int32)
    figures, dist = map_errors(points, labels, truth)
    for key in ("mean_cm", "median_cm", "p95_cm", "max_cm"):
        assert figures["all"][key] == pytest.approx(2.0, abs=1e-9)
    assert figures["per_label"]["wall"]["n"] == 200
    assert figures["per_surface"]["wall"]["mean_cm"] == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(dist, 0.02, atol=1e-12)


def test_floor_points_and_a_point_on_clutter():
    box = Box((2.0, 1.5, -1.0), (0.4, 0.4, 1.0))  # top face at z = -0.5
    truth = Truth(plan_from_json(ROOM), boxes=[box])
    points = np.array([[1.0, 1.0, -1.47], [3.0, 2.0, -1.53], [2.0, 1.5, -0.49]])
    labels = np.array([Label.FLOOR, Label.FLOOR, Label.OTHER], dtype=np.int32)
    figures, dist = map_errors(points, labels, truth)
    np.testing.assert_allclose(dist, [0.03, 0.03, 0.01], atol=1e-9)
    assert figures["per_label"]["floor"]["mean_cm"] == pytest.approx(3.0)
    assert figures["per_surface"]["object"]["n"] == 1


def test_error_stats_percentiles():
    stats = error_stats(np.arange(1, 101) / 100.0)  # 1 .. 100 cm
    assert stats["mean_cm"] == pytest.approx(50.5)
    assert stats["median_cm"] == pytest.approx(50.5)
    assert stats["p95_cm"] == pytest.approx(95.05)
    assert stats["max_cm"] == pytest.approx(100.0)


def test_trajectory_errors_of_a_shifted_and_turned_estimate():
    t = np.linspace(0, 10, 101)
    yaw = 0.3 * np.sin(t)
    truth = Trajectory(
        t,
        np.column_stack([t, np.zeros_like(t), np.zeros_like(t)]),
        Rotation.from_euler("z", yaw[:, None]).as_quat(),
    )
    est = Trajectory(
        t[::10],
        truth.position[::10] + np.array([0.03, 0.0, 0.0]),
        Rotation.from_euler("z", yaw[::10, None] + np.radians(1.0)).as_quat(),
    )
    err = trajectory_errors(est, truth)
    assert err["position_mean_cm"] == pytest.approx(3.0)
    assert err["position_max_cm"] == pytest.approx(3.0)
    assert err["height_mean_cm"] == pytest.approx(0.0)
    assert err["yaw_mean_deg"] == pytest.approx(1.0)
    assert err["yaw_final_deg"] == pytest.approx(1.0)


def test_step_matching_precision_recall_and_false_alarms():
    t = np.linspace(0, 100, 1001)  # 1 m/s along x for 100 m
    path = Trajectory(
        t, np.column_stack([t, np.zeros_like(t), np.zeros_like(t)]), np.tile([0, 0, 0, 1.0], (len(t), 1))
    )
    true = [
        Step(10.0, 11.5, 0, 0.05, 0.05, "up"),
        Step(20.0, 21.5, 0, 0.05, 0.02, "down"),
        Step(30.0, 31.5, 0, 0.04, 0.01, "up"),
    ]
    detected = [
        Step(10.2, 11.6, 0, 0.05, 0.052, "up"),  # 0.2 m late, 2 mm high
        Step(19.9, 21.5, 0, 0.05, 0.019, "down"),  # 0.1 m early, 1 mm low
        Step(30.1, 31.5, 0, 0.04, 0.01, "down"),  # wrong direction: a false alarm
        Step(50.0, 51.5, 0, 0.04, 0.03, "up"),  # nothing there
        Step(10.3, 11.7, 0, 0.05, 0.05, "up"),  # a second report of the first step
    ]
    e = step_errors(detected, true, path)
    assert (e["true"], e["detected"], e["matched"]) == (3, 5, 2)
    assert e["precision"] == pytest.approx(0.4)
    assert e["recall"] == pytest.approx(2 / 3)
    assert e["height_error_mean_mm"] == pytest.approx(1.5)
    assert e["height_bias_mm"] == pytest.approx(0.5)
    assert e["along_path_error_mean_m"] == pytest.approx(0.15)
    assert e["edge_error_mean_m"] == pytest.approx(0.05)
    assert e["smallest_found_m"] == pytest.approx(0.02)
    assert e["missed_heights_m"] == [0.01]
    assert e["walked_m"] == pytest.approx(100.0)
    assert e["false_alarms_per_100m"] == pytest.approx(3.0)


@pytest.mark.slow
def test_evaluate_a_simulated_sweep_with_its_noise_floor(tmp_path):
    from slam.cli.process import process_recording
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    sim = tmp_path / "sim"
    write_sim(simulate(load_scenario("demo")), sim)
    out = tmp_path / "out"
    process_recording(sim / "walk", out, load_config(), "paper")
    res = CliRunner().invoke(evaluate_command, [str(out), "--truth", str(sim)], catch_exceptions=False)
    assert res.exit_code == 0
    print(res.output)
    assert "map error mean (cm)" in res.output and "noise floor mean (cm)" in res.output
    figures = json.loads((out / "evaluation.json").read_text())["paper"]
    floor = figures["noise_floor"]["mean_cm"]
    sigma_cm = load_config().lidar_profile.sigma * 100
    # |N(0, sigma)| has mean 0.8 sigma (less, where the beam meets a surface obliquely)
    assert 0.3 * sigma_cm < floor < 1.2 * sigma_cm
    assert figures["map"]["all_but_outliers"]["mean_cm"] >= floor
    assert figures["outliers_in_map"]["fraction"] == 1.0  # the paper keeps every ray
    assert figures["ratio_to_noise_floor"] > 1.0
    for name in ("eval_top.png", "eval_error.png", "eval_3d.png"):
        assert (out / name).stat().st_size > 10_000


@pytest.mark.slow
def test_paper_on_an_ideal_sweep_maps_to_within_half_a_centimetre(tmp_path):
    from slam.cli.process import process_recording
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    sim = tmp_path / "sim"
    write_sim(simulate(load_scenario("sweep_u"), ideal=True), sim)
    out = tmp_path / "out"
    process_recording(sim / "walk", out, load_config(), "paper")
    res = CliRunner().invoke(evaluate_command, [str(out), "--truth", str(sim)], catch_exceptions=False)
    figures = json.loads((out / "evaluation.json").read_text())["paper"]
    print(res.output)
    assert figures["map"]["all"]["mean_cm"] < 0.5
    assert figures["trajectory"]["yaw_final_deg"] < 0.05


def test_steps_on_flat_floor_are_all_false_alarms():
    t = np.linspace(0, 200, 2001)  # 0.5 m/s for 100 m
    path = Trajectory(
        t,
        np.column_stack([0.5 * t, np.zeros_like(t), np.zeros_like(t)]),
        np.tile([0, 0, 0, 1.0], (len(t), 1)),
    )
    e = step_errors([Step(50.0, 26.0, 0, 0.02, 0.025, "up")], [], path)
    assert e["precision"] == 0.0 and np.isnan(e["recall"])
    assert e["false_alarms_per_100m"] == pytest.approx(1.0)
