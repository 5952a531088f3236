"""The simulated IMU: exact signals of the motion (ideal), and the profile's statistics."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from slam.sim.kinematics import GRAVITY
from slam.sim.run import simulate
from slam.sim.scenario import Scenario, load_scenario


def _prefix_products(mats: np.ndarray) -> np.ndarray:
    """M0, M0 M1, M0 M1 M2, ... by doubling: log2(N) vectorised passes."""
    out = mats.copy()
    k = 1
    while k < len(out):
        out = np.concatenate([out[:k], out[:-k] @ out[k:]])
        k *= 2
    return out


def _integrate(t, gyro, accel, R0, p0, v0):
    """Strapdown integration of fourth order: Magnus steps for the attitude, with the gyro
    interpolated at the Gauss points, and the world acceleration's spline integrated
    twice for the position."""
    h = np.diff(t)[:, None]
    w = CubicSpline(t, gyro)
    g = np.sqrt(3) / 6
    w1, w2 = w(t[:-1] + h[:, 0] * (0.5 - g)), w(t[:-1] + h[:, 0] * (0.5 + g))
    phi = h / 2 * (w1 + w2) + np.sqrt(3) * h * h / 12 * np.cross(w1, w2)
    R = np.concatenate([R0[None], R0 @ _prefix_products(Rotation.from_rotvec(phi).as_matrix())])
    acc = CubicSpline(t, np.einsum("nij,nj->ni", R, accel) + GRAVITY)
    V, P = acc.antiderivative(1), acc.antiderivative(2)
    dt = (t - t[0])[:, None]
    return R, p0 + v0 * dt + P(t) - P(t[0]) - V(t[0]) * dt


@pytest.mark.parametrize(
    ("name", "t_start"), [("sweep_u", 20.0), ("walk_steps", 8.0), ("walk_stair_down", 6.0)]
)
def test_ideal_imu_integrates_to_the_truth(name, t_start):
    r = simulate(load_scenario(name), ideal=True)
    imu = r.walk.imu
    sel = (imu.t >= t_start) & (imu.t <= t_start + 10.0)
    R_true, p_true = r.truth.rotations()[sel], r.truth.position[sel]
    assert np.ptp(p_true, axis=0).max() > (0.005 if name == "sweep_u" else 5.0)  # it does move
    R, p = _integrate(imu.t[sel], imu.gyro[sel], imu.accel[sel], R_true[0], p_true[0], r.velocity[sel][0])
    angle = np.linalg.norm(Rotation.from_matrix(np.einsum("nji,njk->nik", R_true, R)).as_rotvec(), axis=1)
    assert np.linalg.norm(p - p_true, axis=1).max() < 1e-3
    assert np.degrees(angle.max()) < 0.05


def _allan(x: np.ndarray, dt: float, taus: list[float]) -> np.ndarray:
    """Overlapping Allan deviation per column at each tau."""
    theta = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0) * dt])
    out = []
    for tau in taus:
        m = round(tau / dt)
        d = theta[2 * m :] - 2 * theta[m:-m] + theta[: -2 * m]
        out.append(np.sqrt(np.mean(d * d, axis=0) / (2 * (m * dt) ** 2)))
    return np.array(out)


@pytest.fixture(scope="module")
def still():
    scenario = Scenario.model_validate(
        {
            "name": "still",
            "description": "a long still recording",
            "plan": "u_shape",
            "seed": 11,
            "config": {"lidar_profile": {"rate_hz": 10.0}},
            "motion": {"still_s": 1.0, "phases": [{"kind": "still", "duration_s": 1500.0}]},
        }
    )
    return simulate(scenario)


def test_still_noise_densities_match_the_profile(still):
    ip = still.config.imu_profile
    imu = still.walk.imu
    dt = 1.0 / ip.rate_hz
    f_true = np.einsum("nji,j->ni", still.truth.rotations(), -GRAVITY)
    gyro_err, accel_err = imu.gyro, imu.accel - f_true * still.info["accel_scale"]
    # white noise: the Allan deviation at 1 s is the density (the random walk adds ~2 %)
    for err, density in ((gyro_err, ip.gyro_noise_density), (accel_err, ip.accel_noise_density)):
        measured = _allan(err, dt, [1.0])[0]
        np.testing.assert_allclose(measured, density, rtol=0.15)
        # and per sample: sigma = density * sqrt(rate)
        np.testing.assert_allclose(
            np.std(np.diff(err, axis=0), axis=0) / np.sqrt(2), density / np.sqrt(dt), rtol=0.05
        )


def test_still_bias_and_its_random_walk_match(still):
    ip = still.config.imu_profile
    imu, info = still.walk.imu, still.info
    dt = 1.0 / ip.rate_hz
    # the first seconds average to the true starting bias
    first = imu.t < 10.0
    np.testing.assert_allclose(imu.gyro[first].mean(axis=0), info["gyro_bias_start"], atol=4e-4)
    # the rate random walk dominates at long tau: sigma_A = K sqrt(tau / 3)
    taus = np.array([100.0, 150.0])
    accel_err = imu.accel - np.einsum("nji,j->ni", still.truth.rotations(), -GRAVITY) * info["accel_scale"]
    for err, walk in ((imu.gyro, ip.gyro_bias_random_walk), (accel_err, ip.accel_bias_random_walk)):
        adev = _allan(err, dt, list(taus)).mean(axis=1)
        np.testing.assert_allclose(adev, walk * np.sqrt(taus / 3), rtol=0.35)
    # the bias drifts as the walk says over the whole recording (3 axes, a loose check)
    drift = np.array(info["gyro_bias_end"]) - info["gyro_bias_start"]
    expected = ip.gyro_bias_random_walk * np.sqrt(imu.t[-1])
    assert 0.15 * expected < np.sqrt(np.mean(drift**2)) < 3.0 * expected


def test_initial_bias_override_and_ideal(still):
    r = simulate(load_scenario("demo"))
    assert np.linalg.norm(r.info["gyro_bias_start"]) == pytest.approx(np.radians(0.5))
    # the quantisation leaves every reading a whole number of LSBs
    lsb = r.config.imu_profile.gyro_lsb
    np.testing.assert_allclose(r.walk.imu.gyro / lsb, np.round(r.walk.imu.gyro / lsb), atol=1e-6)
    ideal = simulate(load_scenario("demo"), ideal=True)
    assert not np.any(ideal.info["gyro_bias_start"])
    np.testing.assert_array_equal(ideal.walk.imu.t, ideal.truth.t)  # no jitter
    jitter = r.walk.imu.t - r.truth.t
    assert 0.5 < np.std(jitter) / r.config.imu_profile.timestamp_jitter_s < 1.5


@pytest.mark.slow
def test_ideal_bag_integrates_to_gt_tum(tmp_path):
    """The same through the files alone: the bag's IMU against gt.tum, from the still
    start (zero velocity) into the walk."""
    from click.testing import CliRunner

    from slam.bag import read_walk
    from slam.cli.simulate import command
    from slam.trajectory import read_tum

    res = CliRunner().invoke(command, ["walk_steps", "--out", str(tmp_path), "--ideal"])
    assert res.exit_code == 0, res.output
    scenario = load_scenario("walk_steps")
    walk = read_walk(tmp_path / "walk", scenario.load_config())
    gt = read_tum(tmp_path / "gt.tum", walk.t0_ns)
    sel = walk.imu.t <= walk.imu.t[0] + 10.0
    R_true, p_true = gt.rotations()[sel], gt.position[sel]
    assert np.ptp(p_true[:, 0]) > 5.0
    R, p = _integrate(
        walk.imu.t[sel], walk.imu.gyro[sel], walk.imu.accel[sel], R_true[0], p_true[0], np.zeros(3)
    )
    angle = np.linalg.norm(Rotation.from_matrix(np.einsum("nji,njk->nik", R_true, R)).as_rotvec(), axis=1)
    assert np.linalg.norm(p - p_true, axis=1).max() < 1e-3
    assert np.degrees(angle.max()) < 0.05
