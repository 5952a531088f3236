"""The paper's method: gyro integration, the lever arm, h2, and its step detector."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic_walks import GRAVITY, PIVOT, ROOM, sweep_walk

from slam import paper
from slam.config import PaperSettings, load_config
from slam.result import Label, ProcessResult
from slam.trajectory import Trajectory
from slam.walk import ImuSamples


@pytest.fixture(scope="module")
def config():
    return load_config()


def _yaw_error_deg(a: Trajectory, b: Trajectory) -> np.ndarray:
    return np.degrees(np.abs(np.angle(np.exp(1j * (a.yaw() - b.yaw())))))


def test_prefix_product_is_the_sequential_composition():
    rng = np.random.default_rng(3)
    rots = Rotation.from_rotvec(rng.normal(scale=0.3, size=(1000, 3)))
    expected = [rots[0]]
    for r in rots[1:]:
        expected.append(expected[-1] * r)
    got = Rotation.from_quat(paper._prefix_product(rots.as_quat()))
    assert np.max((got.inv() * Rotation.concatenate(expected)).magnitude()) < 1e-12


def test_still_start_gives_gravity_bias_and_zero_yaw(config):
    rng = np.random.default_rng(1)
    tilt = Rotation.from_euler("ZYX", [0.7, 0.2, -0.3])  # yaw is not observable: expect 0
    t = np.arange(0, 2.0, 1 / 400)
    force = np.tile(tilt.inv().apply([0, 0, GRAVITY]), (len(t), 1)) + 0.02 * rng.standard_normal((len(t), 3))
    bias = np.array([0.01, -0.02, 0.008])
    gyro = bias + 0.003 * rng.standard_normal((len(t), 3))
    start = paper.still_start(ImuSamples(t, gyro, force), config)
    assert start.samples > 0.8 * len(t)
    np.testing.assert_allclose(start.gyro_bias, bias, atol=5e-4)
    up = start.rotation @ force.mean(axis=0)
    assert np.degrees(np.arccos(up[2] / np.linalg.norm(up))) < 0.05
    x_axis = start.rotation[:, 0]
    assert abs(np.arctan2(x_axis[1], x_axis[0])) < 1e-9
    assert start.gravity == pytest.approx(GRAVITY, abs=0.01)


def test_ideal_sweep_maps_the_room_exactly(config):
    walk, truth = sweep_walk(30.0)
    result = paper.run(walk, config)
    err = ROOM.distance(result.points)
    print(f"paper, ideal sweep: map error mean {err.mean() * 100:.4f} cm, max {err.max() * 100:.4f} cm")
    assert result.method == "paper"
    assert len(result.points) == len(walk.lidar)
    assert err.mean() < 0.005
    assert _yaw_error_deg(result.trajectory, truth).max() < 0.01
    _, pos = result.trajectory.at(truth.t)
    assert np.abs(pos - truth.position).max() < 1e-3
    assert result.steps == []


def test_noisy_sweep_errors_are_of_the_papers_order(config):
    walk, truth = sweep_walk(
        60.0, gyro_bias=(0.003, -0.004, 0.009), gyro_noise=0.004, range_noise=0.02, seed=5
    )
    result = paper.run(walk, config)
    err = ROOM.distance(result.points)
    yaw = _yaw_error_deg(result.trajectory, truth)
    print(f"paper, noisy sweep: map error mean {err.mean() * 100:.2f} cm, final yaw error {yaw[-1]:.3f} deg")
    assert 0.01 < err.mean() < 0.06  # noise of 2 cm, a few cm of drift at most: the paper's ±3 cm
    assert 0.0 < yaw[-1] < 2.0


def test_tilt_correction_holds_roll_and_pitch_against_a_late_bias(config):
    walk, truth = sweep_walk(60.0)
    late = walk.imu.t > 2.0  # a bias the still start cannot see
    gyro = walk.imu.gyro + np.where(late[:, None], [0.004, -0.004, 0.0], 0.0)
    start = paper.still_start(walk.imu, config)
    lever = paper.lever_arm_acceleration(walk.imu.t, gyro, PIVOT)
    raw = paper.integrate_gyro(walk.imu.t, gyro, start.rotation)
    fixed = paper.tilt_correct(raw, walk.imu.t, walk.imu.accel - lever, start.gravity, config.paper)
    true_up = truth.rotations()[:, 2, :]  # world z in the IMU frame, per sample

    def tilt_deg(rot):
        return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", rot[:, 2, :], true_up), -1, 1)))

    print(
        f"tilt error after 60 s: gyro alone {tilt_deg(raw)[-1]:.2f} deg, "
        f"corrected {tilt_deg(fixed)[-1]:.3f} deg"
    )
    assert tilt_deg(raw)[-1] > 10.0
    # a first-order filter holds a constant bias b at a lag of b * tau, and no further
    lag = np.degrees(np.hypot(0.004, 0.004) * config.paper.tilt_time_constant_s)
    assert tilt_deg(fixed).max() < 1.2 * lag


def test_head_height_follows_a_bob_and_forgets_a_constant_bias():
    t = np.arange(0, 60, 1 / 400)
    amp, f, h = 0.02, 1.8, 1e-3

    def bob(tt):  # from a still start, as a walk begins
        return amp * (1 - np.exp(-((tt / 3) ** 2))) * np.sin(2 * np.pi * f * tt)

    accel = (bob(t + h) - 2 * bob(t) + bob(t - h)) / h**2
    h2 = paper.head_height(t, accel, 0.05)
    rms = np.sqrt(np.mean((h2 - bob(t)) ** 2))
    h2_biased = paper.head_height(t, accel + 0.01, 0.05)
    print(
        f"h2 rms error {rms * 1000:.2f} mm on a 20 mm bob; "
        f"with a 0.01 m/s² bias, at most {np.abs(h2_biased).max():.3f} m"
    )
    assert rms < 0.002
    assert np.abs(h2_biased).max() < 0.05  # the bias's double integral (18 m by the end) is gone


def _profile(edges: list[tuple[float, float]], noise: float, seed: int = 0, duration: float = 12.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration, 1 / 500)
    z = np.full(len(t), -1.6)
    for t_edge, height in edges:
        z[t >= t_edge] += height
    pts = np.column_stack([1.1 * t, np.zeros(len(t)), z + noise * rng.standard_normal(len(t))])
    return t, pts


def test_detector_finds_up_and_down_steps_once_each():
    t, pts = _profile([(4.0, 0.05), (8.0, -0.03)], noise=0.02)
    det = paper.detect_steps(t, pts, PaperSettings())
    assert [s.direction for s in det.steps] == ["up", "down"]
    assert det.steps[0].t == pytest.approx(4.0, abs=0.1)
    assert det.steps[1].t == pytest.approx(8.0, abs=0.1)
    assert det.steps[0].height_m == pytest.approx(0.05, abs=0.006)
    assert det.steps[1].height_m == pytest.approx(0.03, abs=0.006)
    assert det.steps[0].z == pytest.approx(-1.55, abs=0.006)  # the top of the riser
    assert det.steps[1].z == pytest.approx(-1.55, abs=0.006)
    # the paper's s: zero on the starting floor
    assert abs(np.mean(det.s[t < 3.0])) < 0.003
    for k, step in enumerate(det.steps):
        near = det.step_of_ray == k
        assert np.all(np.abs(t[near] - step.t) <= 0.25 + 1e-9) and near.sum() > 200


def test_detector_ignores_noise_and_steps_below_its_threshold():
    t, pts = _profile([(4.0, 0.01)], noise=0.02, seed=2, duration=60.0)
    assert paper.detect_steps(t, pts, PaperSettings()).steps == []


def test_apply_detector_relabels_floor_points_near_steps():
    t, pts = _profile([(4.0, 0.05)], noise=0.005)
    labels = np.full(len(t), Label.FLOOR, dtype=np.int32)
    labels[:10] = Label.WALL
    traj = Trajectory(np.array([0.0, 12.0]), np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))
    result = paper.apply_detector(ProcessResult("x", traj, pts, t, labels), PaperSettings())
    assert len(result.steps) == 1 and result.steps[0].direction == "up"
    up = result.labels == Label.STEP_UP
    assert up.sum() > 100
    assert np.all(np.abs(t[up] - result.steps[0].t) <= 0.25 + 1e-9)
    assert np.all(result.labels[:10] == Label.WALL)
    assert result.report["detector"] == "paper"


@pytest.mark.slow
def test_the_virtual_cane_finds_the_big_steps_of_a_simulated_walk():
    from slam.evaluate import step_errors
    from slam.sim.run import simulate
    from slam.sim.scenario import load_scenario

    sim = simulate(load_scenario("walk_steps"))
    result = paper.run(sim.walk, sim.config)
    big = [s for s in sim.steps if s.height_m >= 0.05]
    figures = step_errors(result.steps, sim.steps, sim.truth)
    print(
        f"paper cane on walk_steps: precision {figures['precision']:.2f}, recall {figures['recall']:.2f}, "
        f"height error {figures['height_error_mean_mm']:.1f} mm, smallest found {figures['smallest_found_m']}"
    )
    big_found = step_errors(result.steps, big, sim.truth)
    assert big_found["recall"] == 1.0  # 5 and 10 cm, up and down
    assert big_found["height_error_mean_mm"] < 40
    assert figures["recall"] > 0.5


def test_a_walk_without_ranges_is_a_clear_error(config):
    from slam.errors import ProcessingError
    from slam.walk import LidarSamples, RangeStatus, Walk

    walk, _ = sweep_walk(3.0)
    n = len(walk.lidar)
    blind = LidarSamples(walk.lidar.t, np.full(n, np.inf), np.full(n, RangeStatus.NO_RETURN, dtype=np.uint8))
    with pytest.raises(ProcessingError, match="nothing to map"):
        paper.run(Walk(walk.imu, blind, walk.calibration, source="blind.bag"), config)


def test_a_walk_without_a_still_start_says_so(config):
    walk, _ = sweep_walk(6.0, still=0.0)
    result = paper.run(walk, config)
    assert result.report["still_start_s"] == 0.0
    assert "no still start" in result.report["warning"]
