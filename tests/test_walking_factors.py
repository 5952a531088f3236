"""The walking priors: residuals and Jacobians against numerical derivatives, and what
they do in a solve."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import E, L, S, V, X

from slam.factors.plane_prior import PlanePriors
from slam.factors.walking import GaitPriors, HeadHeightPriors, gait_residuals, head_height_residuals
from slam.solve import solve

EPS = 1e-6


def _pose(rng: np.random.Generator) -> gtsam.Pose3:
    return gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(0, 0.6, 3)), rng.normal(0, 2.0, 3))


def _gait(pose: gtsam.Pose3, v: np.ndarray, speed: float, forward: bool = False) -> np.ndarray:
    r, *_ = gait_residuals(pose.rotation().matrix()[None], v[None], np.array([speed]), forward)
    return r[0]


@pytest.mark.parametrize("forward", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_gait_jacobians_match_numerical_derivatives(seed: int, forward: bool) -> None:
    rng = np.random.default_rng(seed)
    pose, v, speed = _pose(rng), rng.normal(0, 1.0, 3), float(rng.uniform(0.5, 1.5))
    _, J_w, J_v, J_s = gait_residuals(pose.rotation().matrix()[None], v[None], np.array([speed]), forward)
    base = _gait(pose, v, speed, forward)

    def turned(j: int) -> gtsam.Pose3:
        return pose.compose(gtsam.Pose3.Expmap(np.r_[EPS * np.eye(3)[j], 0, 0, 0]))

    num_w = np.column_stack([(_gait(turned(j), v, speed, forward) - base) / EPS for j in range(3)])
    num_v = np.column_stack(
        [(_gait(pose, v + EPS * np.eye(3)[j], speed, forward) - base) / EPS for j in range(3)]
    )
    num_s = ((_gait(pose, v, speed + EPS, forward) - base) / EPS)[:, None]
    np.testing.assert_allclose(J_w[0], num_w, atol=1e-5)
    np.testing.assert_allclose(J_v[0], num_v, atol=1e-5)
    np.testing.assert_allclose(J_s[0], num_s, atol=1e-5)


def test_gait_residuals_are_zero_for_walking_straight_at_the_mean_speed() -> None:
    yaw = 0.7
    R = gtsam.Rot3.Ypr(yaw, 0.3, -0.1).matrix()  # pitched and rolled: only the heading counts
    v = 1.2 * np.array([np.cos(yaw), np.sin(yaw), 0.05])
    r, *_ = gait_residuals(R[None], v[None], np.array([1.2]))
    np.testing.assert_allclose(r[0], [0.0, 0.0, 0.06], atol=1e-12)
    r, *_ = gait_residuals(
        R[None], (v + 0.3 * np.array([-np.sin(yaw), np.cos(yaw), 0]))[None], np.array([1.2])
    )
    assert r[0, 1] == pytest.approx(0.3)


def _height(pose: gtsam.Pose3, plane: gtsam.OrientedPlane3, eye: float) -> float:
    c = plane.planeCoefficients()
    R, p = pose.rotation().matrix(), pose.translation()
    r, *_ = head_height_residuals(
        R[None], p[None], c[None, :3], c[3:4], plane.normal().basis()[None], np.array([eye])
    )
    return float(r[0])


@pytest.mark.parametrize("seed", range(6))
def test_head_height_jacobians_match_numerical_derivatives(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pose = _pose(rng)
    plane = gtsam.OrientedPlane3(
        gtsam.Unit3(np.array([0.0, 0.0, 1.0]) + rng.normal(0, 0.1, 3)), -rng.uniform(-2, 0)
    )
    eye = float(rng.uniform(1.5, 1.8))
    c = plane.planeCoefficients()
    R, p = pose.rotation().matrix(), pose.translation()
    _, J_pose, J_plane, J_eye = head_height_residuals(
        R[None], p[None], c[None, :3], c[3:4], plane.normal().basis()[None], np.array([eye])
    )
    base = _height(pose, plane, eye)
    num_pose = [
        (_height(pose.compose(gtsam.Pose3.Expmap(EPS * np.eye(6)[j])), plane, eye) - base) / EPS
        for j in range(6)
    ]
    num_plane = [(_height(pose, plane.retract(EPS * np.eye(3)[j]), eye) - base) / EPS for j in range(3)]
    np.testing.assert_allclose(J_pose[0], num_pose, atol=1e-5)
    np.testing.assert_allclose(J_plane[0], num_plane, atol=1e-5)
    assert J_eye[0, 0] == pytest.approx((_height(pose, plane, eye + EPS) - base) / EPS)


def test_gait_priors_linearise_to_their_jacobians() -> None:
    rng = np.random.default_rng(3)
    values = gtsam.Values()
    for k in range(4):
        values.insert(X(k), gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(0, 0.05, 3)), rng.normal(0, 1, 3)))
        values.insert(V(k), rng.normal(0, 0.05, 3) + np.array([1.0, 0.0, 0.0]))
    values.insert(S(0), np.array([1.1]))
    priors = GaitPriors(
        np.array([X(k) for k in range(4)]),
        np.array([V(k) for k in range(4)]),
        np.full(4, S(0)),
        0.2,
        0.1,
        0.3,
    )
    graph = priors.linearize(values)
    # in the quadratic zone, the linear error at zero equals the nonlinear error
    assert graph.error(gtsam.VectorValues(values.zeroVectors())) == pytest.approx(
        priors.error(values), rel=1e-9
    )
    zeros, delta = values.zeroVectors(), gtsam.VectorValues()
    for key in values.keys():  # noqa: SIM118 (a KeyVector)
        delta.insert(key, zeros.at(key) + (1e-6 if key == S(0) else 0.0))
    nonlinear = priors.error(values.retract(delta)) - priors.error(values)
    assert graph.error(delta) - graph.error(values.zeroVectors()) == pytest.approx(nonlinear, rel=1e-3)


def test_gait_priors_recover_a_pace_from_noisy_velocities() -> None:
    """Velocities held by loose priors around 1.3 m/s along the heading: the stretch's
    speed landmark, started at 0.5, settles at the pace."""
    rng = np.random.default_rng(5)
    values, graph = gtsam.Values(), gtsam.NonlinearFactorGraph()
    n = 50
    for k in range(n):
        yaw = 0.02 * k
        values.insert(X(k), gtsam.Pose3(gtsam.Rot3.Yaw(yaw), np.zeros(3)))
        graph.add(
            gtsam.PriorFactorPose3(X(k), values.atPose3(X(k)), gtsam.noiseModel.Isotropic.Sigma(6, 1e-4))
        )
        v = 1.3 * np.array([np.cos(yaw), np.sin(yaw), 0.0]) + rng.normal(0, 0.05, 3)
        values.insert(V(k), v)
        graph.add(gtsam.PriorFactorVector(V(k), v, gtsam.noiseModel.Isotropic.Sigma(3, 0.05)))
    values.insert(S(0), np.array([0.5]))
    priors = GaitPriors(
        np.array([X(k) for k in range(n)]),
        np.array([V(k) for k in range(n)]),
        np.full(n, S(0)),
        0.1,
        0.1,
        0.3,
    )
    result = solve(graph, [priors], values)
    assert result.values.atVector(S(0))[0] == pytest.approx(1.3, abs=0.03)


def test_head_height_priors_pull_the_head_to_its_eye_height() -> None:
    values, graph = gtsam.Values(), gtsam.NonlinearFactorGraph()
    floor = gtsam.OrientedPlane3(gtsam.Unit3(np.array([0.0, 0.0, 1.0])), 0.15)  # z = -0.15
    values.insert(L(0), floor)
    values.insert(X(0), gtsam.Pose3(gtsam.Rot3(), np.array([0.0, 0.0, 0.3])))
    graph.add(
        gtsam.PriorFactorPose3(
            X(0), values.atPose3(X(0)), gtsam.noiseModel.Diagonal.Sigmas(np.r_[1e-4 * np.ones(5), 10.0])
        )
    )
    values.insert(E(0), np.array([1.7]))
    graph.add(gtsam.PriorFactorVector(E(0), np.array([1.7]), gtsam.noiseModel.Isotropic.Sigma(1, 1e-4)))
    # the floor and the eye height held tight, the head's height free: it moves to them
    prior = HeadHeightPriors(np.array([X(0)]), np.array([L(0)]), np.array([E(0)]), 0.03)
    held = PlanePriors({L(0): floor}, np.array([1e-6, 1e-6, 1e-6]))
    result = solve(graph, [prior, held], values)
    assert result.values.atPose3(X(0)).translation()[2] == pytest.approx(1.7 - 0.15, abs=1e-3)


def test_the_forward_speed_is_not_met_walking_backwards() -> None:
    R = np.eye(3)[None]  # heading along +x
    back = np.array([[-1.2, 0.0, 0.0]])
    r_abs, *_ = gait_residuals(R, back, np.array([1.2]))
    r_fwd, *_ = gait_residuals(R, back, np.array([1.2]), forward=True)
    assert abs(r_abs[0, 0]) < 1e-12  # |v| is met by walking backwards ...
    np.testing.assert_allclose(r_fwd[0, 0], -2.4)  # ... the signed speed is not


def _slowing_walk(share: bool) -> tuple[float, np.ndarray, np.ndarray]:
    """30 keyframes at 1.2 m/s, then 10 slowing to 0.3 m/s, the velocities seen loosely
    (0.3 m/s, as an IMU's drift over seconds); the gait with the speed expected at each
    as its share of the pace, or without. The pace and the slowing keyframes' speeds."""
    values, graph = gtsam.Values(), gtsam.NonlinearFactorGraph()
    speed = np.r_[np.full(30, 1.2), np.linspace(1.2, 0.3, 10)]
    for k, s in enumerate(speed):
        values.insert(X(k), gtsam.Pose3())
        graph.add(gtsam.PriorFactorPose3(X(k), gtsam.Pose3(), gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
        values.insert(V(k), np.array([s, 0.0, 0.0]))
        loose = gtsam.noiseModel.Isotropic.Sigma(3, 0.3)
        graph.add(gtsam.PriorFactorVector(V(k), values.atVector(V(k)), loose))
    values.insert(S(0), np.array([1.0]))
    n = len(speed)
    priors = GaitPriors(
        np.array([X(k) for k in range(n)]),
        np.array([V(k) for k in range(n)]),
        np.full(n, S(0)),
        0.15,
        0.15,
        0.1,
        forward=True,
        share=speed / 1.2 if share else None,
    )
    result = solve(graph, [priors], values)
    v = np.array([result.values.atVector(V(k))[0] for k in range(30, n)])
    return float(result.values.atVector(S(0))[0]), v, speed[30:]


def test_the_gait_with_the_share_of_the_pace_expected_lets_a_walker_slow_to_a_stop() -> None:
    """The stop at the end of sweep_then_walk seed 4 online: the pace held the velocity at
    1.1-1.7 m/s while the wearer slowed from 0.9 to 0.1 m/s. With the speed expected at
    each keyframe as a share of the pace (the step band's power, slam.online.estimator) the
    slowing speeds stand and the pace stays at the walk's."""
    pace, v, truth = _slowing_walk(share=True)
    assert pace == pytest.approx(1.2, abs=0.02)
    assert np.abs(v - truth).max() < 0.02
    pace, v, truth = _slowing_walk(share=False)
    assert np.abs(v - truth).max() > 0.3  # held at the pace: the stop pulled back up


@pytest.mark.parametrize("seed", range(3))
def test_gait_priors_with_a_share_hold_the_speed_at_it_and_linearise_to_their_jacobians(seed: int) -> None:
    rng = np.random.default_rng(seed)
    values = gtsam.Values()
    values.insert(X(0), gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(0, 0.05, 3)), rng.normal(0, 1, 3)))
    values.insert(V(0), rng.normal(0, 0.05, 3) + np.array([0.6, 0.0, 0.0]))
    values.insert(S(0), np.array([1.1]))
    keys = np.array([X(0)]), np.array([V(0)]), np.array([S(0)])
    priors = GaitPriors(*keys, 0.5, 0.5, 0.5, forward=True, share=np.array([0.5]))
    at_half = GaitPriors(*keys, 0.5, 0.5, 0.5, forward=True)
    half = gtsam.Values(values)
    half.update(S(0), np.array([0.55]))
    assert priors.error(values) == pytest.approx(at_half.error(half), rel=1e-12)
    graph = priors.linearize(values)
    step = gtsam.VectorValues()
    for key in values.keys():  # noqa: SIM118 (a KeyVector)
        step.insert(key, values.zeroVectors().at(key) + (1e-6 if key == S(0) else 0.0))
    nonlinear = priors.error(values.retract(step)) - priors.error(values)
    assert graph.error(step) - graph.error(values.zeroVectors()) == pytest.approx(nonlinear, rel=1e-3)
