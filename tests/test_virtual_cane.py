"""The virtual cane end to end: simulated walks (ICM-20948 noise, lidar sigma 2 cm,
1.1 m/s, 4 cm head bob) through the smoother's walking graph, against the truth and
beside the paper method."""

from __future__ import annotations

import numpy as np
import pytest

from slam import paper, smoother
from slam.evaluate import outliers_kept, step_errors
from slam.sim.run import SimResult, simulate
from slam.sim.scenario import load_scenario

_SIMS: dict[str, SimResult] = {}


def _sim(name: str) -> SimResult:
    if name not in _SIMS:
        _SIMS[name] = simulate(load_scenario(name))
    return _SIMS[name]


def _position_error(result, sim: SimResult) -> tuple[float, float]:
    """Mean horizontal and mean vertical error of the result's poses, m."""
    _, p = sim.truth.at(result.trajectory.t)
    e = result.trajectory.position - p
    return float(np.mean(np.hypot(e[:, 0], e[:, 1]))), float(np.mean(np.abs(e[:, 2])))


@pytest.mark.slow
def test_the_step_corridor() -> None:
    sim = _sim("walk_steps")
    result = smoother.run(sim.walk, sim.config)
    assert result.report["method"] == "smoother (walking)"
    figures = step_errors(result.steps, sim.steps, sim.truth)
    baseline = step_errors(paper.run(sim.walk, sim.config).steps, sim.steps, sim.truth)
    print(f"walk_steps smoother {figures}\n  paper {baseline}")
    print(f"  position error (horizontal, vertical) smoother {_position_error(result, sim)}")
    assert figures["precision"] >= 0.95
    from_15_mm = [s for s in sim.steps if s.height_m >= 0.015]
    assert step_errors(result.steps, from_15_mm, sim.truth)["recall"] == 1.0
    assert figures["recall"] >= 0.9  # 12 of 12 from 1 cm on this seed, 10-11 on others
    assert figures["height_error_mean_mm"] < 3.0
    assert figures["along_path_error_max_m"] < 0.5
    # the simulator's outlier rays (1 in 1000, uniform over the range) leave the map
    lidar = sim.walk.lidar
    outliers = lidar.t[lidar.ok & sim.lidar_truth["outlier"].astype(bool)]
    assert len(outliers) >= 10
    assert outliers_kept(result, outliers)["fraction"] < 0.1
    assert result.report["outliers_dropped"] >= 0.9 * len(outliers)
    assert (
        figures["recall"] > baseline["recall"]
        and figures["height_error_mean_mm"] < baseline["height_error_mean_mm"]
    )


@pytest.mark.slow
def test_down_a_stair_the_head_follows_the_wearer() -> None:
    sim = _sim("walk_stair_down")
    result = smoother.run(sim.walk, sim.config)
    assert [s.direction for s in result.steps] == ["down", "down"]
    assert [s.height_m for s in result.steps] == pytest.approx([0.15, 0.15], abs=0.005)
    _, vertical = _position_error(result, sim)
    assert vertical < 0.02
    # the head ends 30 cm lower, as the wearer does
    _, p_end = sim.truth.at(result.trajectory.t[-1:])
    assert result.trajectory.position[-1, 2] == pytest.approx(p_end[0, 2], abs=0.03)


@pytest.mark.slow
def test_a_ramp_is_no_step() -> None:
    sim = _sim("walk_ramp")
    result = smoother.run(sim.walk, sim.config)
    assert result.steps == []
    # the head rises with the ramp (0.5 m), not held to a level floor
    _, vertical = _position_error(result, sim)
    assert vertical < 0.03


@pytest.mark.slow
def test_100_m_of_flat_floor() -> None:
    sim = _sim("walk_flat_100m")
    result = smoother.run(sim.walk, sim.config)
    figures = step_errors(result.steps, sim.steps, sim.truth)
    print(f"walk_flat_100m: {figures['false_alarms']} false alarms over {figures['walked_m']:.0f} m")
    print(f"  position error (horizontal, vertical) smoother {_position_error(result, sim)}")
    assert figures["walked_m"] > 95
    assert figures["false_alarms"] == 0  # 0 on seeds 1 and 2 as well
    horizontal, vertical = _position_error(result, sim)
    assert vertical < 0.05  # the head's height held by the level floor through four turns
    assert horizontal < 2.0  # 1.3 m: the pace is a few % off (no walls in the walking graph)
