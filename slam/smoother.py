"""The smoother: a walk's trajectory and map from the IMU and the single beam.

Start-up (gravity, biases), dead reckoning, planes found in the dead-reckoned cloud,
then rounds of: associate rays to planes, solve the whole graph (IMU preintegration,
head pivot while standing, range factors with a per-ray robust loss, plane priors),
look for planes among the rays no plane explains, until the association settles.
After the first round the accelerometer's scale errors are estimated in one joint step
and the samples rescaled and preintegrated again (slam.factors.accel_scale).
A walk it cannot handle gets the paper method's result, marked as such.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any

import gtsam
import numpy as np
from gtsam.symbol_shorthand import A, B, G, L, P, W, X
from numpy.typing import NDArray

from slam import paper, walk_graph
from slam.activity import standing_intervals
from slam.config import Config
from slam.dead_reckoning import dead_reckon, orientations
from slam.errors import ProcessingError
from slam.factors.accel_scale import interval_forces, scale_step
from slam.factors.plane_prior import LevelPriors, PlanePriors
from slam.factors.range import RangeFactors, pose_arrays
from slam.graph import (
    ImuGraph,
    Keyframes,
    build_imu_graph,
    choose_keyframes,
    dead_reckoned_values,
    gyro_factors,
)
from slam.init import StartUp, start_up
from slam.keyframe_rays import KeyframeRays, bundle, dense_trajectory, place, tie_rays
from slam.landmarks import changed_rays, initial_planes, more_planes, refine_association
from slam.mapper import ray_points
from slam.result import Label, ProcessResult
from slam.smoother_map import label_map, range_residuals
from slam.solve import solve
from slam.trajectory import Trajectory
from slam.walk import ImuSamples, Walk

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# The weak prior that keeps a plane landmark determined.
PLANE_PRIOR_SIGMA = np.array([0.3, 0.3, 1.0])  # rad, rad, m
# Floors and ceilings level, walls plumb, to this sigma (a plane seen in a narrow strip
# is held by it; thousands of rays on a ramp outweigh it).
LEVEL_SIGMA_RAD = np.radians(0.5)
# Solves: the IMU alone only needs to be near (it seeds the segmentation); the first
# round converges, later rounds start near their optimum.
IMU_ONLY_ITERATIONS = 2
FIRST_TOLERANCE = 1e-4
LATER_TOLERANCE = 1e-3
LATER_ITERATIONS = 2
# Rounds after which the rays on no plane are searched for new planes.
NEW_PLANE_ROUNDS = 2
# The first round's planes come from the dead-reckoned cloud and hold half the rays:
# the lidar fixes the gyro's scale only through walls seen across wide spans of yaw, and
# on so few it bent it (sweep_office_clutter seed 3: z +0.22 % for -0.25 %, x 1.6 % for
# 0.8 %, 1.16 x the noise floor). It is held where the IMU left it, to this sigma.
FIRST_ROUND_SCALE_SIGMA = 1e-6
# The association has settled when fewer rays than this change plane.
SETTLED_FRACTION = 0.002
# Rounds after which the accelerometer's scale errors are estimated and the samples
# rescaled (slam.factors.accel_scale): its errors tilt the nods and bend the gyro's scale.
# A second step after round 2 (gyro scale free or held) took sweep_willow seed 6's final
# yaw 0.297 -> 0.338 deg and moved no mean by more than 0.02 (seeds 1-8, 7 sweeps).
ACCEL_SCALE_ROUNDS = 1


@dataclass
class _State:
    values: gtsam.Values  # navigation states and calibration, without planes
    planes: F64  # (P, 4)


class _Timer:
    def __init__(self) -> None:
        self.stages: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter()
        yield
        self.stages[name] = self.stages.get(name, 0.0) + time.perf_counter() - t0


def run(walk: Walk, config: Config) -> ProcessResult:
    """The smoother on ``walk``; the paper method's result when the walk defeats it."""
    if walk_graph.is_walk(walk):  # a walk (the virtual cane): the walking graph, slam.walk_graph
        return walk_graph.run(walk, config)
    try:
        return _smooth(walk, config)
    except ProcessingError as exc:
        try:
            result = paper.run(walk, config)
        except ProcessingError as paper_exc:
            raise ProcessingError(f"smoother: {exc}; paper method: {paper_exc}") from None
        result.method = "paper (fallback)"
        result.report["fallback_reason"] = f"smoother: {exc}"
        return result


