"""Walking in the graph: the head's translation held by the IMU, the floor and the gait.

The graph is H4's IMU graph (slam.graph: keyframes, ImuFactor with bias blocks, the
start's priors, the head pivot while standing) with, while walking:

- rays to the floor as range factors (slam.factors.range) against floor landmarks: one
  plane per stretch of floor between steps (level, or a ramp's slope along the path);
- the gait priors (slam.factors.walking): speed near the stretch's pace, no sideways
  velocity, and the head's height over the floor under the wearer near the eye height.

The floor is not known in advance. Round 0 takes it as one level plane (the flat floor
until shown otherwise), which already holds the head's height to the floor under it;
every later round places the floor rays with the last solve, segments their heights
along the path (slam.floor_profile: changepoints, steps, ramps), makes one landmark per
stretch between steps and solves again. The steps of a walk are those of the profile
placed with the final trajectory (slam.steps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import gtsam
import numpy as np
from gtsam.symbol_shorthand import E, L, S, V, X
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from slam.activity import moving_mask, standing_intervals
from slam.config import Config
from slam.dead_reckoning import orientations
from slam.factors.plane_prior import LevelPriors, PlanePriors
from slam.factors.range import RangeFactors, pose_arrays
from slam.factors.walking import GaitPriors, HeadHeightPriors
from slam.floor_profile import Footprints, Path, Profile, floor_footprints, segment_index
from slam.floor_profile import segment_profile as segment
from slam.graph import Keyframes, build_imu_graph, choose_keyframes, dead_reckoned_values, gyro_factors
from slam.init import start_up
from slam.keyframe_rays import KeyframeRays, bundle, dense_trajectory, place, tie_rays
from slam.mapper import RayPoints, label_points, ray_points
from slam.result import ProcessResult
from slam.smoother_map import isolated
from slam.solve import SolveResult, solve
from slam.steps import label_step_points, steps_of
from slam.steps import profile as floor_profile
from slam.trajectory import Trajectory
from slam.walk import Walk

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# The standing detector's window (slam.activity) blurs a start or a stop by about a
# second: the head pivot holds only that far inside a standing stretch, and the pace
# prior only this far inside a walking one (it speeds up and slows down there).
STANDING_MARGIN_S = 1.0
GAIT_EDGE_S = 2.0
# Priors on the landmarks that only keep them determined.
PACE_PRIOR = (1.2, 1.0)  # m/s, mean and sigma
EYE_PRIOR = (1.6, 1.0)  # m
FLOOR_PRIOR_SIGMA = np.array([0.3, 0.3, 2.0])  # rad, rad, m
RAMP_NORMAL_SIGMA = 0.02  # rad, a ramp's plane about its fitted slope
# Fitted slopes gentler than this are the trajectory's drift, not a ramp: held level.
# As a ramp landmark (loose about its slope) a drift of a few mm per metre lets the
# head's height ride it, tens of cm over 100 m.
MIN_RAMP_SLOPE = 0.01
INITIAL_PACE_M_S = 1.0
WALK_FRACTION = 0.5  # of the recording spent walking, for the walking graph to take it
# The first floor round takes every floor segment gentler than a clear ramp as level:
# the height of the IMU and gait alone drifts smoothly (slopes of up to 3 % over a few
# metres in its profile), which as ramp landmarks would keep the drift. Held level, the
# floor pulls the drift out; a real ramp (5 % reads 5.5-8 %) is a ramp from the start,
# since held level it would bend the head's height down to the level floor instead.
LEVEL_ROUNDS = 1
FIRST_RAMP_SLOPE = 0.04
# Level floor either side of a stretch with no floor rays (a turn, a wall ahead) is one
# landmark when its two ends are this close in height: as two, the head's height would
# be free to drift between them, by tens of cm over a few turns.
JOIN_ACROSS_GAP_M = 0.02


@dataclass(frozen=True)
class Stretches:
    """The walking stretches: per keyframe, the stretch it walks in (-1: standing)."""

    of_keyframe: I64
    count: int


def shrink_standing(
    standing: list[tuple[float, float]], t_first: float, t_last: float
) -> list[tuple[float, float]]:
    """Standing stretches less ``STANDING_MARGIN_S`` at every end next to walking."""
    out = []
    for t0, t1 in standing:
        a = t0 if t0 <= t_first else t0 + STANDING_MARGIN_S
        b = t1 if t1 >= t_last else t1 - STANDING_MARGIN_S
        if b > a:
            out.append((a, b))
    return out


def walking_stretches(keyframes: Keyframes, standing: list[tuple[float, float]]) -> Stretches:
    standing_mask = np.zeros(len(keyframes), dtype=bool)
    for t0, t1 in standing:
        standing_mask |= (keyframes.t >= t0) & (keyframes.t <= t1)
    starts = np.flatnonzero(np.diff(np.concatenate([[1], standing_mask.astype(np.int8)])) == -1)
    index = np.cumsum(np.isin(np.arange(len(keyframes)), starts)) - 1
    return Stretches(np.where(standing_mask, -1, index).astype(np.int64), len(starts))


def initial_motion(t: F64, rotation: F64, walking: NDArray[np.bool_]) -> tuple[F64, F64]:
    """Positions and velocities at the IMU samples for the first solve: a level walk at
    a nominal pace along the heading while walking, still otherwise. The IMU's own double
    integral would start the solve kilometres off after a minute."""
    heading = rotation[:, :2, 0] / np.maximum(np.linalg.norm(rotation[:, :2, 0], axis=1, keepdims=True), 1e-9)
    dt = float(np.median(np.diff(t)))
    pace = gaussian_filter1d(walking.astype(float), 0.5 / dt) * INITIAL_PACE_M_S
    velocity = np.column_stack([heading * pace[:, None], np.zeros(len(t))])
    position = np.vstack(
        [np.zeros(3), np.cumsum(0.5 * (velocity[1:] + velocity[:-1]) * np.diff(t)[:, None], axis=0)]
    )
    return position, velocity


@dataclass(frozen=True)
class FloorLandmarks:
    """Floor planes (P, 4) and, per floor footprint, its plane; ``level``: which planes
    are held level (the others are ramps)."""

    planes: F64
    plane_of: I64
    level: NDArray[np.bool_]
    group_of_segment: I64


def floor_landmarks(profile: Profile, max_slope: float, min_ramp_slope: float) -> FloorLandmarks:
    """One plane per run of level floor segments between steps, one per segment sloped
    by ``min_ramp_slope`` or more (gentler ones count as level); the rays of segments too steep
    for floor (risers) are on none (-1)."""
    segs, fp = profile.segments, profile.footprints
    segs = [
        replace(g, slope=0.0) if g.is_floor(max_slope) and abs(g.slope) < min_ramp_slope else g for g in segs
    ]
    joined = {c.after for c in profile.changes if not c.is_step}
    changed = {c.after for c in profile.changes}
    group = np.full(len(segs), -1, dtype=np.int64)
    last = -1
    for k, g in enumerate(segs):  # a few segments per walk
        if not g.is_floor(max_slope):
            continue
        previous = next((i for i in range(k - 1, -1, -1) if group[i] >= 0), None)
        same = previous is not None and segs[previous].slope == 0.0 and g.slope == 0.0
        if same and k not in joined:
            # across a gap (a turn, a wall ahead) the floor goes on where it is as high
            a = segs[previous]
            same = k not in changed and abs(g.at(g.s0) - a.at(a.s1)) < JOIN_ACROSS_GAP_M
        last = last if same else last + 1
        group[k] = last
    if last < 0:
        z = float(np.median(fp.z)) if len(fp) else 0.0
        return FloorLandmarks(
            np.array([[0.0, 0.0, 1.0, -z]]),
            np.zeros(len(fp), dtype=np.int64),
            np.ones(1, dtype=bool),
            np.zeros(len(segs), dtype=np.int64),
        )
    plane_of = group[profile.segment_of]
    w = 1.0 / fp.sigma**2
    planes = np.zeros((last + 1, 4))
    level = np.ones(last + 1, dtype=bool)
    for j in range(last + 1):  # each vectorised over its rays
        mine = plane_of == j
        z = float(np.sum(w[mine] * fp.z[mine]) / np.sum(w[mine]))
        planes[j] = [0.0, 0.0, 1.0, -z]
        k = int(np.flatnonzero(group == j)[0])
        if segs[k].slope != 0.0:
            level[j] = False
            planes[j] = _ramp_plane(fp.subset(mine), segs[k].slope, z)
    return FloorLandmarks(planes, plane_of, level, np.maximum.accumulate(np.where(group >= 0, group, 0)))


def _ramp_plane(fp: Footprints, slope: float, z: float) -> F64:
    """The plane rising by ``slope`` along the footprints' travel, through their centre."""
    travel = fp.xy[-1] - fp.xy[0]
    u = travel / max(float(np.linalg.norm(travel)), 1e-9)
    n = np.array([-slope * u[0], -slope * u[1], 1.0])
    n /= np.linalg.norm(n)
    centre = np.array([*fp.xy.mean(axis=0), z])
    return np.array([*n, -float(n @ centre)])


