"""The project's claims against real recordings by others (the shared real-data folder).

Every figure asserted here is measured by tools/check_real_imu.py and listed in
docs/real_data.md. Skipped only when the folder is absent (it is at ../shared/data beside
the checkout on the project's machines and in CI).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slam.allan import still_noise
from slam.config import load_config
from slam.datasets import aria, broad, find_data_dir, vqf, xio
from slam.errors import InputError
from slam.init import start_up
from slam.orientation_check import best_lag_s, delayed, tilt_error_deg, window_errors_deg
from slam.sim.head_stats import head_stats
from slam.sim.run import simulate
from slam.sim.scenario import Scenario, load_scenario

DATA = find_data_dir()
REPO = Path(__file__).resolve().parent.parent
needs_data = pytest.mark.skipif(DATA is None, reason="the real-data folder is absent (HULIDAR_DATA)")


@pytest.fixture(scope="module")
def noise():
    return {
        "vqf": still_noise(vqf.read_imu(DATA)[0]),
        "x-io": still_noise(xio.read_imu(DATA)),
        "broad 03": still_noise(broad.read_trial(broad.TRIALS[0], DATA).imu),
    }


@pytest.fixture(scope="module")
def trials():
    return {name: broad.read_trial(name, DATA) for name in broad.TRIALS}


@needs_data
def test_gyro_over_2s_windows_matches_the_optical_rotation(trials):
    slow, fast = trials[broad.TRIALS[0]], trials[broad.TRIALS[1]]
    for trial in (slow, fast):  # the data README's 1.2-1.4 deg: raw gyro, whole trial
        whole = np.ones(len(trial.imu), dtype=bool)
        e = window_errors_deg(trial.imu.t, trial.imu.gyro, np.zeros(3), trial.quat_xyzw, whole, 2.0)
        assert 1.1 < np.median(e) < 1.4
    # in the motion phase of the slow trial, raw: 1.32 deg
    e = window_errors_deg(slow.imu.t, slow.imu.gyro, np.zeros(3), slow.quat_xyzw, slow.movement, 2.0)
    assert len(e) > 200 and np.median(e) < 1.6


@needs_data
def test_the_optical_clock_lags_4_ms_and_that_is_most_of_the_short_window_error(trials):
    config = load_config()
    dt = 1.0 / trials[broad.TRIALS[1]].rate_hz
    for trial in trials.values():
        bias = start_up(trial.imu, config).gyro_bias
        lag, medians = best_lag_s(
            trial.imu.t, trial.imu.gyro, bias, trial.quat_xyzw, trial.movement, np.arange(0, 26) * 0.1 * dt
        )
        assert 3.5e-3 < lag < 4.9e-3
        assert medians.min() < 0.8 < medians[0]
    fast = trials[broad.TRIALS[1]]
    bias = start_up(fast.imu, config).gyro_bias
    lagged = delayed(fast.imu.t, fast.quat_xyzw, 4.2e-3)
    e10 = window_errors_deg(fast.imu.t, fast.imu.gyro, bias, lagged, fast.movement, 10.0)
    e60 = window_errors_deg(fast.imu.t, fast.imu.gyro, bias, lagged, fast.movement, 60.0)
    assert np.median(e10) < 1.0 and np.median(e60) < 3.0  # 0.79 and 2.67 deg


@needs_data
def test_start_up_finds_gravity_and_a_bias_that_holds_to_the_end(trials):
    config = load_config()
    for trial in trials.values():
        su = start_up(trial.imu, config)
        assert su.still is not None and su.still[1] - su.still[0] > 25.0
        first = int(np.flatnonzero(np.isfinite(trial.quat_xyzw).all(axis=1))[0])
        assert tilt_error_deg(su.rotation, trial.quat_xyzw[first]) < 0.3  # 0.05-0.23 deg
        end = trial.imu.t > trial.imu.t[-1] - 20.0  # the trial ends still
        assert not trial.movement[end].any()
        drift = np.degrees(trial.imu.gyro[end].mean(axis=0) - su.gyro_bias)
        assert np.abs(drift).max() < 0.01  # deg/s, after 2-3 minutes of hand motion
        assert 0.2 < np.degrees(np.linalg.norm(su.gyro_bias)) < 0.6


@needs_data
def test_real_noise_densities_and_the_profiles(noise):
    mdps = np.degrees(1e3)
    # the BROAD myon IMU, held still: 6.1 mdps/rtHz and 329 ug/rtHz, within 20 %
    assert 0.8 * 6.1 < noise["broad 03"]["gyro_density"] * mdps < 1.2 * 6.1
    assert 0.8 * 329 < noise["broad 03"]["accel_density"] / 9.80665 * 1e6 < 1.2 * 329
    # the x-io unit: 16.6 mdps/rtHz, the ICM-20948's datasheet 15 is within 20 % of it
    icm = load_config(overrides={"imu_profile": "icm20948"}).imu_profile
    assert noise["x-io"]["gyro_density"] == pytest.approx(icm.gyro_noise_density, rel=0.2)
    # gyro bias random walks: the bias's change between still stretches minutes apart
    # gives 3e-6 (myon) to 2.5e-5 (x-io) rad/s^2/rtHz; the profile's 3e-5 lies between
    # the noisiest unit's drift and the largest walk its Allan deviation allows
    assert noise["x-io"]["gyro_walk_drift"] < icm.gyro_bias_random_walk < noise["x-io"]["gyro_walk_bound"]
    for name in ("vqf", "broad 03"):
        assert noise[name]["gyro_walk_drift"] < 0.3 * icm.gyro_bias_random_walk
    # accelerometer: drift along gravity below the profile's 5e-4 m/s^3/rtHz in every recording
    for f in noise.values():
        assert f["accel_walk_drift"] < 1.5 * icm.accel_bias_random_walk


@needs_data
def test_the_replayed_head_moves_as_the_real_one_and_its_imu_integrates_to_it():
    from scipy.spatial.transform import Rotation
    from test_sim_imu import _integrate

    scenario = load_scenario("walk_aria")
    r = simulate(scenario, ideal=True)
    real = head_stats(aria.head_trajectory(DATA), 0.5, 8.5)
    # the simulator's clock: 1 s still, then the recording eased in (half of ease_s)
    sim = head_stats(r.truth, 2.0, 10.0)
    assert sim.step_hz == pytest.approx(real.step_hz, abs=0.1)
    assert sim.bob_pp_m == pytest.approx(real.bob_pp_m, rel=0.25)
    assert sim.yaw_vs_travel_rms_deg == pytest.approx(real.yaw_vs_travel_rms_deg, rel=0.2)
    assert sim.roll_range_deg == pytest.approx(real.roll_range_deg, rel=0.2)
    imu = r.walk.imu
    sel = (imu.t >= 1.0) & (imu.t <= 11.0)
    R_true, p_true = r.truth.rotations()[sel], r.truth.position[sel]
    R, p = _integrate(imu.t[sel], imu.gyro[sel], imu.accel[sel], R_true[0], p_true[0], r.velocity[sel][0])
    angle = np.linalg.norm(Rotation.from_matrix(np.einsum("nji,njk->nik", R_true, R)).as_rotvec(), axis=1)
    assert np.ptp(p_true[:, :2], axis=0).max() > 3.0
    assert np.linalg.norm(p - p_true, axis=1).max() < 1e-3 and np.degrees(angle.max()) < 0.05
    # the whole walk stays inside its room, and lands there as recorded (unturned)
    assert np.isfinite(r.plan.floor_z(r.truth.position[:, :2])).all()
    recorded = aria.head_trajectory(DATA).position
    yaw0 = np.radians(scenario.load_plan().start[2])  # the world frame's x in the plan
    c, s = np.cos(yaw0), np.sin(yaw0)
    moved = np.array([[c, -s], [s, c]]) @ (r.truth.position[-1, :2] - r.truth.position[0, :2])
    np.testing.assert_allclose(moved, recorded[-1, :2] - recorded[0, :2], atol=0.03)


def test_walk_aria_says_when_the_data_is_absent(tmp_path, monkeypatch):
    monkeypatch.setenv("HULIDAR_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match=r"replay.*real-data folder is absent.*HULIDAR_DATA"):
        simulate(load_scenario("walk_aria"))


@needs_data
@pytest.mark.slow
@pytest.mark.parametrize(
    ("tool", "plan"), [("plan_from_willow.py", "willow_office"), ("plan_from_carmen.py", "intel_lab")]
)
def test_the_committed_plans_are_what_the_tools_make(tmp_path, tool, plan):
    out = tmp_path / f"{plan}.json"
    subprocess.run(
        [sys.executable, str(REPO / "tools" / tool), "--data", str(DATA), "--out", str(out)],
        check=True,
        capture_output=True,
        cwd=REPO,
    )
    assert json.loads(out.read_text()) == json.loads(
        (REPO / "configs" / "plans" / f"{plan}.json").read_text()
    )


@needs_data
def test_a_replay_after_a_sweep_joins_it_without_a_jolt():
    scenario = Scenario.model_validate(
        {
            "name": "sweep_then_replay",
            "description": "a sweep, then the first 5 s of the real walk",
            "plan": "aria_room",
            "motion": {
                "imu_height_m": 1.488,
                "phases": [
                    {"kind": "sweep", "duration_s": 6.0},
                    {"kind": "replay", "end_s": 5.0, "data": str(DATA)},
                ],
            },
        }
    )
    r = simulate(scenario, ideal=True)
    replay = r.info["phases"][1]
    assert replay["kind"] == "replay" and replay["t_end"] - replay["t_start"] == pytest.approx(6.0, abs=0.05)
    t, gyro = r.walk.imu.t, np.linalg.norm(r.walk.imu.gyro, axis=1)
    joint = (t > replay["t_start"] - 0.5) & (t < replay["t_start"] + 1.5)
    later = t > replay["t_start"] + 1.5
    assert gyro[joint].max() < 0.6 < gyro[later].max()  # 0.50 rad/s at the joint, the walk's own 1.1
    assert np.linalg.norm(r.walk.imu.accel[joint], axis=1).max() < 13.0