def _keyframe_poses(values: gtsam.Values, n: int) -> tuple[F64, F64]:
    return pose_arrays(values, np.array([X(k) for k in range(n)], dtype=np.int64))


def _smooth(walk: Walk, config: Config) -> ProcessResult:
    s = config.smoother
    timer = _Timer()
    if len(walk.imu) < 100:
        raise ProcessingError(f"{len(walk.imu)} IMU samples: too few to estimate anything")
    with timer.stage("start_up"):
        startup = start_up(walk.imu, config)
        standing = standing_intervals(walk.imu)
    with timer.stage("dead_reckoning"):
        rotation = orientations(walk.imu, startup.rotation, startup.gyro_bias)
        position, velocity = dead_reckon(
            walk.imu, rotation, startup.accel_bias, np.array(config.head.pivot_in_imu), standing
        )
        keyframes = choose_keyframes(walk.imu, s.batch_keyframe_hz)
    with timer.stage("imu_graph"):
        values = dead_reckoned_values(keyframes, startup, rotation, position, velocity)
        builder = build_imu_graph(walk.imu, keyframes, config, startup, values, standing)
        gyro = gyro_factors(keyframes, rotation, config)
        rays = tie_rays(walk, keyframes, rotation, config.lidar_profile)
    pose_keys = np.array([X(k) for k in range(len(keyframes))], dtype=np.int64)
    imu, accel_scale = walk.imu, np.zeros(3)
    with timer.stage("imu_solve"):
        # The IMU with the head model alone already pins gravity and most of the gyro
        # bias (the pivot ties accelerations to rotations): a sharper cloud to segment.
        imu_only = solve(builder.graph, [gyro], values, IMU_ONLY_ITERATIONS, relative_tolerance=1e-3)
        if imu_only.failure is None:
            values = imu_only.values

    with timer.stage("surfaces"):
        R, p = _keyframe_poses(values, len(keyframes))
        _, _, origin, direction = place(rays, R, p)
        planes = initial_planes(origin, direction, rays.range)
    state = _State(values, planes)
    rounds: list[dict[str, Any]] = []
    plane_of = np.full(len(rays), -1, dtype=np.int64)
    previous_planes = np.zeros((0, 4))
    for _ in range(s.association_rounds):
        with timer.stage("association"):
            R, p = _keyframe_poses(state.values, len(keyframes))
            origin_body, direction_body, origin, direction = place(rays, R, p)
            new_plane_of, state.planes = refine_association(
                origin, direction, rays.range, rays.sigma, state.planes, s.association_gate_m, bool(rounds)
            )
        changed = changed_rays(previous_planes, plane_of, state.planes, new_plane_of)
        plane_of, previous_planes = new_plane_of, state.planes
        if rounds and changed < SETTLED_FRACTION * len(rays):
            rounds[-1]["settled"] = True
            break
        with timer.stage("solve"):
            extra, values = _range_problem(
                state, rays, plane_of, pose_keys, origin_body, direction_body, config
            )
            if rounds:
                graph = builder.graph
                result = solve(graph, [gyro, *extra], values, LATER_ITERATIONS, LATER_TOLERANCE)
            else:
                graph = _scale_held(builder.graph, values)
                result = solve(graph, [gyro, *extra], values, s.max_iterations, FIRST_TOLERANCE)
        if result.failure is not None:
            raise ProcessingError(result.failure)
        solved = result.values
        if len(rounds) < ACCEL_SCALE_ROUNDS:
            with timer.stage("accel_scale"):
                # On the round's own graph: the first holds the gyro's scale.
                step, delta = scale_step(
                    graph,
                    [gyro, *extra],
                    solved,
                    A(0),
                    interval_forces(imu, keyframes),
                    accel_scale,
                    max(config.imu_profile.accel_scale_error, 1e-4),
                )
                accel_scale = accel_scale + step
                imu = replace(imu, accel=walk.imu.accel / (1.0 + accel_scale))
                solved = solved.retract(delta)
                builder = build_imu_graph(
                    imu,
                    keyframes,
                    config,
                    start_up(imu, config),
                    _without_planes(solved, len(state.planes)),
                    standing,
                )
        if rounds:  # the gyro's scale was free in this round's solve
            with timer.stage("gyro_scale"):
                imu, rotation, rays, builder = _gyro_rescaled(
                    walk, imu, solved, len(state.planes), startup, keyframes, standing, config
                )
        state = _State(_without_planes(solved, len(state.planes)), _planes_of(solved, len(state.planes)))
        rounds.append(
            {
                "planes": len(state.planes),
                "rays_associated": int(np.sum(plane_of >= 0)),
                "changed": changed,
                "iterations": result.iterations,
                "initial_error": round(result.initial_error, 3),
                "final_error": round(result.final_error, 3),
            }
        )
        if len(rounds) > NEW_PLANE_ROUNDS:
            continue
        with timer.stage("surfaces"):
            R, p = _keyframe_poses(state.values, len(keyframes))
            _, _, origin, direction = place(rays, R, p)
            state.planes = more_planes(origin, direction, rays.range, state.planes, s.association_gate_m)

    with timer.stage("map"):
        R, p, state.planes = _rule_frame(*_keyframe_poses(state.values, len(keyframes)), state.planes)
        _, _, origin, direction = place(rays, R, p)
        plane_of, state.planes = refine_association(
            origin, direction, rays.range, rays.sigma, state.planes, s.association_gate_m, check_fit=True
        )
        trajectory = Trajectory.from_rotations(keyframes.t, R, p)
        points = ray_points(walk, dense_trajectory(walk.imu.t, keyframes, rotation, R, p))
        residual = range_residuals(origin, direction, rays.range, plane_of, state.planes)
        labels, keep, plane_labels = label_map(
            points.point, points.index, rays.index, plane_of, state.planes, float(np.median(p[:, 2]))
        )
    report = _report(
        config,
        startup,
        standing,
        keyframes,
        state,
        rays,
        plane_of,
        residual,
        plane_labels,
        rounds,
        keep,
        timer,
        accel_scale,
    )
    return ProcessResult("smoother", trajectory, points.point[keep], points.t[keep], labels[keep], [], report)