class _Timer:
    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.stages[name] = self.stages.get(name, 0.0) + now - self._t
        self._t = now


def _ray_points(rays: KeyframeRays, origin: F64, direction: F64) -> RayPoints:
    return RayPoints(
        rays.index, rays.t, rays.range, origin, direction, origin + rays.range[:, None] * direction
    )


def _trajectory(values: gtsam.Values, keyframes: Keyframes, pose_keys: I64) -> tuple[Trajectory, F64, F64]:
    R, p = pose_arrays(values, pose_keys)
    return Trajectory.from_rotations(keyframes.t, R, p), R, p


class WalkGraph:
    """The walking graph of one walk, solved round after round (``solve_round``)."""

    def __init__(self, walk: Walk, config: Config) -> None:
        self.walk, self.config = walk, config
        imu = walk.imu
        self.startup = start_up(imu, config)
        pivot = np.array(config.head.pivot_in_imu, dtype=np.float64)
        self.standing = shrink_standing(standing_intervals(imu, pivot), float(imu.t[0]), float(imu.t[-1]))
        self.rotation = orientations(imu, self.startup.rotation, self.startup.gyro_bias)
        self.keyframes = choose_keyframes(imu, config.walking.keyframe_hz)
        self.stretches = walking_stretches(self.keyframes, self.standing)
        walking_imu = (
            np.interp(imu.t, self.keyframes.t, (self.stretches.of_keyframe >= 0).astype(float)) > 0.5
        )
        position, velocity = initial_motion(imu.t, self.rotation, walking_imu)
        self.values = dead_reckoned_values(self.keyframes, self.startup, self.rotation, position, velocity)
        self.builder = build_imu_graph(imu, self.keyframes, config, self.startup, self.values, self.standing)
        self.gyro = gyro_factors(self.keyframes, self.rotation, config)
        self.rays = tie_rays(walk, self.keyframes, self.rotation, config.lidar_profile)
        self.pose_keys = X(0) + np.arange(len(self.keyframes), dtype=np.int64)
        self._add_gait_landmarks()
        self.profile: Profile | None = None
        self.rounds: list[dict[str, Any]] = []

    def _add_gait_landmarks(self) -> None:
        w = self.config.walking
        stretch = self.stretches.of_keyframe
        t = self.keyframes.t
        keep = np.zeros(len(t), dtype=bool)
        for i in range(self.stretches.count):
            ts = t[stretch == i]
            keep |= (stretch == i) & (t >= ts[0] + GAIT_EDGE_S) & (t <= ts[-1] - GAIT_EDGE_S)
            self.values.insert(S(i), np.array([INITIAL_PACE_M_S]))
            self.builder.graph.add(
                gtsam.PriorFactorVector(
                    S(i), np.array([PACE_PRIOR[0]]), gtsam.noiseModel.Isotropic.Sigma(1, PACE_PRIOR[1])
                )
            )
        step = max(1, round(w.keyframe_hz / w.prior_hz))
        self.gait_keyframes = np.flatnonzero(keep)[::step]
        # the head stands over the floor at eye height while standing and through a start
        # or a stop as well, where the pace prior does not hold
        self.head_keyframes = np.arange(0, len(t), step)
        self.values.insert(E(0), np.array([EYE_PRIOR[0]]))
        self.builder.graph.add(
            gtsam.PriorFactorVector(
                E(0), np.array([EYE_PRIOR[0]]), gtsam.noiseModel.Isotropic.Sigma(1, EYE_PRIOR[1])
            )
        )
        k = self.gait_keyframes
        self.gait = GaitPriors(
            self.pose_keys[k],
            V(0) + k.astype(np.int64),
            S(0) + stretch[k],
            w.speed_sigma_m_s,
            w.side_sigma_m_s,
            w.vertical_sigma_m_s,
        )

    def trajectory(self) -> Trajectory:
        return _trajectory(self.values, self.keyframes, self.pose_keys)[0]

    def dense(self) -> Trajectory:
        """The keyframes filled in at every IMU sample as the rays are placed."""
        _, R, p = _trajectory(self.values, self.keyframes, self.pose_keys)
        return dense_trajectory(self.walk.imu.t, self.keyframes, self.rotation, R, p)

    def _floor(self, origin: F64, direction: F64, path: Path) -> tuple[Footprints, FloorLandmarks]:
        lidar = self.config.lidar_profile
        rays = _ray_points(self.rays, origin, direction)
        fp = floor_footprints(rays, path, lidar.sigma, lidar.sigma_per_m, self.config.steps)
        self.profile = segment(fp, path, self.config.steps)
        first = len(self.rounds) <= LEVEL_ROUNDS
        landmarks = floor_landmarks(
            self.profile, self.config.steps.max_slope, FIRST_RAMP_SLOPE if first else MIN_RAMP_SLOPE
        )
        return self.profile.footprints, landmarks

    def solve_gait(self) -> None:
        """The IMU and the gait alone: the first estimate, whose floor is then segmented.
        Its height drifts smoothly (tens of cm in a minute), which the segments' slopes
        take up, while steps stay jumps; a single level floor instead would tilt the
        head to fit every step, and the tilt leaks gravity into the pace."""
        result = solve(
            self.builder.graph, [self.gyro, self.gait], self.values, self.config.smoother.max_iterations
        )
        self.values = result.values
        self._record(result, 0, 0)

    def _record(self, result: SolveResult, floor_rays: int, landmarks: int) -> None:
        self.rounds.append(
            {
                "floor_rays": floor_rays,
                "floor_landmarks": landmarks,
                "iterations": result.iterations,
                "initial_error": round(result.initial_error, 3),
                "final_error": round(result.final_error, 3),
                "failure": result.failure,
            }
        )

    def solve_round(self) -> None:
        """Place the rays with the current estimate, segment the floor, solve."""
        trajectory, R, p = _trajectory(self.values, self.keyframes, self.pose_keys)
        origin_body, direction_body, origin, direction = place(self.rays, R, p)
        path = Path.of(trajectory)
        fp, floor = self._floor(origin, direction, path)
        values = gtsam.Values(self.values)
        priors: dict[int, gtsam.OrientedPlane3] = {}
        for j, plane in enumerate(floor.planes):
            landmark = gtsam.OrientedPlane3(gtsam.Unit3(plane[:3]), float(plane[3]))
            values.insert(L(j), landmark)
            priors[L(j)] = landmark
        select = np.zeros(len(self.rays), dtype=bool)
        select[fp.ray[floor.plane_of >= 0]] = True
        # the factors take the rays in their own order: each footprint's plane by ray
        plane_by_ray = np.full(len(self.rays), -1, dtype=np.int64)
        plane_by_ray[fp.ray] = floor.plane_of
        cfg = self.config
        ranges = RangeFactors(
            bundle(self.rays, select, self.pose_keys, origin_body, direction_body),
            L(0) + plane_by_ray[select],  # symbol keys of one letter are consecutive
            cfg.smoother.robust_loss,
            cfg.smoother.robust_k,
        )
        level = [L(j) for j in np.flatnonzero(floor.level)]
        ramp_sigma = np.array([RAMP_NORMAL_SIGMA, RAMP_NORMAL_SIGMA, FLOOR_PRIOR_SIGMA[2]])
        plane_priors = [
            PlanePriors({k: v for k, v in priors.items() if k in level}, FLOOR_PRIOR_SIGMA),
            PlanePriors({k: v for k, v in priors.items() if k not in level}, ramp_sigma),
            LevelPriors(level, [], np.radians(cfg.walking.level_sigma_deg)),
        ]
        head = self._head_heights(path, trajectory, floor)
        result = solve(
            self.builder.graph,
            [self.gyro, ranges, self.gait, head, *plane_priors],
            values,
            cfg.smoother.max_iterations,
        )
        for j in range(len(floor.planes)):
            result.values.erase(L(j))
        self.values = result.values
        self._record(result, len(fp), len(floor.planes))

    def _head_heights(self, path: Path, trajectory: Trajectory, floor: FloorLandmarks) -> HeadHeightPriors:
        """The head over the floor landmark under it at every prior keyframe."""
        k = self.head_keyframes
        if self.profile is None or not self.profile.segments:
            plane = np.zeros(len(k), dtype=np.int64)
        else:
            s = path.coordinate(self.keyframes.t[k], trajectory.position[k, :2])
            plane = floor.group_of_segment[segment_index(self.profile.segments, s)]
        return HeadHeightPriors(
            self.pose_keys[k],
            L(0) + plane,
            np.full(len(k), E(0), dtype=np.int64),
            self.config.walking.head_height_sigma_m,
        )


