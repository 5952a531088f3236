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
    assert figures["outliers_in_map"]["fraction"] < 0.1
    assert result.report["rays_used"] > 0.8 * result.report["rays_total"]
