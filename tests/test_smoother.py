"""The smoother end to end: without lidar it is no worse than the gyro; on the bundled
sweeps it maps at the lidar's noise floor; what it cannot handle falls back, marked."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_imu import sweep_imu

from slam import smoother
from slam.config import load_config
from slam.dead_reckoning import orientations
from slam.errors import ProcessingError
from slam.init import start_up
from slam.walk import Calibration, ImuSamples, LidarSamples, RangeStatus, Walk

CONFIG = load_config()


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    cos = (np.trace(np.einsum("nji,njk->nik", Ra, Rb), axis1=1, axis2=2) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _yaw_error_deg(R: np.ndarray, truth: np.ndarray) -> np.ndarray:
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0]) - np.arctan2(truth[:, 1, 0], truth[:, 0, 0])
    return np.abs(np.degrees(np.angle(np.exp(1j * yaw))))


def _blind(imu: ImuSamples, range_m: float = np.inf) -> Walk:
    """The IMU with a lidar that never returns (or always reads ``range_m``)."""
    t = np.arange(imu.t[0], imu.t[-1], 0.002)
    status = RangeStatus.NO_RETURN if np.isinf(range_m) else RangeStatus.OK
    lidar = LidarSamples(t, np.full(len(t), range_m), np.full(len(t), status))
    return Walk(imu, lidar, Calibration())


def test_without_lidar_no_worse_than_gyro_integration() -> None:
    """IMU and head model alone: the orientation is better than the gyro's (gravity and
    the pivot fix the tilt) on every walk. Yaw, which neither observes well, may differ
    by the weak yaw-rate signal that the accelerometer and the pivot carry, but it does
    not drift more: summed over the walks it is lower, and no walk is 0.1 deg worse."""
    yaw_smoother, yaw_gyro = [], []
    for seed in range(4):
        imu, truth = sweep_imu(CONFIG, 30.0, np.radians([0.5, -0.3, 0.4]), seed=seed)
        result = smoother.run(_blind(imu), CONFIG)
        assert result.method == "smoother" and result.report["rays_used"] == 0
        rows = np.searchsorted(truth.t, result.trajectory.t)
        true_R = truth.rotation[rows]
        s = start_up(imu, CONFIG)
        gyro_R = orientations(imu, s.rotation, s.gyro_bias)[rows]
        est_R = result.trajectory.rotations()
        assert _angle_deg(est_R, true_R).mean() < _angle_deg(gyro_R, true_R).mean()
        assert _angle_deg(est_R, true_R)[-1] < _angle_deg(gyro_R, true_R)[-1] + 0.02
        yaw_smoother.append(_yaw_error_deg(est_R, true_R).mean())
        yaw_gyro.append(_yaw_error_deg(gyro_R, true_R).mean())
        assert yaw_smoother[-1] < yaw_gyro[-1] + 0.1
    assert sum(yaw_smoother) < sum(yaw_gyro)


def test_a_walk_it_cannot_handle_gets_the_paper_result_marked() -> None:
    imu, _ = sweep_imu(CONFIG, 0.2, np.zeros(3), seed=0)  # 75 IMU samples
    result = smoother.run(_blind(imu, 2.0), CONFIG)
    assert result.method == "paper (fallback)"
    assert "too few" in result.report["fallback_reason"]
    assert len(result.points) == len(result.point_t) > 50


def test_when_the_paper_method_fails_too_both_reasons_are_given() -> None:
    imu, _ = sweep_imu(CONFIG, 0.2, np.zeros(3), seed=0)
    with pytest.raises(ProcessingError, match=r"smoother: .*too few.*paper method: "):
        smoother.run(_blind(imu), CONFIG)


@pytest.mark.slow
def test_office_sweep_with_clutter_maps_at_the_noise_floor(tmp_path) -> None:
    from slam.evaluate import evaluate_result, load_truth
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    sim = simulate(load_scenario("sweep_office_clutter"))
    write_sim(sim, tmp_path)
    result = smoother.run(sim.walk, load_config())
    assert result.method == "smoother"
    figures, _ = evaluate_result(result, load_truth(tmp_path, sim.walk.t0_ns), sim.walk)
    assert figures["ratio_to_noise_floor"] < 1.10
    assert abs(figures["trajectory"]["yaw_final_deg"]) < 0.3
    # The world-frame rule: the first heading is 0 (the solve's tilt correction of 3.4
    # and 2.1 deg from the start-up's had turned it -0.063 deg).
    assert abs(result.trajectory.yaw()[0]) < 1e-9
    assert figures["outliers_in_map"]["fraction"] < 0.1
    assert result.report["rays_used"] > 0.8 * result.report["rays_total"]


_SMOOTH_CLUTTER = """
from slam import smoother
from slam.config import load_config
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
result = smoother.run(simulate(load_scenario("sweep_office_clutter")).walk, load_config())
print(result.trajectory.position.tobytes().hex())
print([s["plane"] for s in result.report["surfaces"]])
"""


@pytest.mark.slow
def test_the_result_does_not_depend_on_the_thread_count() -> None:
    # Open3D's segment_plane drew other planes from run to run on two threads, and
    # other ones again on one: sweep_office_clutter mapped at 1.018, 1.036 or 1.052 x
    # the noise floor.
    import os
    import subprocess
    import sys

    out = []
    for threads in ("1", "2", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=threads, OPENBLAS_NUM_THREADS=threads)
        run = subprocess.run(
            [sys.executable, "-c", _SMOOTH_CLUTTER], env=env, capture_output=True, text=True, check=True
        )
        out.append(run.stdout)
    assert len(out[0]) > 1000
    assert out[0] == out[1] == out[2]


@pytest.mark.slow
def test_a_wall_seeded_degrees_off_is_turned_onto_its_rays(monkeypatch, tmp_path) -> None:
    # RANSAC on the blurred first cloud can seed a wall a few degrees off (one did 3.7
    # on sweep_t seed 7); association and solve must turn it onto its rays.
    from slam.evaluate import evaluate_result, load_truth
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    seeded = smoother.initial_planes

    def turned(origin: np.ndarray, direction: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        planes = seeded(origin, direction, ranges).copy()
        points = origin + ranges[:, None] * direction
        near = np.abs(points @ planes[:, :3].T + planes[:, 3]) < 0.05
        wall = int(np.argmax(np.where(np.abs(planes[:, 2]) < 0.5, near.sum(axis=0), -1)))
        a = np.radians(4.0)
        n = (
            np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
            @ planes[wall, :3]
        )
        planes[wall] = np.append(n, -n @ points[near[:, wall]].mean(axis=0))
        return planes

    monkeypatch.setattr(smoother, "initial_planes", turned)
    sim = simulate(load_scenario("sweep_t"), seed=7)
    write_sim(sim, tmp_path)
    result = smoother.run(sim.walk, load_config())
    figures, _ = evaluate_result(result, load_truth(tmp_path, sim.walk.t0_ns), sim.walk)
    assert figures["ratio_to_noise_floor"] < 1.08
    walls = np.array([s["plane"] for s in result.report["surfaces"] if s["label"] == "wall"])
    heading = np.degrees(np.arctan2(walls[:, 1], walls[:, 0]))
    off_square = (heading - heading[0] + 45.0) % 90.0 - 45.0  # the t_shape's walls are square
    assert np.all(np.abs(off_square) < 0.3)


@pytest.mark.slow
def test_a_narrow_return_does_not_bend_the_gyro_scale(tmp_path) -> None:
    # sweep_willow seed 8 took a 0.96 m wide return for a wall landmark: the gyro's z
    # scale came out +1.19 % for a true +0.72 %, the map 1.257 x the noise floor (1.001
    # with that return no landmark).
    from slam.evaluate import evaluate_result, load_truth
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    sim = simulate(load_scenario("sweep_willow"), seed=8)
    write_sim(sim, tmp_path)
    result = smoother.run(sim.walk, load_config())
    figures, _ = evaluate_result(result, load_truth(tmp_path, sim.walk.t0_ns), sim.walk)
    assert figures["ratio_to_noise_floor"] < 1.05
    assert abs(result.report["gyro_scale"][2] - sim.info["gyro_scale"][2]) < 0.002


@pytest.fixture(scope="module")
def clutter_seed_21(tmp_path_factory):
    """sweep_office_clutter seed 21, smoothed: (simulation, truth, result, figures)."""
    from slam.evaluate import evaluate_result, load_truth
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario
    from slam.sim.writer import write_sim

    sim = simulate(load_scenario("sweep_office_clutter"), seed=21)
    folder = tmp_path_factory.mktemp("clutter_s21")
    write_sim(sim, folder)
    truth = load_truth(folder, sim.walk.t0_ns)
    result = smoother.run(sim.walk, load_config())
    return sim, truth, result, evaluate_result(result, truth, sim.walk)[0]


@pytest.mark.slow
def test_outliers_on_a_planes_extension_stay_out_of_the_map(clutter_seed_21) -> None:
    # Seed 21 kept six outliers as wall, 1.5 to 22 m off the walls, where their ranges
    # fell within the gate of a wall's extension: 1.158 x the noise floor (1.034 with
    # rays far from the rest of their plane off it).
    from slam.floorplan import distance
    from slam.result import Label

    _, truth, result, figures = clutter_seed_21
    assert figures["ratio_to_noise_floor"] < 1.05
    on_plane = result.labels != Label.OTHER
    assert distance(truth.plan, result.points[on_plane], truth.boxes)[0].max() < 0.5


@pytest.mark.slow
def test_the_gyro_scale_is_not_pulled_back_by_its_raw_rotations(clutter_seed_21) -> None:
    # The rays placed inside their keyframe intervals and the ImuFactors by the raw gyro
    # held seed 21's z scale +0.20 % off the truth (-0.98 %), yaw error mean 0.121 deg.
    sim, _, result, figures = clutter_seed_21
    assert abs(result.report["gyro_scale"][2] - sim.info["gyro_scale"][2]) < 0.001
    assert figures["trajectory"]["yaw_mean_deg"] < 0.08
