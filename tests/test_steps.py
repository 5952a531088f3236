"""The step detector on simulated walks placed with the TRUE trajectory: its own limits,
apart from any trajectory's (ICM-20948 noise, lidar sigma 2 cm, 1.1 m/s, 4 cm bob)."""

from __future__ import annotations

import numpy as np
import pytest

from slam.evaluate import step_errors
from slam.result import Label, Step
from slam.sim.run import SimResult, simulate
from slam.sim.scenario import load_scenario
from slam.steps import detect_steps, label_step_points

_SIMS: dict[str, SimResult] = {}


def _sim(name: str) -> SimResult:
    if name not in _SIMS:
        _SIMS[name] = simulate(load_scenario(name))
    return _SIMS[name]


def _walk_km(sim: SimResult) -> float:
    xy = sim.truth.position[:, :2]
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) / 1000.0


@pytest.mark.slow
def test_every_step_of_the_step_corridor_from_1_cm() -> None:
    sim = _sim("walk_steps")
    found = detect_steps(sim.walk, sim.truth, sim.config)
    figures = step_errors(found, sim.steps, sim.truth)
    paper = step_errors(detect_steps(sim.walk, sim.truth, sim.config, "paper"), sim.steps, sim.truth)
    print(f"true trajectory, walk_steps: changepoints {figures}\n  paper's detector {paper}")
    assert figures["recall"] == 1.0 and figures["precision"] == 1.0
    assert figures["smallest_found_m"] == pytest.approx(0.01)
    assert figures["height_error_mean_mm"] < 1.5
    assert figures["along_path_error_mean_m"] < 0.10
    assert figures["recall"] > paper["recall"]


@pytest.mark.slow
def test_a_stair_of_two_15_cm_steps_down() -> None:
    sim = _sim("walk_stair_down")
    found = detect_steps(sim.walk, sim.truth, sim.config)
    assert [s.direction for s in found] == ["down", "down"]
    assert [s.height_m for s in found] == pytest.approx([0.15, 0.15], abs=0.003)
    assert step_errors(found, sim.steps, sim.truth)["recall"] == 1.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["walk_ramp", "walk_flat_100m"])
def test_no_steps_on_a_ramp_or_on_100_m_of_flat_floor(name: str) -> None:
    sim = _sim(name)
    assert sim.steps == []
    found = detect_steps(sim.walk, sim.truth, sim.config)
    print(f"true trajectory, {name}: {len(found)} steps over {1000 * _walk_km(sim):.0f} m")
    assert found == []


def test_points_on_the_riser_and_near_the_edge_take_the_steps_label() -> None:
    from slam.config import StepSettings

    steps = [Step(1.0, 2.0, 0.0, 0.10, 0.10, "up"), Step(5.0, 6.0, 0.0, 0.10, 0.10, "down")]
    points = np.array(
        [
            [2.0, 0.0, 0.05],  # on the first riser
            [2.1, 0.05, 0.10],  # on the tread just past its edge
            [3.0, 0.0, 0.10],  # far along the tread
            [6.05, 0.0, 0.0],  # just below the second edge
            [2.0, 0.0, 1.5],  # on a wall above the edge
        ]
    )
    labels = label_step_points(points, np.full(5, Label.FLOOR, dtype=np.int32), steps, StepSettings())
    assert labels.tolist() == [Label.STEP_UP, Label.STEP_UP, Label.FLOOR, Label.STEP_DOWN, Label.FLOOR]