def is_walk(walk: Walk) -> bool:
    """A recording that is mostly walking (the activity detector's step band), which
    the walking graph takes; head sweeps while standing are the smoother's."""
    if len(walk.imu) < 100:
        return False
    return float(np.mean(moving_mask(walk.imu))) >= WALK_FRACTION


def estimate(walk: Walk, config: Config) -> tuple[WalkGraph, dict[str, float]]:
    """The walking graph solved: the IMU and the gait, then rounds on the segmented floor."""
    timer = _Timer()
    wg = WalkGraph(walk, config)
    timer.lap("build")
    wg.solve_gait()
    timer.lap("round_0")
    for r in range(config.walking.rounds):
        wg.solve_round()
        timer.lap(f"round_{r + 1}")
    return wg, timer.stages


def run(walk: Walk, config: Config) -> ProcessResult:
    """A walk's trajectory, labelled map and steps from the walking graph."""
    started = time.perf_counter()
    wg, stages = estimate(walk, config)
    dense = wg.dense()
    rays = ray_points(walk, dense)
    prof = floor_profile(walk, dense, config)
    steps = steps_of(prof)
    labels = label_points(rays.point, eye_z=float(np.median(dense.position[:, 2])))
    labels = label_step_points(rays.point, labels, steps, config.steps)
    # the floor the profile kept is structure; any other point with no neighbours is an outlier
    on_floor = np.zeros(len(rays), dtype=bool)
    on_floor[prof.footprints.ray] = True
    keep = ~isolated(rays.point, ~on_floor)
    stages["map"] = time.perf_counter() - started - sum(stages.values())
    report = {
        "method": "smoother (walking)",
        "start_up": wg.startup.describe(),
        "standing_s": [[round(a, 3), round(b, 3)] for a, b in wg.standing],
        "keyframes": len(wg.keyframes),
        "walking_stretches": wg.stretches.count,
        "pace_m_s": [round(float(wg.values.atVector(S(i))[0]), 4) for i in range(wg.stretches.count)],
        "eye_height_m": round(float(wg.values.atVector(E(0))[0]), 4),
        "rounds": wg.rounds,
        "floor_segments": len(prof.segments),
        "steps_detected": len(steps),
        "rays_used": len(rays),
        "outliers_dropped": int(np.sum(~keep)),
        "timings_s": {**stages, "estimate": sum(v for k, v in stages.items() if k != "map")},
    }
    return ProcessResult(
        "smoother", wg.trajectory(), rays.point[keep], rays.t[keep], labels[keep], steps, report
    )