def _range_problem(
    state: _State,
    rays: KeyframeRays,
    plane_of: I64,
    pose_keys: I64,
    origin_body: F64,
    direction_body: F64,
    config: Config,
) -> tuple[list, gtsam.Values]:
    s = config.smoother
    values = gtsam.Values(state.values)
    priors: dict[int, gtsam.OrientedPlane3] = {}
    horizontal, vertical = [], []
    for j, plane in enumerate(state.planes):
        landmark = gtsam.OrientedPlane3(gtsam.Unit3(plane[:3]), float(plane[3]))
        values.insert(L(j), landmark)
        priors[L(j)] = landmark
        (horizontal if abs(plane[2]) > 0.5 else vertical).append(L(j))
    select = plane_of >= 0
    factors = RangeFactors(
        bundle(rays, select, pose_keys, origin_body, direction_body),
        np.array([L(int(j)) for j in plane_of[select]], dtype=np.int64),
        s.robust_loss,
        s.robust_k,
    )
    extra = [
        factors,
        PlanePriors(priors, PLANE_PRIOR_SIGMA),
        LevelPriors(horizontal, vertical, LEVEL_SIGMA_RAD),
    ]
    return extra, values


def _rule_frame(R: F64, p: F64, planes: F64) -> tuple[F64, F64, F64]:
    """Keyframe rotations R, positions p and planes turned about the vertical through
    the first position so that the first heading (its x projected on the horizontal)
    is 0, the world-frame rule. The gauge prior holds the first rotation about the
    vertical only to first order: the solve's correction of the start-up tilt (a few
    degrees where the accelerometer bias lies across gravity) turned the heading by
    about half their product (sweep_office seed 3: 3.4 and 2.1 deg, -0.063 deg of yaw
    error throughout the walk)."""
    yaw = np.arctan2(R[0, 1, 0], R[0, 0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # about z by -yaw
    normal = planes[:, :3] @ Rz.T
    offset = planes[:, 3] + (planes[:, :3] - normal) @ p[0]  # n' . x' + d' = n . x + d
    return Rz @ R, p[0] + (p - p[0]) @ Rz.T, np.column_stack([normal, offset])


def _gyro_rescaled(
    walk: Walk,
    imu: ImuSamples,
    solved: gtsam.Values,
    n_planes: int,
    startup: StartUp,
    keyframes: Keyframes,
    standing: list[tuple[float, float]],
    config: Config,
) -> tuple[ImuSamples, F64, KeyframeRays, ImuGraph]:
    """The gyro's samples divided by its scale as solved, and what rests on its rotations
    inside the keyframe intervals made again from them: the IMU's rotations, the rays
    placed by them and the ImuFactors (their accelerometer terms turn with them). From
    the raw gyro they pulled the scale back towards 1: by a tenth of the truth over
    sweep_office seeds 1-24 (the z error against the true z scale: slope -0.10),
    sweep_office_clutter seed 21 z +0.20 % off, yaw mean 0.121 deg. The gyro factors keep
    the raw rotations: their scale errors are relative to those."""
    scale = 1.0 + solved.atVector(G(0))[:3]
    imu = replace(imu, gyro=walk.imu.gyro / scale)
    rotation = orientations(imu, startup.rotation, startup.gyro_bias / scale)
    rays = tie_rays(walk, keyframes, rotation, config.lidar_profile)
    builder = build_imu_graph(
        imu, keyframes, config, start_up(imu, config), _without_planes(solved, n_planes), standing
    )
    return imu, rotation, rays, builder


def _scale_held(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> gtsam.NonlinearFactorGraph:
    """``graph`` with the gyro's scale errors held where ``values`` has them (the IMU
    alone put them there) and its bias offset left free."""
    held = gtsam.NonlinearFactorGraph(graph)
    sigmas = np.concatenate([np.full(3, FIRST_ROUND_SCALE_SIGMA), np.full(3, 1e3)])
    held.add(gtsam.PriorFactorVector(G(0), values.atVector(G(0)), gtsam.noiseModel.Diagonal.Sigmas(sigmas)))
    return held


def _planes_of(values: gtsam.Values, n: int) -> F64:
    return np.array([values.atOrientedPlane3(L(j)).planeCoefficients() for j in range(n)]).reshape(-1, 4)


def _without_planes(values: gtsam.Values, n: int) -> gtsam.Values:
    out = gtsam.Values(values)
    for j in range(n):
        out.erase(L(j))
    return out


def _report(
    config: Config,
    startup: StartUp,
    standing: list[tuple[float, float]],
    keyframes: Keyframes,
    state: _State,
    rays: KeyframeRays,
    plane_of: I64,
    residual: F64,
    plane_labels: NDArray[np.int32],
    rounds: list[dict[str, Any]],
    keep: NDArray[np.bool_],
    timer: _Timer,
    accel_scale: F64,
) -> dict[str, Any]:
    values = state.values
    calib = values.atVector(G(0))
    last = len(keyframes) - 1
    bias0, bias1 = (
        values.atConstantBias(B(0)).vector(),
        values.atConstantBias(B(keyframes.block(last))).vector(),
    )
    pivot_world = [
        values.atPoint3(W(i)).round(4).tolist() for i in range(len(standing)) if values.exists(W(i))
    ]
    whitened = residual / rays.sigma
    downweighted = np.abs(whitened) > config.smoother.robust_k
    surfaces = []
    for j, plane in enumerate(state.planes):
        r = residual[plane_of == j]
        surfaces.append(
            {
                "label": Label(int(plane_labels[j])).name.lower(),
                "plane": plane.round(5).tolist(),
                "rays": len(r),
                "rms_m": round(float(np.sqrt(np.mean(r**2))), 5) if len(r) else None,
            }
        )
    timings = dict(timer.stages)
    timings["estimate"] = sum(v for k, v in timer.stages.items() if k != "map")
    return {
        "method": "smoother",
        "start_up": startup.describe(),
        "standing_s": [[round(a, 3), round(b, 3)] for a, b in standing],
        "keyframes": len(keyframes),
        "iterations": sum(r["iterations"] for r in rounds),
        "final_error": rounds[-1]["final_error"] if rounds else None,
        "association_rounds": rounds,
        "gyro_bias_rad_s": {"start": bias0[3:].round(6).tolist(), "end": bias1[3:].round(6).tolist()},
        "accel_bias_m_s2": {"start": bias0[:3].round(5).tolist(), "end": bias1[:3].round(5).tolist()},
        "pivot_in_imu_m": values.atPoint3(P(0)).round(4).tolist(),
        "gyro_scale": (1.0 + calib[:3]).round(5).tolist(),
        "accel_scale": (1.0 + accel_scale).round(5).tolist(),
        "gyro_bias_offset_rad_s": calib[3:].round(6).tolist(),
        "pivot_in_world_m": pivot_world,
        "rays_total": len(rays),
        "rays_used": int(np.sum(plane_of >= 0)),
        "rays_rejected": int(np.sum(plane_of < 0)),
        "rays_downweighted": int(np.sum(downweighted)),
        "outliers_dropped": int(np.sum(~keep)),
        "surfaces": surfaces,
        "timings_s": {k: round(v, 4) for k, v in timings.items()},
    }
