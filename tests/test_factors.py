"""Residuals and Jacobians of the smoother's factors against numerical derivatives."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import A, B, G, L, P, V, W, X

from slam.factors.gyro import GyroFactors
from slam.factors.pivot import pivot_factors, pivot_prior
from slam.factors.plane_prior import LevelPriors, PlanePriors
from slam.factors.range import RangeFactors, RayBundle, expected_range, range_jacobians
from slam.factors.robust import robust_cost, robust_weight
from slam.solve import solve

RNG = np.random.default_rng(7)


def _pose(rng: np.random.Generator) -> gtsam.Pose3:
    return gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(0, 0.5, 3)), rng.normal(0, 0.3, 3))


def _plane(normal: np.ndarray, d: float) -> gtsam.OrientedPlane3:
    return gtsam.OrientedPlane3(gtsam.Unit3(np.asarray(normal, dtype=float)), d)


def _range(pose: gtsam.Pose3, plane: gtsam.OrientedPlane3, a: np.ndarray, c: np.ndarray) -> float:
    coeffs = plane.planeCoefficients()
    R, t = pose.rotation().matrix(), pose.translation()
    return float(expected_range(R[None], t[None], a[None], c[None], coeffs[None, :3], coeffs[3:4])[0])


def _ray(
    rng: np.random.Generator, pose: gtsam.Pose3, plane: gtsam.OrientedPlane3
) -> tuple[np.ndarray, np.ndarray]:
    """A beam origin near the IMU and a direction that meets the plane nearly head on
    (the plane lies on the side of -d n from the origin)."""
    a = rng.normal(0, 0.1, 3)
    toward = -np.sign(plane.distance()) * plane.normal().point3()
    c = pose.rotation().unrotate(toward) + rng.normal(0, 0.2, 3)
    return a, c / np.linalg.norm(c)


def test_expected_range_hits_the_plane() -> None:
    pose = _pose(RNG)
    plane = _plane([0.3, -0.2, 0.9], -2.5)
    a, c = _ray(RNG, pose, plane)
    r = _range(pose, plane, a, c)
    hit = pose.transformFrom(a + r * c)
    coeffs = plane.planeCoefficients()
    assert abs(coeffs[:3] @ hit + coeffs[3]) < 1e-12
    assert r > 0


@pytest.mark.parametrize("seed", range(5))
def test_range_jacobians_match_numerical_derivatives(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pose = _pose(rng)
    plane = _plane(rng.normal(0, 1, 3), rng.uniform(-4, -1))
    a, c = _ray(rng, pose, plane)
    coeffs = plane.planeCoefficients()
    R, t = pose.rotation().matrix(), pose.translation()
    B = plane.normal().basis()
    r, J_pose, J_plane = range_jacobians(
        R[None], t[None], a[None], c[None], coeffs[None, :3], coeffs[3:4], B[None]
    )
    assert r[0] == pytest.approx(_range(pose, plane, a, c), abs=1e-12)
    h = 1e-6
    num_pose = [
        (_range(pose.retract(h * e), plane, a, c) - _range(pose.retract(-h * e), plane, a, c)) / (2 * h)
        for e in np.eye(6)
    ]
    num_plane = [
        (_range(pose, plane.retract(h * e), a, c) - _range(pose, plane.retract(-h * e), a, c)) / (2 * h)
        for e in np.eye(3)
    ]
    np.testing.assert_allclose(J_pose[0], num_pose, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(J_plane[0], num_plane, rtol=1e-5, atol=1e-7)


def _bundle_case(n_rays: int, outlier: bool = False):
    rng = np.random.default_rng(3)
    poses = [_pose(rng) for _ in range(3)]
    planes = [_plane([1, 0.1, 0], -3.0), _plane([0, 0.1, 1], 1.4)]
    keys, plane_keys, origins, dirs, ranges = [], [], [], [], []
    for i in range(n_rays):
        k, j = i % 3, (i // 3) % 2
        a, c = _ray(rng, poses[k], planes[j])
        keys.append(X(k))
        plane_keys.append(L(j))
        origins.append(a)
        dirs.append(c)
        ranges.append(_range(poses[k], planes[j], a, c) + rng.normal(0, 0.01))
    if outlier:
        ranges[0] += 1.0
    values = gtsam.Values()
    for k, pose in enumerate(poses):
        values.insert(X(k), pose)
    for j, plane in enumerate(planes):
        values.insert(L(j), plane)
    rays = RayBundle(
        np.array(keys, dtype=np.int64),
        np.array(origins),
        np.array(dirs),
        np.array(ranges),
        np.full(n_rays, 0.01),
    )
    return rays, np.array(plane_keys, dtype=np.int64), values


def test_range_factors_linearize_to_reweighted_numerical_jacobian() -> None:
    rays, plane_keys, values = _bundle_case(24, outlier=True)
    factors = RangeFactors(rays, plane_keys, "huber", 2.0)
    e = factors.whitened_residuals(values)
    assert abs(e[0]) > 50  # the outlier
    assert factors.error(values) == pytest.approx(np.sum(robust_cost(e, "huber", 2.0)))
    linear = factors.linearize(values)
    assert linear.size() == len(np.unique(np.column_stack([rays.pose_key, plane_keys]), axis=0))
    # The stacked system, A delta - b, against IRLS rows built from numerical derivatives.
    ordering = gtsam.Ordering()
    for key in [X(0), X(1), X(2), L(0), L(1)]:
        ordering.push_back(key)
    A, b = linear.jacobian(ordering)
    w = np.sqrt(robust_weight(e, "huber", 2.0))
    h = 1e-6
    cols = []
    for key, dim in [(X(0), 6), (X(1), 6), (X(2), 6), (L(0), 3), (L(1), 3)]:
        for e_i in np.eye(dim):
            plus, minus = gtsam.Values(values), gtsam.Values(values)
            plus.update(key, _retract_one(values, key, h * e_i))
            minus.update(key, _retract_one(values, key, -h * e_i))
            cols.append((factors.whitened_residuals(plus) - factors.whitened_residuals(minus)) / (2 * h))
    J = np.column_stack(cols) * w[:, None]
    # linear.jacobian orders rows by factor; match rows through the residuals b = -sqrt(w) e.
    rows = [int(np.argmin(np.abs(b - bi))) for bi in -w * e]
    np.testing.assert_allclose(A[rows], J, rtol=1e-4, atol=1e-4)
    assert len(set(rows)) == len(rows)


def _retract_one(values: gtsam.Values, key: int, xi: np.ndarray):
    if len(xi) == 6:
        return values.atPose3(key).retract(xi)
    return values.atOrientedPlane3(key).retract(xi)


def test_robust_loss_caps_the_influence_of_an_outlier() -> None:
    e = np.array([0.5, 2.0, 50.0])
    assert robust_weight(e, "huber", 2.0) == pytest.approx([1.0, 1.0, 0.04])
    assert robust_cost(e, "huber", 2.0) == pytest.approx([0.125, 2.0, 98.0])
    assert robust_weight(e, "cauchy", 2.0)[2] < 0.002
    # The cost's derivative is w * e for both losses.
    h = 1e-6
    for loss in ("huber", "cauchy"):
        d = (robust_cost(e + h, loss, 2.0) - robust_cost(e - h, loss, 2.0)) / (2 * h)
        np.testing.assert_allclose(d, robust_weight(e, loss, 2.0) * e, rtol=1e-6)


def test_pivot_factor_residual_and_jacobians() -> None:
    pivot_in_imu = np.array([-0.12, 0.0, -0.15])
    pose = _pose(RNG)
    world = pose.transformFrom(pivot_in_imu)
    graph = pivot_factors([X(0)], P(0), W(0), 0.01)
    values = gtsam.Values()
    values.insert(X(0), pose)
    values.insert(P(0), pivot_in_imu)
    values.insert(W(0), world)
    assert graph.error(values) == pytest.approx(0.0, abs=1e-20)
    shifted = gtsam.Values(values)
    shifted.update(W(0), world + np.array([0.01, 0.0, 0.0]))
    assert graph.error(shifted) == pytest.approx(0.5, rel=1e-9)  # one sigma
    # Jacobian w.r.t. the pose against a numerical derivative of the residual.
    factor = graph.at(0)
    A, _ = factor.linearize(shifted).jacobian()  # columns in key order: P, X, W
    h = 1e-6
    num = []
    for e in np.eye(6):
        rp = pose.retract(h * e).transformFrom(pivot_in_imu)
        rm = pose.retract(-h * e).transformFrom(pivot_in_imu)
        num.append((rp - rm) / (2 * h) / 0.01)
    np.testing.assert_allclose(A[:, 3:9], np.column_stack(num), rtol=1e-6, atol=1e-6)
    assert pivot_prior(P(0), pivot_in_imu, 0.05).error(values) == pytest.approx(0.0)


def test_plane_prior_residual_and_jacobian() -> None:
    prior = _plane([0, 0, 1], 1.5)
    priors = PlanePriors({L(0): prior}, np.array([0.1, 0.1, 0.5]))
    values = gtsam.Values()
    values.insert(L(0), prior.retract(np.array([0.01, -0.02, 0.1])))
    assert priors.error(values) == pytest.approx(0.5 * (0.1**2 + 0.2**2 + 0.2**2), rel=1e-3)
    A, b = priors.linearize(values).jacobian()
    np.testing.assert_allclose(A, np.diag([10.0, 10.0, 2.0]))
    np.testing.assert_allclose(-b, [0.1, -0.2, 0.2], rtol=1e-3)


def test_lm_loop_recovers_planes_and_poses_from_rays() -> None:
    rays, plane_keys, truth = _bundle_case(300)
    factors = RangeFactors(rays, plane_keys, "huber", 2.0)
    values = gtsam.Values()
    graph = gtsam.NonlinearFactorGraph()
    for k in range(3):
        pose = truth.atPose3(X(k))
        values.insert(X(k), pose.retract(np.array([0.01, -0.01, 0.02, 0.0, 0.0, 0.0])))
        graph.add(gtsam.PriorFactorPose3(X(k), pose, gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
    for j in range(2):
        values.insert(L(j), truth.atOrientedPlane3(L(j)).retract(np.array([0.05, 0.02, 0.1])))
    result = solve(graph, [factors], values, max_iterations=20)
    assert result.failure is None and result.converged
    assert result.final_error < result.initial_error / 100
    assert result.final_error < len(rays)  # about half the rays, whitened
    for j in range(2):
        err = truth.atOrientedPlane3(L(j)).localCoordinates(result.values.atOrientedPlane3(L(j)))
        assert np.all(np.abs(err) < [6e-3, 6e-3, 4e-3])  # from [0.05, 0.02, 0.1]


def test_lm_loop_survives_an_underdetermined_system() -> None:
    rays, plane_keys, truth = _bundle_case(30)
    factors = RangeFactors(rays, plane_keys, "huber", 2.0)
    values = gtsam.Values(truth)
    values.insert(X(9), gtsam.Pose3(gtsam.Rot3.Rz(0.3), np.ones(3)))  # a pose no factor touches
    # Planes and poses free together (no priors): a gauge that no ray fixes.
    result = solve(gtsam.NonlinearFactorGraph(), [factors], values, lambda_exponent=-12)
    assert result.failure is None
    assert result.final_error <= result.initial_error
    assert result.values.atPose3(X(9)).equals(values.atPose3(X(9)), 1e-9)


def _numerical_columns(residuals, values: gtsam.Values, blocks: list[tuple[int, int]], h: float = 1e-6):
    cols = []
    for key, dim in blocks:
        for e_i in np.eye(dim):
            plus, minus = gtsam.Values(values), gtsam.Values(values)
            if dim == 6 and values.exists(key) and key != G(0):
                plus.update(key, values.atPose3(key).retract(h * e_i))
                minus.update(key, values.atPose3(key).retract(-h * e_i))
            elif dim == 3:
                plus.update(key, values.atOrientedPlane3(key).retract(h * e_i))
                minus.update(key, values.atOrientedPlane3(key).retract(-h * e_i))
            else:
                plus.update(key, values.atVector(key) + h * e_i)
                minus.update(key, values.atVector(key) - h * e_i)
            cols.append((residuals(plus) - residuals(minus)).ravel() / (2 * h))
    return np.column_stack(cols)


def test_gyro_factor_residuals_and_jacobians() -> None:
    rng = np.random.default_rng(11)
    poses = [_pose(rng)]
    deltas = []
    for _ in range(3):
        step = gtsam.Rot3.Expmap(rng.normal(0, 0.05, 3))
        deltas.append(step.matrix())
        # The solved rotations differ from the gyro's by a little.
        poses.append(
            gtsam.Pose3(
                poses[-1].rotation() * step * gtsam.Rot3.Expmap(rng.normal(0, 1e-3, 3)), rng.normal(0, 1, 3)
            )
        )
    values = gtsam.Values()
    for k, pose in enumerate(poses):
        values.insert(X(k), pose)
    values.insert(G(0), np.array([0.004, -0.003, 0.006, 1e-4, -2e-4, 3e-4]))
    dt = np.full(3, 0.04)
    factors = GyroFactors(np.array([X(k) for k in range(4)]), G(0), np.array(deltas), dt, np.full(3, 1e-3))
    # The residual vanishes when the solved rotation is the gyro's, scaled and de-biased.
    exact = gtsam.Values()
    exact.insert(X(0), poses[0])
    g = values.atVector(G(0))
    for k, delta in enumerate(deltas):
        theta = gtsam.Rot3.Logmap(gtsam.Rot3(delta))
        truth = gtsam.Rot3.Expmap(theta - g[:3] * theta - dt[k] * g[3:])
        exact.insert(X(k + 1), gtsam.Pose3(exact.atPose3(X(k)).rotation() * truth, np.zeros(3)))
    exact.insert(G(0), g)
    assert np.max(np.abs(factors.whitened_residuals(exact))) < 0.02  # first order in e, db
    ordering = gtsam.Ordering()
    blocks = [(X(k), 6) for k in range(4)] + [(G(0), 6)]
    for key, _ in blocks:
        ordering.push_back(key)
    A, b = factors.linearize(values).jacobian(ordering)
    np.testing.assert_allclose(-b, factors.whitened_residuals(values).ravel(), atol=1e-9)
    J = _numerical_columns(factors.whitened_residuals, values, blocks)
    np.testing.assert_allclose(A, J, atol=2e-3 * np.abs(J).max())


def test_level_priors_residuals_and_jacobians() -> None:
    values = gtsam.Values()
    values.insert(L(0), _plane([0.02, -0.01, 1.0], 1.7))
    values.insert(L(1), _plane([0.99, 0.1, 0.03], -3.0))
    priors = LevelPriors([L(0)], [L(1)], 0.01)
    n0 = values.atOrientedPlane3(L(0)).normal().point3()
    n1 = values.atOrientedPlane3(L(1)).normal().point3()
    assert priors.error(values) == pytest.approx(0.5 * (np.sum(n0[:2] ** 2) + n1[2] ** 2) / 1e-4)
    ordering = gtsam.Ordering()
    for key in (L(0), L(1)):
        ordering.push_back(key)
    A, _ = priors.linearize(values).jacobian(ordering)

    def residuals(v: gtsam.Values) -> np.ndarray:
        a = v.atOrientedPlane3(L(0)).normal().point3()[:2]
        c = v.atOrientedPlane3(L(1)).normal().point3()[2:]
        return np.concatenate([a, c]) / 0.01

    np.testing.assert_allclose(A, _numerical_columns(residuals, values, [(L(0), 3), (L(1), 3)]), atol=1e-5)


def _scaled_imu_problem(scale_error: np.ndarray, divided_by: np.ndarray):
    """A noise-free 12 s head sweep whose accelerometer reads ``1 + scale_error`` times
    the specific force, its samples divided by ``1 + divided_by``; ImuFactors between
    25 Hz keyframes, the true states held by tight priors, the bias by a loose one."""
    from synthetic_imu import sweep_imu

    from slam.config import load_config
    from slam.graph import add_imu_factor, choose_keyframes, imu_params, preintegrate
    from slam.walk import ImuSamples

    config = load_config()
    imu, truth = sweep_imu(config, 12.0, np.zeros(3), noise=False)
    accel = ((imu.accel - truth.accel_bias) * (1.0 + scale_error) + truth.accel_bias) / (1.0 + divided_by)
    imu = ImuSamples(imu.t, imu.gyro, accel)
    keyframes = choose_keyframes(imu, 25.0)
    rate = 1.0 / float(np.median(np.diff(imu.t)))
    velocity = np.gradient(truth.position, axis=0) * rate
    params = imu_params(config)
    bias = gtsam.imuBias.ConstantBias(truth.accel_bias / (1.0 + divided_by), np.zeros(3))
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    tight = gtsam.noiseModel.Isotropic.Sigma(6, 1e-5)
    for k, i in enumerate(keyframes.index):
        pose = gtsam.Pose3(gtsam.Rot3(truth.rotation[i]), truth.position[i])
        values.insert(X(k), pose)
        values.insert(V(k), velocity[i])
        graph.add(gtsam.PriorFactorPose3(X(k), pose, tight))
        graph.add(gtsam.PriorFactorVector(V(k), velocity[i], gtsam.noiseModel.Isotropic.Sigma(3, 1e-5)))
    values.insert(B(0), bias)
    graph.add(gtsam.PriorFactorConstantBias(B(0), bias, gtsam.noiseModel.Isotropic.Sigma(6, 0.1)))
    for k in range(len(keyframes) - 1):
        i0, i1 = keyframes.index[k], keyframes.index[k + 1] + 1
        pim = preintegrate(params, bias, imu.t[i0:i1], imu.accel[i0:i1], imu.gyro[i0:i1])
        add_imu_factor(graph, values, k, 0, pim, gtsam.NavState(), bias)
    return graph, values, imu, keyframes


def test_the_accelerometer_scale_step_recovers_a_scale_error() -> None:
    from slam.factors.accel_scale import interval_forces, scale_step

    truth = np.array([0.006, -0.004, 0.005])
    # The synthetic states are exact only to the finite differences that made them:
    # the step of the unscaled problem (a few 1e-4) is the reference.
    graph, values, imu, keyframes = _scaled_imu_problem(np.zeros(3), np.zeros(3))
    reference, _ = scale_step(graph, [], values, A(0), interval_forces(imu, keyframes), np.zeros(3), 1.0)
    graph, values, imu, keyframes = _scaled_imu_problem(truth, np.zeros(3))
    step, delta = scale_step(graph, [], values, A(0), interval_forces(imu, keyframes), np.zeros(3), 1.0)
    np.testing.assert_allclose(step - reference, truth, atol=5e-5)
    # The states are held by their priors: the scale explains the IMU alone.
    assert np.max(np.abs(delta.at(X(5)))) < 1e-4


def test_the_accelerometer_scale_step_is_nil_once_the_samples_are_rescaled() -> None:
    from slam.factors.accel_scale import interval_forces, scale_step

    truth = np.array([0.006, -0.004, 0.005])
    graph, values, imu, keyframes = _scaled_imu_problem(truth, truth)
    forces = interval_forces(imu, keyframes)
    step, _ = scale_step(graph, [], values, A(0), forces, truth, 1.0)
    graph, values, imu, keyframes = _scaled_imu_problem(np.zeros(3), np.zeros(3))
    reference, _ = scale_step(graph, [], values, A(0), interval_forces(imu, keyframes), np.zeros(3), 1.0)
    assert np.max(np.abs(step - reference)) < 5e-5
    # A prior at 0 pulls the whole scale error back, through the step.
    step, _ = scale_step(graph, [], values, A(0), forces, truth, 1e-4)
    assert np.all(np.sign(step) == -np.sign(truth))
