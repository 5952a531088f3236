"""The designed motions: a still start, sweeps about a fixed pivot that are irregular,
walks that bob at the step frequency with the beam on the floor ahead, and true steps."""

import numpy as np
import pytest
from scipy.signal import find_peaks

from slam.floorplan import Hit
from slam.sim.kinematics import body_rates, euler_matrices
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def sweep():
    return simulate(load_scenario("sweep_u"), ideal=True)


@pytest.fixture(scope="module")
def walk():
    return simulate(load_scenario("walk_steps"), ideal=True)


@pytest.fixture(scope="module")
def loop():
    return simulate(load_scenario("walk_flat_100m"), ideal=True)


def test_body_rates_match_the_rotation_derivative():
    t = np.linspace(0, 2, 2001)
    angles = np.column_stack([np.sin(2 * t), 0.5 * np.cos(3 * t), 0.3 * np.sin(5 * t + 1)])
    rates = np.column_stack([2 * np.cos(2 * t), -1.5 * np.sin(3 * t), 1.5 * np.cos(5 * t + 1)])
    accels = np.column_stack([-4 * np.sin(2 * t), -4.5 * np.cos(3 * t), -7.5 * np.sin(5 * t + 1)])
    omega, alpha = body_rates(angles, rates, accels)
    R = euler_matrices(angles)
    dR = np.gradient(R, t, axis=0)
    skew = np.einsum("nji,njk->nik", R, dR)  # R^T dR/dt = [omega]x
    numeric = np.column_stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]])
    np.testing.assert_allclose(omega[5:-5], numeric[5:-5], atol=1e-5)
    np.testing.assert_allclose(alpha[5:-5], np.gradient(omega, t, axis=0)[5:-5], atol=1e-4)


def test_still_start(sweep):
    imu = sweep.walk.imu
    still = imu.t < 0.9
    assert still.sum() > 300
    np.testing.assert_allclose(imu.gyro[still], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(imu.accel[still], axis=1), 9.80665, atol=1e-9)
    assert np.abs(imu.gyro[imu.t > 2.0]).max() > 1.0


def test_sweep_turns_about_a_fixed_pivot(sweep):
    c = np.array(sweep.info["pivot_in_imu"])
    pivot = sweep.truth.position + sweep.truth.rotations() @ c
    np.testing.assert_allclose(pivot, np.tile(sweep.info["pivot_world_start"], (len(pivot), 1)), atol=1e-9)
    # the IMU itself moves on a sphere about it
    assert np.ptp(sweep.truth.position, axis=0)[:2].max() > 0.15


def test_sweeps_are_irregular_and_mixed(sweep):
    yaw = np.unwrap(sweep.truth.yaw())
    peaks, _ = find_peaks(yaw, prominence=np.radians(30))
    troughs, _ = find_peaks(-yaw, prominence=np.radians(30))
    extremes = np.degrees(np.concatenate([yaw[peaks], -yaw[troughs]]))
    assert len(extremes) > 10
    assert np.std(extremes) > 5.0  # not one fixed amplitude
    gaps = np.diff(np.sort(sweep.truth.t[np.concatenate([peaks, troughs])]))
    assert np.std(gaps) / np.mean(gaps) > 0.2  # not one fixed period
    x_axis = sweep.truth.rotations()[:, :, 0]
    elevation = np.degrees(np.arcsin(x_axis[:, 2]))
    assert elevation.min() < -20 and elevation.max() > 5  # pitch sweeps too


def test_walk_bobs_at_the_step_frequency_with_the_beam_ahead(walk, loop):
    t = loop.truth.t
    speed = np.linalg.norm(loop.velocity[:, :2], axis=1)
    cruising = speed > 0.9 * 1.1
    assert np.median(speed[cruising]) == pytest.approx(1.1, rel=0.05)
    # the neck bobs ~4 cm peak to peak at ~1.9 Hz over the flat floor
    pivot = loop.truth.position + loop.truth.rotations() @ np.array(loop.info["pivot_in_imu"])
    z = (pivot[:, 2] - pivot[0, 2])[cruising]
    assert 0.035 < np.ptp(z) < 0.045
    dt = t[1] - t[0]
    spectrum = np.abs(np.fft.rfft(z * np.hanning(len(z)), 8 * len(z)))
    freq = np.fft.rfftfreq(8 * len(z), dt)
    assert 1.7 < freq[np.argmax(spectrum)] < 2.1
    # the beam's footprint is on the floor 1.5 to 3 m ahead
    lt = walk.lidar_truth
    floor = lt["kind"] == Hit.FLOOR
    hit = lt["origin"] + lt["true_range"][:, None] * lt["direction"]
    ahead = np.linalg.norm(hit[floor, :2] - lt["origin"][floor, :2], axis=1)
    assert floor.mean() > 0.85
    assert 1.5 < np.median(ahead) < 3.0


def test_walk_steps_truth(walk):
    steps = walk.steps
    heights = [0.01, 0.015, 0.02, 0.025, 0.05, 0.10]
    assert [s.direction for s in steps] == ["up", "down"] * 6
    np.testing.assert_allclose([s.height_m for s in steps], np.repeat(heights, 2), atol=1e-9)
    # edges at the risers (plan x = 4, 7, 10, ...; the walk starts at plan x = 1 heading +x)
    edges = 4 + 3 * np.arange(12)
    np.testing.assert_allclose([s.x for s in steps], edges - 1.0, atol=1e-6)
    assert all(abs(s.y) < 1.0 for s in steps)
    floor0 = walk.plan.floor_z(np.zeros((1, 2)))[0]
    np.testing.assert_allclose([s.z - floor0 for s in steps], np.repeat(heights, 2), atol=1e-9)
    assert np.all(np.diff([s.t for s in steps]) > 1.5)


def test_stair_and_ramp_steps():
    stair = simulate(load_scenario("walk_stair_down"), ideal=True)
    assert [(s.direction, round(s.height_m, 3)) for s in stair.steps] == [("down", 0.15), ("down", 0.15)]
    # nodding over the stair from one spot: each edge is one step, however often swept
    nod = simulate(load_scenario("sweep_pitch_stair"), ideal=True)
    assert sorted(round(s.x, 6) for s in nod.steps) == [1.4, 1.7]
    ramp = simulate(load_scenario("walk_ramp"), ideal=True)
    assert ramp.steps == []
    # the head climbs the ramp: 0.5 m more at the end
    assert ramp.truth.position[-1, 2] - ramp.truth.position[0, 2] == pytest.approx(0.5, abs=0.03)


def test_loop_walk_is_about_100_m(loop):
    r = loop
    step = np.linalg.norm(np.diff(r.truth.position[:, :2], axis=0), axis=1)
    assert 95 < step.sum() < 105
    assert np.linalg.norm(r.truth.position[-1, :2] - r.truth.position[0, :2]) < 0.5
    assert abs(np.ptp(r.truth.position[:, 2])) < 0.06  # flat floor: only the bob
