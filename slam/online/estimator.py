"""The smoother, incrementally: keyframes as the IMU samples arrive, the same factors as
the batch smoother, and GTSAM's incremental fixed-lag smoother.

Per keyframe interval, built by the batch's own functions (slam.graph,
slam.keyframe_rays): the IMU preintegrated (midpoint rule) into one ``ImuFactor`` on the
bias block's state, with the random walk between blocks; the gyro's rotation with its
scale errors (slam.factors.gyro, on ``g 0``); the interval's rays placed in the
keyframe's body frame by the gyro's rotation and the two keyframes' positions, tied to
the planes at the current estimate; the head pivot while standing (C++). The numpy
factors (gyro, range, plane priors, gait) are linearised at the current estimate into
``LinearContainerFactor``s, so that GTSAM never calls back into Python (NOTES-gtsam.md,
"Online without Python callbacks"). Landmarks (planes, the pivot, ``g 0``) have their
timestamps refreshed while in use, or the smoother marginalises them. Planes are found
in the rays that meet none (slam.online.planes) and start with the information of the
points that found them. While walking, the free rays that agree on one offset from a
settled wall are tied to it (PlaneMap.agree), and a wall no plane holds, parallel to a
settled one, is a plane of its own while its rays go on (the wall ahead, AHEAD_FIT_S).

A sensor that goes silent: without lidar the IMU carries on alone; without IMU the
keyframes go on at lidar time, bridged by a constant-rate motion prior, until the IMU
is back. A failed update resets the smoother at the latest good estimate (counted).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, E, G, L, P, S, V, W, X
from numpy.typing import NDArray

from slam.config import Config, OnlineSettings
from slam.factors.gyro import GyroFactors
from slam.factors.plane_prior import AcrossPriors, LevelPriors, PlanePriors
from slam.factors.range import RangeFactors
from slam.factors.walking import GaitPriors, HeadHeightPriors
from slam.graph import (
    BIAS_BLOCK_S,
    GYRO_SHARE,
    PIVOT_STRAY_M,
    ImuGraph,
    Keyframes,
    add_bias_walk,
    add_imu_factor,
    bias_walk_model,
    gyro_factors,
    imu_params,
    pivot_factor,
    preintegrate,
)
from slam.init import start_up
from slam.keyframe_rays import KeyframeRays, bundle, place, tie
from slam.online.floor_slope import FloorSlope
from slam.online.latency import LatencySummary
from slam.online.planes import LEVEL_NORMAL_Z, PlaneMap, PlaneSettings, PlaneTrack
from slam.online.reacquire import reacquire
from slam.online.standing import StandingDetector
from slam.paper import integrate_gyro
from slam.smoother import LEVEL_SIGMA_RAD
from slam.surfaces import LANDMARK_TILT_DEG, associate, tilt_deg
from slam.walk import Calibration, ImuSamples, RangeStatus
from slam.walk_graph import EYE_PRIOR, INITIAL_PACE_M_S, PACE_PRIOR

F64 = NDArray[np.float64]
# The pivot's Huber threshold in sigmas: a walk's first second, taken for standing, moves
# the head tens of sigmas from it.
PIVOT_HUBER_K = 3.0
# A plane is held level or plumb once this many rays have settled it within this tilt.
LEVEL_AFTER_RAYS = 1000
LEVEL_TILT_DEG = 3.0
# The gait from this long into a walking stretch (slam.walk_graph waits GAIT_EDGE_S from
# the true start): the detector finds a walk while it still speeds up, and a pace learned
# then stayed low (walk_flat_100m seed 1: 0.8 against 1.1 m/s, the head metres behind).
ONLINE_GAIT_EDGE_S = 1.0
# ... but at once in a later one: its gait expects the speed the step band's power tells
# (GAIT_POWER_FULL), which follows the speeding up from a corner's stop. Left to the IMU
# for that second, the pace came out 0.06-0.15 m/s high in sweep_then_walk's corridor
# (1.07-1.16 against 1.0-1.02 m/s at 41.5 s, seeds 1-4) and the head 0.6-1 m ahead at
# its end, the floor rays past the end wall (the map there 20-40 cm).
LATER_GAIT_EDGE_S = 0.0
# The floor under the wearer is the floor the beam met nearest the head's position,
# among the last this many keyframe intervals' floor rays (the beam lands 2-3 m ahead).
FLOOR_HISTORY = 1000
# A floor: a level plane (slam.online.planes) this far below the head.
FLOOR_BELOW_M = 0.5
# Only floors are found while walking and this long after: the pool then holds rays of
# the walk, placed along metres of drifting path.
WALK_POOL_S = 10.0
# A ramp's slope about the one it was found with, rad: at slam.walk_graph's 0.02 its rays
# flattened it within a second (the head under it, not rising: walk_ramp seed 1).
RAMP_SLOPE_SIGMA = 0.005
FLOOR_AHEAD_SETTLE_S = 2.0
# The eye height before the floor ahead was found (the estimate lowers it too while it
# keeps the rays of a ramp's foot on the level floor), held again this firmly.
EYE_BEFORE_S = 2.5
EYE_BEFORE_SIGMA_M = 0.01
# A floor found from the floor rays' heights (a step's tread, the first floor too:
# _hold_treads) is held level at once this firmly, then at the walking graph's sigma
# once its rays settle it: free, the short strip of its first rays tilted it 1.6-1.9 deg within
# half a second (walk_steps seed 5, the tread after the 1.5 cm step down), its rays then
# tied the head's along-path position to its slope, and the head slid 1 m ahead in
# 2.5 s at the right velocity (map 25.7 -> 9.4 cm).
TREAD_LEVEL_DEG = 0.25
# ... and the first floor at once this loosely (_hold_treads): at the tread's 0.25 deg,
# walk_steps seed 1's 5 cm and 10 cm steps went unwarned.
FIRST_FLOOR_LEVEL_DEG = 1.0
# The gait expects the speed the step band's power tells, as a share of the pace: the
# power against its median over the walk's last GAIT_POWER_S (once it has GAIT_POWER_MIN_S
# of it), over GAIT_POWER_FULL, at most 1. The power falls with the speed (the bob with
# the stride): at 1.0-1.1 m/s its ratio to the median is 1.00-1.01, sd 0.09-0.12, p5 0.89;
# at 0.8/0.6/0.4/0.2 m/s 0.72/0.53/0.33/0.15 (walk_steps, walk_flat_100m). Held at the
# pace, the estimate walked on at 0.25-0.3 m/s over the wearer into a stop and the window
# slid on with it (sweep_then_walk seed 4 at 46.5-47.8 s: 1.58 m off, now 0.44 m). The
# ratio itself, unscaled, made the pace's noise (walk_steps seed 5's map 19.3 cm, 7.4 so).
GAIT_POWER_S = 10.0
GAIT_POWER_MIN_S = 2.0
GAIT_POWER_FULL = 0.85
# In a turn (where the velocity is held) the power falls further than the speed: its
# ratio 0.37-0.48 at 0.8-1.0 m/s, 0.13-0.22 in a stop at a corner (walk_flat_100m seeds
# 3/6, sweep_then_walk seed 4), so there the ratio is over TURN_POWER_FULL. Over
# GAIT_POWER_FULL it made walk_flat_100m seeds 6/3 97/187 cm; held at the pace through a
# turn into a stop, the head ran on 30 cm past sweep_then_walk's corner (39.8 s).
TURN_POWER_FULL = 0.47
# ... and its sideways velocity this much looser than the gait's, the head's yaw left to
# the gyro (in a turn the head turns ahead of the path). Over the 8 walks with turns
# (walk_flat_100m, sweep_then_walk at their own seeds and 1-3, tools/compare_online.py) the
# online/batch map geomean 1.33 -> 1.16 (walk_flat_100m seed 6 1.67 -> 0.93); with the yaw
# left to the gyro alone 1.23, at a scale of 4 1.35; without the speed held in a turn,
# sweep_then_walk 2.2-2.6.
TURN_SIDE_SCALE = 2.0
# A walking stretch after the first starts at the last one's pace, within this: the
# detector ends a stretch wherever the wearer slows under ~0.3 m/s (a corner), and a pace
# learned afresh from the speeding up after it came out 0.1-0.2 m/s low or high
# (walk_flat_100m seed 1 at 50 s: 0.97 against 1.10 m/s; sweep_then_walk seed 4 at 41 s:
# 1.20 against 1.00, the prior's mean). At 0.05 the pace could not follow a real change
# and a turn's pull on it went into the map (walk_flat_100m seed 1 2.78x the batch,
# 2.17x with none; at 0.15 1.76x). Since the turn hold and the agreement, at 0.15 the
# pace learned the overshoot of the IMU's speed after a corner's stop (sweep_then_walk's
# corridor: 1.04 against 1.01 m/s, seed 4, the head 0.3 m ahead at its end); at 0.08
# walk_flat_100m seed 1 0.95x (1.26x), sweep_then_walk seeds 1-4 1.15-1.37x (1.17-1.41x).
PACE_CARRY_SIGMA_M_S = 0.08
# ... once it is learned over this long of gait (a false walk's is the prior's).
PACE_LEARNED_S = 2.0
# While walking, a wall no sweep has mapped (a corridor's far wall through a door) is a
# plumb plane of its own, fitted to the free rays of the last AHEAD_FIT_S when at least
# AHEAD_RAYS of them lie on one (their offsets' median absolute deviation within
# AHEAD_MAD_M, over AHEAD_HEIGHT_M of height, met head-on), and held only while its rays
# go on (AHEAD_KEEP_S): the ranges to it tell how fast the head nears it, where the gait
# held the pace into the corner's stop (sweep_then_walk seed 4 at 38-40 s: 0.44 m ahead).
# Its direction: the line its points draw on the floor plan, AHEAD_SPREAD_M long (rms)
# or more, else facing the beam.
AHEAD_FIT_S = 0.3
AHEAD_RAYS = 40
AHEAD_MAD_M = 0.02
AHEAD_HEIGHT_M = 0.1
AHEAD_SPREAD_M = 0.05
AHEAD_KEEP_S = 0.2
# ... parallel to a settled wall within this (its normal, held this firmly): the normal a
# third of a second of rays drew was 12-40 deg off the corridor's far wall on
# sweep_then_walk seed 4, and free, it turned under the head's drift.
AHEAD_PARALLEL_DEG = 20.0
AHEAD_NORMAL_SIGMA_RAD = 0.002


def _height_at(model: F64, xy: F64) -> float:
    """The height of a level plane ``n.p + d = 0`` at ``xy``."""
    return float(-(model[3] + model[:2] @ xy) / model[2])


@dataclass
class Counters:
    keyframes: int = 0
    bridged_keyframes: int = 0  # made at lidar time while the IMU was silent
    reacquired: int = 0  # orientations found again on the planes after a long silence
    reacquire_failed: int = 0  # ... or not found (bridged across instead)
    rays_used: int = 0
    rays_unassociated: int = 0
    rays_without_imu: int = 0  # no IMU around them to place them
    nonfinite_imu: int = 0
    recoveries: int = 0
    rebuilds: int = 0  # recoveries that kept the whole window (see _rebuild)
    failures: list[str] = field(default_factory=list)


@dataclass
class FinalKeyframe:
    """A keyframe that has left the active part of the window: its pose and its rays."""

    t: float
    rotation: F64
    position: F64
    ray_t: F64
    points: F64
    plane: NDArray[np.int64]  # track ident per point, -1 none


@dataclass
class _Interval:
    """The rays of keyframe k's interval [t0, t1), tied to it (slam.keyframe_rays)."""

    k: int
    t0: float
    t1: float
    rays: KeyframeRays


@dataclass
class _Ahead:
    """A wall met while walking that no plane holds (AHEAD_FIT_S)."""

    key: int
    model: F64
    last: float


@dataclass
class _Pending:
    """A keyframe inside the window, waiting to be final, with its rays' planes."""

    interval: _Interval
    plane: NDArray[np.int64]


class OnlineEstimator:
    def __init__(
        self,
        config: Config,
        calibration: Calibration,
        settings: OnlineSettings | None = None,
        on_final: Callable[[FinalKeyframe], None] | None = None,
        on_rays: Callable[[F64, F64, NDArray[np.int64], F64], None] | None = None,
    ) -> None:
        """``on_final``: called with each keyframe once it is final; ``on_rays``: with the
        newest rays at the current estimate (times, world points, track per point, IMU
        position) as soon as they are placed (for the step warning)."""
        self.config = config
        self.calibration = calibration
        self.settings = settings or config.online
        self.on_final = on_final
        self.on_rays = on_rays
        self.params = imu_params(config, GYRO_SHARE)
        self._bias_walk = bias_walk_model(config, BIAS_BLOCK_S)
        self._block = 0  # the bias block of the newest keyframe (slam.graph's layout)
        self.planes = PlaneMap(PlaneSettings(gate_m=config.smoother.association_gate_m), L)
        self._slope = FloorSlope()
        self._floor_ahead_t = -np.inf
        self._eyes: deque[tuple[float, float]] = deque()  # (t, eye height) at each discovery
        self.counters = Counters()
        # The wall time of each keyframe's update, summarised in fixed memory; a caller
        # that wants the series (a benchmark's plot) keeps it through ``on_update``.
        self.updates = LatencySummary()
        self.on_update: Callable[[float], None] | None = None
        self.standing = StandingDetector()
        self._lag = self.settings.lag_s
        self._period = 1.0 / self.settings.keyframe_hz
        self._start: list[tuple[int, float, tuple[float, ...]]] | None = []
        self._t_first = np.inf
        self._t_origin = 0.0
        self._imu: list[tuple[float, tuple[float, ...]]] = []  # since the newest keyframe (inclusive)
        self._lidar: deque[tuple[float, float]] = deque()
        self._n_rays = 0  # OK rays taken so far (KeyframeRays.index)
        self._pending: deque[_Pending] = deque()
        self._intervals: deque[_Interval] = deque()
        self._k = -1
        self._t_key = 0.0
        self._t_imu = -np.inf
        self._gyro_hold = np.zeros(3)
        self._stretch = -1
        self._n_stretches = 0
        # slam.graph's pivot, made robust: the start of a walk the detector misses
        # (the head leaving the pivot) must not drag the accelerometer bias along.
        self._pivot_model = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Huber.Create(PIVOT_HUBER_K),
            gtsam.noiseModel.Isotropic.Sigma(3, PIVOT_STRAY_M),
        )
        self._unconfirmed: deque[tuple[int, float]] = deque()  # standing keyframes awaiting their pivot
        self._walk = -1  # the walking stretch (its pace landmark), -1 while standing
        self._n_walks = 0
        self._pace: float | None = None  # the newest walking stretch's pace estimate
        self._walk_start = 0.0
        self._gait_power: deque[tuple[float, float]] = deque()  # (t, step band power) while walking
        self._next_gait = -np.inf
        self._turn_until = -np.inf
        self._next_head = -np.inf
        self._walked_until = -np.inf
        self._floor_xy = np.zeros((0, 2))  # where the beam met a floor track, newest last
        self._floor_track = np.zeros(0, dtype=np.int64)
        self._next_discovery = 0.0
        self._smoother: gtsam.IncrementalFixedLagSmoother | None = None
        self._regain: list[tuple[int, float, tuple[float, ...]]] | None = None  # samples after a long silence
        self._silent_from: tuple[int, int] | None = None  # the keyframe and bias block the IMU last reached
        self.estimate = gtsam.Values()
        self._point_of: gtsam.Values | None = None  # the estimate self._point was copied from
        self._point = gtsam.Values()
        self._treads: set[int] = set()  # the plane keys held level at TREAD_LEVEL_DEG
        self._ahead: _Ahead | None = None

    # ----------------------------------------------------------------- samples in
    def _updated(self, wall_s: float) -> None:
        self.updates.add(wall_s)
        if self.on_update is not None:
            self.on_update(wall_s)

    def add_imu(self, t: float, data: tuple[float, ...]) -> None:
        """One IMU sample (gx gy gz ax ay az), in time order."""
        if not all(np.isfinite(data)):
            self.counters.nonfinite_imu += 1
            return
        if self._start is not None:
            self._gather(0, t, data)
            return
        if self._regain is not None:
            self._regain.append((0, t, data))
            if t - self._regain[0][1] >= self.settings.reacquire_s:
                self._reacquire()
            return
        if t - self._t_imu > self.settings.imu_gap_s:
            self._resume_imu(t, data)
            if self._regain is not None:
                return
        self._t_imu = t
        self._imu.append((t, data))
        if t - self._t_key >= self._period - 1e-6:
            self._keyframe()

    def add_lidar(self, t: float, data: tuple[float, ...]) -> None:
        """One lidar sample (range, status), in time order."""
        if self._start is not None:
            self._gather(1, t, data)
            return
        if self._regain is not None:
            self._regain.append((1, t, data))
            return
        silent = t - self._t_imu - self.settings.imu_gap_s
        if silent > self.settings.bridge_max_s:  # beyond the bridge: no pose to place it with
            self.counters.rays_without_imu += int(data[1]) == RangeStatus.OK
            return
        if int(data[1]) == RangeStatus.OK:
            self._lidar.append((t, data[0]))
        if silent > 0 and t - self._t_key >= self._period:
            self._bridge(t)

    # ----------------------------------------------------------------- start-up
    def _gather(self, kind: int, t: float, data: tuple[float, ...]) -> None:
        assert self._start is not None
        self._start.append((kind, t, data))
        if kind == 0:
            self._t_first = min(self._t_first, t)
        if kind != 0 or t - self._t_first < self.settings.startup_s:
            return
        buffered, self._start = self._start, None
        imu = [s for s in buffered if s[0] == 0]
        self._initialise(imu)
        for kind_, t_, data_ in buffered:
            if t_ > imu[0][1]:
                (self.add_imu if kind_ == 0 else self.add_lidar)(t_, data_)
            elif kind_ == 1 and t_ == imu[0][1]:
                self.add_lidar(t_, data_)

    def _initialise(self, imu: list[tuple[int, float, tuple[float, ...]]]) -> None:
        t = np.array([s[1] for s in imu])
        rows = np.array([s[2] for s in imu])
        samples = ImuSamples(t, rows[:, :3], rows[:, 3:])
        self.startup = start_up(samples, self.config)
        builder = ImuGraph(samples, Keyframes(np.array([0]), t[:1]), self.config, self.startup)
        values = gtsam.Values()
        values.insert(X(0), gtsam.Pose3(gtsam.Rot3(self.startup.rotation), np.zeros(3)))
        values.insert(V(0), np.zeros(3))
        values.insert(B(0), gtsam.imuBias.ConstantBias(self.startup.accel_bias, self.startup.gyro_bias))
        builder.add_start(values)
        self.standing = StandingDetector(
            1.0 / float(np.median(np.diff(t))), pivot_in_imu=np.array(self.config.head.pivot_in_imu)
        )
        self.standing.reset(float(np.linalg.norm(rows[:, 3:], axis=1).mean()))
        self._smoother = self._new_smoother()
        self._k, self._t_key, self._t_imu = 0, float(t[0]), float(t[0])
        self._t_origin, self._block = float(t[0]), 0
        self._imu = [(float(t[0]), tuple(rows[0]))]
        stamps = {int(key): float(t[0]) for key in values.keys()}  # noqa: SIM118 (a KeyVector)
        self._update(builder.graph, values, stamps)
        self._next_discovery = float(t[0]) + self.settings.discover_every_s

    def _new_smoother(self) -> gtsam.IncrementalFixedLagSmoother:
        params = gtsam.ISAM2Params()
        params.setFactorization(self.settings.factorization)
        # Marginalised factors leave empty slots that iSAM2 otherwise never reuses: an
        # IMU-only replay's update grew from 1.3 ms to 14 ms (p50) over 10 minutes.
        params.findUnusedFactorSlots = True
        return gtsam.IncrementalFixedLagSmoother(self._lag, params)

    # ----------------------------------------------------------------- keyframes
    def _keyframe(self) -> None:
        wall = time.perf_counter()
        k = self._k
        t = np.array([s[0] for s in self._imu])
        rows = np.array([s[1] for s in self._imu])
        bias = self.estimate.atConstantBias(B(self._block))
        pim = preintegrate(self.params, bias, t, rows[:, 3:], rows[:, :3])
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        start = gtsam.NavState(self.estimate.atPose3(X(k)), self.estimate.atVector(V(k)))
        add_imu_factor(graph, values, k, self._block, pim, start, bias)
        rate = rows[:, :3] - bias.gyroscope()
        rotation = integrate_gyro(t, rate, np.eye(3))
        interval = Keyframes(np.array([0, len(t) - 1]), t[[0, -1]])
        self._gyro_hold = rate[-1]
        stand = self.standing.add(t[1:], rate[1:], rows[1:, 3:])
        self._add_gyro(graph, values, gyro_factors(interval, rotation, self.config, first=k), not stand)
        self._finish_interval(graph, values, t, rotation, stand)
        self._imu = [self._imu[-1]]
        self._updated(time.perf_counter() - wall)

    def _add_gyro(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, gyro: GyroFactors, walking: bool
    ) -> None:
        """The interval's gyro factor, linearised; while walking with the calibration held
        at its estimate: no walls then tell its scale from the gait's turns, and free, it
        swung to 1.2 % on walk_stair_down and took the pose 4.9 m off (1.4 m held)."""
        if not walking:
            self._add_linear(graph, values, gyro)
            return
        point = self._linearisation_point(values)
        linear = gyro.linearize(point)
        for i in range(linear.size()):
            factor = linear.at(i)
            A, b = factor.jacobian()
            k0, k1, _ = factor.keys()  # the two poses (6 columns each), then g 0
            held = gtsam.JacobianFactor(k0, A[:, :6], k1, A[:, 6:12], b, gtsam.noiseModel.Unit.Create(len(b)))
            graph.add(gtsam.LinearContainerFactor(held, point))

    def _bridge(self, t_new: float) -> None:
        """A keyframe at lidar time while the IMU is silent: a constant-rate motion prior
        (the last turn rate and velocity held) with room for what the head really did."""
        wall = time.perf_counter()
        k = self._k
        if self._silent_from is None:
            self._silent_from = (k, self._block)
        dt = t_new - self._t_key
        pose, vel = self.estimate.atPose3(X(k)), self.estimate.atVector(V(k))
        v_body = pose.rotation().unrotate(vel)
        step = gtsam.Pose3(gtsam.Rot3.Expmap(self._gyro_hold * dt), v_body * dt)
        rot_s, vel_s = (s * np.sqrt(dt) for s in self.settings.bridge_rate_sigma)
        graph = gtsam.NonlinearFactorGraph()
        noise = gtsam.noiseModel.Diagonal.Sigmas(
            np.r_[np.full(3, rot_s * dt + 1e-3), np.full(3, vel_s * dt + 1e-3)]
        )
        graph.add(gtsam.BetweenFactorPose3(X(k), X(k + 1), step, noise))
        graph.add(
            gtsam.BetweenFactorVector(V(k), V(k + 1), np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, vel_s))
        )
        values = gtsam.Values()
        values.insert(X(k + 1), pose.compose(step))
        values.insert(V(k + 1), vel)
        t = np.array([self._t_key, t_new])
        rotation = np.stack([np.eye(3), step.rotation().matrix()])
        self._finish_interval(graph, values, t, rotation, None)
        self.counters.bridged_keyframes += 1
        self._updated(time.perf_counter() - wall)

    def _resume_imu(self, t: float, data: tuple[float, ...]) -> None:
        """The IMU is back after a silence: the interval since the last keyframe is
        bridged, and the new sample starts the next one; after a long silence, the
        samples wait for the orientation to be found again."""
        if t - self._t_imu > self.settings.imu_gap_s + self.settings.bridge_max_s and self._regain is None:
            self._regain, self._silent_from = [(0, t, data)], None
            return
        if t - self._t_key > 1e-6:
            self._bridge(t)
        self._across_silence(t, data)
        self._imu = []
        self.standing.reset(float(np.linalg.norm(data[3:])))

    def _across_silence(self, t: float, data: tuple[float, ...]) -> None:
        """The IMU from the last keyframe it reached to the one at the sample it is back
        with, the silence integrated across on the samples either side (the midpoint
        rule), while both are in the window. The bridge's held turn rate alone leaves the
        map off for the rest of the walk: the 0.4 s silence of tests/test_online_silence.py
        1.8 cm without this factor, 0.95 with it (none lost: 0.68)."""
        silent_from, self._silent_from = self._silent_from, None
        if silent_from is None or not self._imu:
            return
        k0, block = silent_from
        if not (self.estimate.exists(X(k0)) and self.estimate.exists(B(block))):
            return  # marginalised: the bridge stands alone
        wall = time.perf_counter()
        t_s = np.array([s[0] for s in self._imu] + [t])
        rows = np.array([s[1] for s in self._imu] + [data])
        pim = preintegrate(self.params, self.estimate.atConstantBias(B(block)), t_s, rows[:, 3:], rows[:, :3])
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.ImuFactor(X(k0), V(k0), X(self._k), V(self._k), B(block), pim))
        self._update(graph, gtsam.Values(), {})
        self._updated(time.perf_counter() - wall)

    def _reacquire(self) -> None:
        """The orientation at the first sample after a long silence, from the planes: the
        smoother restarts there (as after a failed update) and the held samples follow."""
        held, self._regain = self._regain or [], None
        imu = np.array([(t, *d) for kind, t, d in held if kind == 0])
        rays = np.array([(t, d[0]) for kind, t, d in held if kind == 1 and int(d[1]) == RangeStatus.OK])
        k = self._k
        pose, bias = self.estimate.atPose3(X(k)), self.imu_bias()
        pivot = self.estimate.atPoint3(P(0))
        stretch = W(self._stretch) if self._stretch >= 0 else None
        if stretch is not None and self.estimate.exists(stretch):
            pivot_world = self.estimate.atPoint3(stretch)
        else:
            pivot_world = pose.transformFrom(pivot)
        known = [tr.model for tr in self.planes.tracks if tr.alias < 0 and not tr.dropped]
        rate, force = imu[:, 1:4] - bias.gyroscope(), imu[:, 4:7] - bias.accelerometer()
        R = pose.rotation().matrix()
        found = reacquire(
            imu[:, 0],
            rate,
            force,
            rays[:, 0] if len(rays) else np.zeros(0),
            rays[:, 1] if len(rays) else np.zeros(0),
            self.calibration,
            np.array(known).reshape(-1, 4),
            pivot_world,
            pivot,
            float(np.arctan2(R[1, 0], R[0, 0])),
        )
        t0 = float(imu[0, 0])
        if found is None:
            self.counters.reacquire_failed += 1
            if t0 - self._t_key > 1e-6:  # bridged across, as after a short silence
                self._bridge(t0)
            self._imu = []
            self.standing.reset(float(np.linalg.norm(force[0])))
        else:
            self.counters.reacquired += 1
            rot = gtsam.Rot3(found.rotation)
            values = gtsam.Values()
            values.insert(X(k + 1), gtsam.Pose3(rot, pivot_world - found.rotation @ pivot))
            values.insert(V(k + 1), found.rotation @ np.cross(rate[0], -pivot))
            self._k, self._t_key = k + 1, t0
            self._recover(values, {})
            self._imu, self._lidar = [], deque()
            self.standing.reset(float(np.linalg.norm(force[0])))
        self._t_imu, self._silent_from = t0, None
        self._imu.append((t0, held[0][2]))
        for kind, t, data in held[1:]:
            (self.add_imu if kind == 0 else self.add_lidar)(t, data)

    def _finish_interval(
        self,
        graph: gtsam.NonlinearFactorGraph,
        values: gtsam.Values,
        imu_t: F64,
        rotation: F64,
        standing: bool | None,
    ) -> None:
        """The rays of the interval (``rotation``: the gyro's at ``imu_t`` since the
        keyframe), the pivot, new planes, then the update."""
        k, t1 = self._k, float(imu_t[-1])
        block = int((t1 - self._t_origin) // BIAS_BLOCK_S)
        bias = self.estimate.atConstantBias(B(self._block))
        add_bias_walk(graph, values, self._block, block, bias, self._bias_walk)
        # Rays wait ray_delay_s: tied and linearised (frozen) at a keyframe estimate
        # that the IMU and the next rays have already refined, not at its prediction.
        self._intervals.append(self._take_rays(k, imu_t, rotation))
        while self._intervals and self._intervals[0].t0 <= t1 - self.settings.ray_delay_s:
            self._pending.append(self._add_rays(graph, values, self._intervals.popleft()))
        if standing is not None:
            self._add_motion_priors(graph, values, k + 1, standing, t1)
        if t1 >= self._next_discovery:
            self._discover(graph, values, t1)
            self._next_discovery = t1 + self.settings.discover_every_s
        stamps = {X(k + 1): t1, V(k + 1): t1, B(block): t1, P(0): t1, G(0): t1}
        if self._stretch >= 0:
            stamps[W(self._stretch)] = t1
        if self._walk >= 0:
            stamps[S(self._walk)] = t1
        if self.estimate.exists(E(0)) or values.exists(E(0)):
            stamps[E(0)] = t1
        for tr in self.planes.tracks:
            if tr.active:
                stamps[tr.key] = t1
        if self._ahead is not None:
            stamps[self._ahead.key] = t1
        self._k, self._t_key, self._block = k + 1, t1, block
        self.counters.keyframes += 1
        self._update(graph, values, stamps)
        self._finalise(t1 - self.settings.finalise_after_s)

    # ----------------------------------------------------------------- lidar
    def _take_rays(self, k: int, imu_t: F64, rotation: F64) -> _Interval:
        """The OK rays of the interval starting at keyframe k, tied to it by the gyro's
        rotation at its IMU samples (slam.keyframe_rays, as the batch ties them)."""
        t0, t1 = float(imu_t[0]), float(imu_t[-1])
        lidar = self._lidar
        while lidar and lidar[0][0] < t0:
            lidar.popleft()
            self.counters.rays_without_imu += 1
        rays = []
        while lidar and lidar[0][0] < t1:
            rays.append(lidar.popleft())
        ray_t = np.array([r[0] for r in rays])
        rng = np.array([r[1] for r in rays])
        index = np.arange(self._n_rays, self._n_rays + len(rays), dtype=np.int64)
        self._n_rays += len(rays)
        keyframes = Keyframes(np.array([0, len(imu_t) - 1]), imu_t[[0, -1]])
        tied = tie(index, ray_t, rng, imu_t, rotation, keyframes, self.calibration, self.config.lidar_profile)
        return _Interval(k, t0, t1, tied)

    def _poses(self, iv: _Interval) -> tuple[F64, F64]:
        """Rotations (2, 3, 3) and positions (2, 3) of the interval's keyframes at the
        current estimate; the end keyframe, when a reset lost it, at keyframe k's
        velocity (slam.keyframe_rays.place uses only its position)."""
        pose = self.estimate.atPose3(X(iv.k))
        R, p = pose.rotation().matrix(), pose.translation()
        end = X(iv.k + 1)
        if self.estimate.exists(end):
            p1 = self.estimate.atPose3(end).translation()
        else:
            p1 = p + self.estimate.atVector(V(iv.k)) * (iv.t1 - iv.t0)
        return np.stack([R, R]), np.stack([p, p1])

    def _add_rays(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, iv: _Interval) -> _Pending:
        """Factors of an interval's rays, placed and tied to the planes at the current
        estimate of its keyframes; its map record."""
        rays, k = iv.rays, iv.k
        if not len(rays):
            return _Pending(iv, np.zeros(0, dtype=np.int64))
        R, p = self._poses(iv)
        origin_body, direction_body, o_w, d_w = place(rays, R, p)
        rng = rays.range
        points = o_w + rng[:, None] * d_w
        which = self.planes.associate(o_w, d_w, rng)
        if self._walk >= 0:
            which = self._agree(iv, o_w, d_w, which)
        self._add_ahead(graph, values, iv, o_w, d_w, which)
        self._activate_returning(which, graph, values)
        self._remember_floor(which, points, float(p[0, 2]))
        self._watch_slope(iv.t1, which, points, p[0])
        self.planes.observe(which, o_w, points, iv.t1, float(p[0, 2]))
        free = which < 0
        self.planes.pool(rays.t[free], o_w[free], d_w[free], rng[free])
        self.counters.rays_unassociated += int(free.sum())
        record = _Pending(iv, which)
        if self.on_rays is not None:
            self.on_rays(rays.t, points, which, p[0])
        use = ~free
        if not np.any(use):
            return record
        keys = np.array([self.planes.tracks[j].key for j in which[use]], dtype=np.int64)
        pose_keys = np.array([X(k), X(k + 1)], dtype=np.int64)
        s = self.config.smoother
        ray_bundle = bundle(rays, use, pose_keys, origin_body, direction_body)
        self._add_linear(graph, values, RangeFactors(ray_bundle, keys, s.robust_loss, s.robust_k))
        self.counters.rays_used += int(use.sum())
        return record

    def _recent(self, since: float) -> list[_Pending]:
        """The keyframes in the window whose intervals end after ``since``, with rays."""
        return [kf for kf in self._pending if kf.interval.t1 > since and len(kf.interval.rays)]

    def _agree(
        self, iv: _Interval, origin: F64, direction: F64, which: NDArray[np.int64]
    ) -> NDArray[np.int64]:
        """``which`` with the interval's free rays tied to a settled wall that they and the
        rays of the intervals before it, placed again at the current estimate, agree on
        (PlaneMap.agree)."""
        recent = self._recent(iv.t1 - self.planes.settings.agree_s)
        if not recent or not np.any(which < 0) or not len(self.planes.settled_walls()):
            return which
        o, d, rng, t = self._beams([kf.interval for kf in recent])
        before = np.concatenate([kf.plane for kf in recent])
        new = np.r_[np.zeros(len(before), dtype=bool), np.ones(len(which), dtype=bool)]
        o, d = np.vstack([o, origin]), np.vstack([d, direction])
        rng, t = np.r_[rng, iv.rays.range], np.r_[t, iv.rays.t]
        return self.planes.agree(o, d, rng, t, np.r_[before, which], new)[new]

    def _beams(self, intervals: list[_Interval]) -> tuple[F64, F64, F64, F64]:
        """The intervals' rays placed at the current estimate: beam origins, directions,
        ranges, times."""
        placed = [place(iv.rays, *self._poses(iv))[2:] for iv in intervals]
        return (
            np.vstack([b[0] for b in placed]),
            np.vstack([b[1] for b in placed]),
            np.concatenate([iv.rays.range for iv in intervals]),
            np.concatenate([iv.rays.t for iv in intervals]),
        )

    def _add_ahead(
        self,
        graph: gtsam.NonlinearFactorGraph,
        values: gtsam.Values,
        iv: _Interval,
        origin: F64,
        direction: F64,
        which: NDArray[np.int64],
    ) -> None:
        """The interval's free rays on the wall ahead (AHEAD_FIT_S), as range factors; a
        new one from them and the free rays before them when none is held."""
        ahead = self._ahead
        if ahead is not None and (self._walk < 0 or iv.t1 - ahead.last > AHEAD_KEEP_S):
            self._ahead = ahead = None  # unstamped, the smoother marginalises it
        if self._walk < 0:
            return
        free = which < 0
        if ahead is None:
            recent = self._recent(iv.t1 - AHEAD_FIT_S)
            intervals = [kf.interval for kf in recent] + [iv]
            frees = [kf.plane < 0 for kf in recent] + [free]
            model = self._fit_ahead(intervals, frees)
            if model is None:
                return
            ahead = self._ahead = _Ahead(self.planes.new_key(), model, iv.t1)
            plane = gtsam.OrientedPlane3(model)
            values.insert(ahead.key, plane)
            sigma = np.r_[AHEAD_NORMAL_SIGMA_RAD, AHEAD_NORMAL_SIGMA_RAD, self.settings.new_plane_sigma[2]]
            self._add_linear(graph, values, PlanePriors({ahead.key: plane}, sigma))
            for before, on in zip(intervals[:-1], frees[:-1], strict=True):
                self._tie_ahead(graph, values, before, on)
        if self._tie_ahead(graph, values, iv, free):
            ahead.last = iv.t1

    def _tie_ahead(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, iv: _Interval, free: NDArray[np.bool_]
    ) -> bool:
        """Range factors of the interval's ``free`` rays within the gate of the wall ahead;
        whether there were any."""
        assert self._ahead is not None
        origin_body, direction_body, o_w, d_w = place(iv.rays, *self._poses(iv))
        on, _ = associate(o_w, d_w, iv.rays.range, self._ahead.model[None], self.planes.settings.gate_m)
        use = free & (on == 0)
        if not np.any(use):
            return False
        pose_keys = np.array([X(iv.k), X(iv.k + 1)], dtype=np.int64)
        keys = np.full(int(use.sum()), self._ahead.key, dtype=np.int64)
        s = self.config.smoother
        ray_bundle = bundle(iv.rays, use, pose_keys, origin_body, direction_body)
        self._add_linear(graph, values, RangeFactors(ray_bundle, keys, s.robust_loss, s.robust_k))
        return True

    def _fit_ahead(self, intervals: list[_Interval], frees: list[NDArray[np.bool_]]) -> F64 | None:
        """A plumb plane on the intervals' free rays at the current estimate (AHEAD_*), or
        None when they lie on none."""
        on = np.concatenate(frees)
        walls = self.planes.settled_walls()
        if np.count_nonzero(on) < AHEAD_RAYS or not len(walls):
            return None
        o, d, rng, _ = self._beams(intervals)
        o, d = o[on], d[on]
        points = o + rng[on, None] * d
        z = np.percentile(points[:, 2], [5, 95])
        if z[1] - z[0] < AHEAD_HEIGHT_M:
            return None
        xy = points[:, :2] - np.median(points[:, :2], axis=0)
        _, spread, axes = np.linalg.svd(xy, full_matrices=False)
        if spread[0] / np.sqrt(len(xy)) >= AHEAD_SPREAD_M:
            normal = axes[1]
        else:  # too short a line to turn it by: facing the beam
            normal = -np.median(d[:, :2], axis=0)
            normal /= np.linalg.norm(normal)
        known = self.planes.models()[walls]
        turn = np.degrees(np.arccos(np.minimum(1.0, np.abs(known[:, :2] @ normal))))
        j = int(np.argmin(turn))
        if turn[j] > AHEAD_PARALLEL_DEG:
            return None
        model = known[j] * np.sign(known[j, :2] @ normal)
        offset = points @ model[:3] + model[3]
        if np.median(np.abs(offset)) <= self.planes.settings.agree_max_m:
            return None  # the known wall's own rays (PlaneMap.agree)
        mad = np.median(np.abs(offset - np.median(offset)))
        if mad > AHEAD_MAD_M or np.median(np.abs(d @ model[:3])) < self.planes.settings.min_incidence_cos:
            return None
        return np.r_[model[:3], model[3] - np.median(offset)]

    def _activate_returning(
        self, which: NDArray[np.int64], graph: gtsam.NonlinearFactorGraph, values: gtsam.Values
    ) -> None:
        for j in np.unique(which[which >= 0]):
            tr = self.planes.tracks[int(j)]
            if not tr.active:
                self._add_plane(
                    graph, values, self.planes.bring_back(tr.ident), self.settings.returning_plane_sigma
                )

    def _add_plane(
        self,
        graph: gtsam.NonlinearFactorGraph,
        values: gtsam.Values,
        tr: PlaneTrack,
        sigma: tuple[float, float, float],
    ) -> None:
        plane = gtsam.OrientedPlane3(tr.model)
        values.insert(tr.key, plane)
        self._add_linear(graph, values, PlanePriors({tr.key: plane}, np.array(sigma)))
        tr.leveled = False

    def _add_found(self, graph: gtsam.NonlinearFactorGraph, tr: PlaneTrack) -> None:
        """The points that found a new plane, as the information of ``found_points`` of
        them: their distances to it, ``n.q + d``, move with the plane's tangent as
        ``[q^T B, 1]`` (slam.factors.range's plane Jacobian without the beam's
        incidence), each ``found_point_sigma_m``. Worth all of them, points placed
        seconds ago at a drifting estimate held the office's walls off (1.65 -> 2.87 cm)."""
        assert tr.found is not None
        plane = gtsam.OrientedPlane3(tr.model)
        J = np.column_stack([tr.found @ plane.normal().basis(), np.ones(len(tr.found))])
        worth = np.sqrt(min(1.0, self.settings.found_points / len(J)))
        R = np.linalg.qr(J * worth / self.settings.found_point_sigma_m, mode="r")
        point = gtsam.Values()
        point.insert(tr.key, plane)
        prior = gtsam.JacobianFactor(tr.key, R, np.zeros(len(R)), gtsam.noiseModel.Unit.Create(len(R)))
        graph.add(gtsam.LinearContainerFactor(prior, point))
        tr.found = None

    def _level(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> None:
        """The batch's level floors and plumb walls (LevelPriors), for a plane once its
        rays have settled it near level or plumb: frozen into a LinearContainerFactor at
        its first fit instead, they made the synthetic sweep's map 4.1 cm, not 0.8 cm.
        A wall from a level sweep's line at once: it is plumb by construction, and its
        rays, all at one height, leave its tilt to the priors. A floor from the floor
        rays' heights at the walking graph's sigma: its rays, a strip along the path,
        leave its slope along the path to the head's height, and on walk_steps the two
        climbed together (2 % and 0.7 m over 40 m); at once at that sigma it read the
        10 cm step up as down, so a tread is held looser at once (_hold_treads)."""
        self._hold_treads(graph, values)
        for tr in self.planes.tracks:
            if (
                tr.leveled
                or not tr.active
                or (tr.support < LEVEL_AFTER_RAYS and not tr.plumb)
                or not (self.estimate.exists(tr.key) or values.exists(tr.key))
            ):
                continue
            if tr.ramp or tilt_deg(tr.model)[0] > LEVEL_TILT_DEG:
                continue
            tr.leveled = True
            level = ([tr.key], []) if abs(tr.model[2]) > 0.5 else ([], [tr.key])
            sigma = np.radians(self.settings.level_sigma_deg) if tr.level else LEVEL_SIGMA_RAD
            self._add_linear(graph, values, LevelPriors(*level, sigma))

    def _hold_treads(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> None:
        """A floor from the floor rays' heights, level at TREAD_LEVEL_DEG from its start,
        the first one at FIRST_FLOOR_LEVEL_DEG: free, it tilted by 5-8.6 deg within a
        second (walk_aria seed 8, walk_steps seed 5: a strip of rays along a path leaves
        its tilt to the head's height), was over LEVEL_TILT_DEG at its 1000th ray and so never held level, and
        the head climbed 28 cm with it in 5 s (walk_aria's map 22.0 -> 5.6 cm held)."""
        first = min((tr.ident for tr in self.planes.tracks if tr.level), default=-1)
        for tr in self.planes.tracks:
            if (
                tr.level
                and tr.active
                and not tr.leveled
                and tr.key not in self._treads
                and (self.estimate.exists(tr.key) or values.exists(tr.key))
            ):
                self._treads.add(tr.key)
                sigma = FIRST_FLOOR_LEVEL_DEG if tr.ident == first else TREAD_LEVEL_DEG
                self._add_linear(graph, values, LevelPriors([tr.key], [], np.radians(sigma)))

    def _add_linear(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, factors: object) -> None:
        """Numpy factors linearised at the current estimate, frozen into C++ factors."""
        point = self._linearisation_point(values)
        linear = factors.linearize(point)  # type: ignore[attr-defined]
        for i in range(linear.size()):
            graph.add(gtsam.LinearContainerFactor(linear.at(i), point))

    def _linearisation_point(self, values: gtsam.Values) -> gtsam.Values:
        """The current estimate with the update's new ``values`` laid over it, copied once
        per estimate rather than once per factor set (66 us for a window of 100
        keyframes, two or three times a keyframe). A ``LinearContainerFactor`` keeps its
        own keys' values, so the point may grow while the estimate stands."""
        if self._point_of is not self.estimate:
            self._point_of, self._point = self.estimate, gtsam.Values(self.estimate)
        self._point.insert_or_assign(values)
        return self._point

    def _discover(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, t: float) -> None:
        head = self.estimate.atPose3(X(self._k)).translation()
        under = self._floor_under(head[:2])
        floor_z = None if under is None else _height_at(under.model, head[:2])
        # walls found in the rays of a walk (placed along metres of drifting path) pulled
        # the pose metres off at a stop on walk_flat_100m
        floor_only = t - self._walked_until < WALK_POOL_S
        beam_floor = self._slope.track
        # on a ramp, or while a floor found ahead by its slope settles under its rays
        # (placed where they would be with the head at its eye height, they are not on it
        # at first), no level floor from the pool: a second copy of it
        on_ramp = beam_floor >= 0 and self.planes.tracks[beam_floor].ramp
        on_ramp |= t - self._floor_ahead_t < FLOOR_AHEAD_SETTLE_S
        for tr in self.planes.discover(t, float(head[2]), floor_only, floor_z, not on_ramp):
            self._add_plane(graph, values, tr, self.settings.new_plane_sigma)
            self._add_found(graph, tr)
        if self.estimate.exists(E(0)):
            self._eyes.append((t, float(self.estimate.atVector(E(0))[0])))
            while len(self._eyes) > 1 and self._eyes[1][0] <= t - EYE_BEFORE_S:
                self._eyes.popleft()
        if floor_only and beam_floor >= 0:
            self._add_floor_ahead(graph, values, beam_floor, t, float(head[2]))
        self._level(graph, values)
        self.planes.merge_converged()
        self.planes.drop_tilted(LANDMARK_TILT_DEG)
        self.planes.retire_unseen(t)

    def _add_floor_ahead(
        self,
        graph: gtsam.NonlinearFactorGraph,
        values: gtsam.Values,
        beam_floor: int,
        t: float,
        head_z: float,
    ) -> None:
        """A floor ahead of the beam's that slopes away from it (slam.online.floor_slope):
        a ramp at RAMP_SLOPE_SIGMA about its slope and level across it (a strip of rays
        along the path leaves that tilt to the priors), or a level floor, level at once."""
        ahead = self._slope.change(self.planes.tracks[beam_floor].model)
        if ahead is None:
            return
        tr = self.planes.add_floor(ahead, beam_floor, t, head_z)
        self._floor_ahead_t = t
        if self._eyes and self._eyes[0][0] <= t - EYE_BEFORE_S:
            before = np.array([self._eyes[0][1]])
            graph.add(
                gtsam.PriorFactorVector(E(0), before, gtsam.noiseModel.Isotropic.Sigma(1, EYE_BEFORE_SIGMA_M))
            )
        sigma = self.settings.new_plane_sigma
        self._add_plane(
            graph, values, tr, (RAMP_SLOPE_SIGMA, RAMP_SLOPE_SIGMA, sigma[2]) if tr.ramp else sigma
        )
        self._add_found(graph, tr)
        level = np.radians(self.settings.level_sigma_deg)
        if tr.ramp:
            across = np.array([-tr.model[1], tr.model[0], 0.0]) / np.linalg.norm(tr.model[:2])
            self._add_linear(graph, values, AcrossPriors({tr.key: across}, level))
        else:
            tr.leveled = True
            self._add_linear(graph, values, LevelPriors([tr.key], [], level))

    # ----------------------------------------------------------------- pivot
    def _add_motion_priors(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, k: int, standing: bool, t: float
    ) -> None:
        """The head pivot while standing; the gait while walking. The detector knows a
        walk has begun only some way into it, so a keyframe gets its pivot once the
        detector still says standing ``pivot_confirm_s`` later (still inside the lag)."""
        if not standing:
            self._walked_until = t
            self._stretch = -1
            self._unconfirmed.clear()
            self._add_gait(graph, values, k, t)
            # as in the batch, which holds walks so and not sweeps: the head sweeping
            # about the neck moves the IMU's height by centimetres
            self._add_head_height(graph, values, k, t)
            return
        self._walk = -1
        self._unconfirmed.append((k, t))
        while self._unconfirmed and self._unconfirmed[0][1] <= t - self.settings.pivot_confirm_s:
            kk, _ = self._unconfirmed.popleft()
            if not self.estimate.exists(X(kk)):
                continue
            if self._stretch < 0:
                self._stretch = self._n_stretches
                self._n_stretches += 1
                pivot = self.estimate.atPoint3(P(0))
                values.insert(W(self._stretch), self.estimate.atPose3(X(kk)).transformFrom(pivot))
            graph.add(pivot_factor(kk, self._stretch, self._pivot_model))

    def _remember_floor(self, which: NDArray[np.int64], points: F64, head_z: float) -> None:
        """Where this interval's rays met each floor track (their mean)."""
        for j in np.unique(which[which >= 0]):
            model = self.planes.tracks[int(j)].model
            xy = points[which == j, :2].mean(axis=0)
            if model[2] < LEVEL_NORMAL_Z or _height_at(model, xy) > head_z - FLOOR_BELOW_M:
                continue
            self._floor_xy = np.vstack([self._floor_xy, xy])[-FLOOR_HISTORY:]
            self._floor_track = np.append(self._floor_track, j)[-FLOOR_HISTORY:]

    def _watch_slope(self, t: float, which: NDArray[np.int64], points: F64, head: F64) -> None:
        """The interval's floor rays, on the floor most of them are on (or the last one)
        or on none, for slam.online.floor_slope, with the head's height over the floor
        under it."""
        low = points[:, 2] < head[2] - FLOOR_BELOW_M
        on = which[low & (which >= 0)]
        on = on[self.planes.models()[on, 2] > LEVEL_NORMAL_Z]
        under = self._floor_under(head[:2])
        # none on a floor: the rays have left the beam's floor (the top of a ramp)
        j = int(np.bincount(on).argmax()) if len(on) else self._slope.track
        if j < 0 or under is None or not self.estimate.exists(E(0)):
            return
        residual = float(under.model[:3] @ head + under.model[3] - self.estimate.atVector(E(0))[0])
        self._slope.add(
            t, head, points[low & ((which == j) | (which < 0))], j, self.planes.tracks[j].model, residual
        )

    def _floor_under(self, xy: F64) -> PlaneTrack | None:
        """The floor track the beam met nearest ``xy`` (the newest of equals)."""
        if not len(self._floor_track):
            return None
        d2 = np.sum((self._floor_xy - xy) ** 2, axis=1)
        nearest = self._floor_track[len(d2) - 1 - np.argmin(d2[::-1])]
        tr = self.planes.tracks[int(self.planes.roots()[nearest])]
        return tr if tr.active else None

    def _add_head_height(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, k: int, t: float
    ) -> None:
        """slam.walk_graph's head height over the floor under the wearer (HeadHeightPriors,
        one eye height for the session), at the gait's rate."""
        if t < self._next_head:
            return
        pose = self._pose(k, values)
        tr = self._floor_under(pose.translation()[:2])
        if tr is None or not (self.estimate.exists(tr.key) or values.exists(tr.key)):
            return
        self._next_head = t + 1.0 / self.settings.gait_hz
        if not (self.estimate.exists(E(0)) or values.exists(E(0))):
            height = float(tr.model[:3] @ pose.translation() + tr.model[3])
            values.insert(E(0), np.array([height]))
            model = gtsam.noiseModel.Isotropic.Sigma(1, EYE_PRIOR[1])
            graph.add(gtsam.PriorFactorVector(E(0), np.array([EYE_PRIOR[0]]), model))
        head = HeadHeightPriors(
            np.array([X(k)]), np.array([tr.key]), np.array([E(0)]), self.config.walking.head_height_sigma_m
        )
        self._add_linear(graph, values, head)

    def _pose(self, k: int, values: gtsam.Values) -> gtsam.Pose3:
        """Keyframe k's pose: this update's new value, else the window's estimate."""
        return values.atPose3(X(k)) if values.exists(X(k)) else self.estimate.atPose3(X(k))

    def _grade(self, k: int, values: gtsam.Values) -> F64:
        """The rise per metre (x, y) of the floor under keyframe k: a ramp's, else none."""
        pose = self._pose(k, values)
        tr = self._floor_under(pose.translation()[:2])
        if tr is None or not tr.ramp:
            return np.zeros(2)
        return -tr.model[:2] / tr.model[2]

    def _add_gait(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, k: int, t: float) -> None:
        """slam.walk_graph's gait priors at its prior rate, past the speeding up at the
        start of a walking stretch, on the stretch's own pace landmark."""
        w = self.config.walking
        if self._walk < 0:
            self._walk, self._walk_start = self._n_walks, t
            self._n_walks += 1
            first = self._pace is None
            pace, sigma = PACE_PRIOR if first else (self._pace, PACE_CARRY_SIGMA_M_S)
            values.insert(S(self._walk), np.array([INITIAL_PACE_M_S if first else pace]))
            model = gtsam.noiseModel.Isotropic.Sigma(1, sigma)
            graph.add(gtsam.PriorFactorVector(S(self._walk), np.array([pace]), model))
        elif t >= self._walk_start + ONLINE_GAIT_EDGE_S + PACE_LEARNED_S and self.estimate.exists(
            S(self._walk)
        ):
            self._pace = float(self.estimate.atVector(S(self._walk))[0])
        pose = self._pose(k, values)
        if abs(pose.rotation().rotate(self._gyro_hold)[2]) > self.settings.gait_turn_rate_rad_s:
            self._turn_until = t + self.settings.gait_turn_hold_s
        edge = ONLINE_GAIT_EDGE_S if self._pace is None else LATER_GAIT_EDGE_S
        if t < self._walk_start + edge or t < self._next_gait:
            return
        self._next_gait = t + 1.0 / self.settings.gait_hz
        turning = t < self._turn_until
        share = self._gait_share(t, TURN_POWER_FULL if turning else GAIT_POWER_FULL)
        gait = GaitPriors(
            np.array([X(k)]),
            np.array([V(k)]),
            np.array([S(self._walk)]),
            w.speed_sigma_m_s,
            w.side_sigma_m_s,
            self.settings.gait_vertical_sigma_m_s,
            forward=True,  # no walking backwards: the IMU's drift may turn |v| around
            grade=self._grade(k, values)[None],
            share=np.array([share]),
        )
        if not turning:
            self._add_linear(graph, values, gait)
            return
        # In a turn the velocity is held at the pace's estimate, and the pace is not moved:
        # the positions before the window, marginalised, follow the pace (they integrate
        # velocities held at it), and its change in a turn slid the whole window metres
        # along the corridor behind (walk_flat_100m seed 3: 2.7 m at 77 s, the map 38.5 cm).
        # The head's yaw is left to the gyro, the sideways velocity held looser (TURN_SIDE_SCALE).
        point = self._linearisation_point(values)
        A, b = gait.linearize(point).at(0).jacobian()
        A, b = A[:, 6:9].copy(), b.copy()  # rows: speed, sideways, vertical; V's columns
        A[1] /= TURN_SIDE_SCALE
        b[1] /= TURN_SIDE_SCALE
        held = gtsam.JacobianFactor(V(k), A, b, gtsam.noiseModel.Unit.Create(3))
        graph.add(gtsam.LinearContainerFactor(held, point))

    def _gait_share(self, t: float, full: float) -> float:
        """The speed expected now as a share of the pace, from the step band's power (the
        standing detector's) against its median, over ``full``."""
        power = self._gait_power
        power.append((t, self.standing.rms))
        while power[0][0] < t - GAIT_POWER_S:
            power.popleft()
        if t - power[0][0] < GAIT_POWER_MIN_S:
            return 1.0
        ratio = power[-1][1] / np.median([p for _, p in power])
        return float(np.clip(ratio / full, 0.0, 1.0))

    # ----------------------------------------------------------------- solve
    def _update(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, stamps: dict[int, float]
    ) -> None:
        assert self._smoother is not None
        try:
            self._smoother.update(graph, values, stamps)
            self.estimate = self._smoother.calculateEstimate()
        except RuntimeError as exc:
            self.counters.recoveries += 1
            self.counters.failures.append(
                f"t={self._t_key:.3f}: {type(exc).__name__}: {str(exc).strip()[:200]}"
            )
            if not self._rebuild(graph, values, stamps):
                self._recover(values, stamps)
        for tr in self.planes.tracks:
            if tr.active and self.estimate.exists(tr.key):
                tr.model = self.estimate.atOrientedPlane3(tr.key).planeCoefficients()
        if self._ahead is not None and self.estimate.exists(self._ahead.key):
            self._ahead.model = self.estimate.atOrientedPlane3(self._ahead.key).planeCoefficients()

    def _rebuild(
        self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, stamps: dict[int, float]
    ) -> bool:
        """A fresh smoother from the failed one's factors, linearisation point and
        timestamps, and the new update: nothing of the window is lost when the failure
        was the incremental solver's own (its Bayes tree), not the problem's."""
        assert self._smoother is not None
        old = self._smoother
        held = old.getFactors()
        factors = gtsam.NonlinearFactorGraph()
        for i in range(held.size()):
            f = held.at(i)
            if f is not None:
                factors.add(f)
        # The update's first factor ties the new keyframe (or its bias block) to the
        # window: held already when the failure came after the factors went in (they
        # fill empty slots, so not necessarily at the end).
        held_keys = {tuple(factors.at(i).keys()) for i in range(factors.size())}
        if graph.size() and tuple(graph.at(0).keys()) not in held_keys:
            factors.push_back(graph)  # the failed update had not taken them in yet
        point = gtsam.Values(old.getLinearizationPoint())
        point.insert_or_assign(values)
        times = {int(k): float(t) for k, t in old.timestamps().items()}
        times.update(stamps)
        fresh = self._new_smoother()
        try:
            fresh.update(factors, point, times)
            self.estimate = fresh.calculateEstimate()
        except RuntimeError:
            return False
        self._smoother = fresh
        self.counters.rebuilds += 1
        return True

    def _recover(self, values: gtsam.Values, stamps: dict[int, float]) -> None:
        """A fresh smoother with priors at the latest good estimate (the failed
        interval's own factors are dropped; its new keyframe starts at its prediction)."""
        good = gtsam.Values(self.estimate)
        good.insert_or_assign(values)
        k, t = self._k, self._t_key
        self.finish()  # the keyframes in the window are final at the last good estimate
        graph = gtsam.NonlinearFactorGraph()
        fresh = gtsam.Values()
        sig = gtsam.noiseModel.Isotropic.Sigma
        fresh.insert(X(k), good.atPose3(X(k)))
        fresh.insert(V(k), good.atVector(V(k)))
        bk = B(self._block)
        fresh.insert(bk, good.atConstantBias(bk))
        fresh.insert(P(0), good.atPoint3(P(0)))
        fresh.insert(G(0), good.atVector(G(0)))
        graph.add(
            gtsam.PriorFactorPose3(
                X(k), good.atPose3(X(k)), gtsam.noiseModel.Diagonal.Sigmas(np.r_[[0.01] * 3, [0.02] * 3])
            )
        )
        graph.add(gtsam.PriorFactorVector(V(k), good.atVector(V(k)), sig(3, 0.1)))
        profile = self.config.imu_profile
        graph.add(
            gtsam.PriorFactorConstantBias(
                bk,
                good.atConstantBias(bk),
                gtsam.noiseModel.Diagonal.Sigmas(
                    np.r_[[profile.accel_bias_initial] * 3, [0.1 * profile.gyro_bias_initial] * 3]
                ),
            )
        )
        graph.add(gtsam.PriorFactorPoint3(P(0), good.atPoint3(P(0)), sig(3, self.config.head.pivot_sigma_m)))
        calib_sigma = np.r_[[max(profile.gyro_scale_error, 1e-4)] * 3, [0.1 * profile.gyro_bias_initial] * 3]
        graph.add(
            gtsam.PriorFactorVector(G(0), good.atVector(G(0)), gtsam.noiseModel.Diagonal.Sigmas(calib_sigma))
        )
        new_stamps = {X(k): t, V(k): t, bk: t, P(0): t, G(0): t}
        if good.exists(E(0)):
            fresh.insert(E(0), good.atVector(E(0)))
            eye_sigma = self.config.walking.head_height_sigma_m
            graph.add(gtsam.PriorFactorVector(E(0), good.atVector(E(0)), sig(1, eye_sigma)))
            new_stamps[E(0)] = t
        self.estimate = fresh
        self._stretch = self._walk = -1
        self._ahead = None
        self._unconfirmed.clear()
        for tr in self.planes.tracks:
            if tr.active:
                tr.key = self.planes.new_key()
                self._add_plane(graph, fresh, tr, self.settings.returning_plane_sigma)
                new_stamps[tr.key] = t
        self._smoother = self._new_smoother()
        try:
            self._smoother.update(graph, fresh, new_stamps)
            self.estimate = self._smoother.calculateEstimate()
        except RuntimeError as exc:  # nothing left to fall back on: keep the priors' values
            self.counters.failures.append(f"t={t:.3f}: reset failed: {str(exc).splitlines()[0]}")
        del stamps

    # ----------------------------------------------------------------- map
    def _finalise(self, before: float) -> None:
        while self._pending and self._pending[0].interval.t0 <= before:
            self._emit(self._pending.popleft())

    def _emit(self, kf: _Pending) -> None:
        iv = kf.interval
        if not self.estimate.exists(X(iv.k)):
            return  # lost in a reset
        R, p = self._poses(iv)
        _, _, origin, direction = place(iv.rays, R, p)
        points = origin + iv.rays.range[:, None] * direction
        if self.on_final is not None:
            self.on_final(FinalKeyframe(iv.t0, R[0], p[0], iv.rays.t, points, kf.plane))

    def finish(self) -> None:
        """Everything still in the window is final now (the rays still waiting are placed
        at the current estimate, without factors)."""
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        while self._intervals:
            self._pending.append(self._add_rays(graph, values, self._intervals.popleft()))
        while self._pending:
            self._emit(self._pending.popleft())

    def window_poses(self) -> list[tuple[float, F64, F64]]:
        """(t, quaternion xyzw, position) of the keyframes not yet final, at the current
        estimate (the newest last)."""
        out = []
        for k, t in [(kf.interval.k, kf.interval.t0) for kf in self._pending] + [(self._k, self._t_key)]:
            if self.estimate.exists(X(k)):
                pose = self.estimate.atPose3(X(k))
                q = pose.rotation().toQuaternion()
                out.append((t, np.array([q.x(), q.y(), q.z(), q.w()]), pose.translation()))
        return out

    @property
    def started(self) -> bool:
        return self._start is None

    def latest_state(self) -> tuple[float, gtsam.NavState, gtsam.imuBias.ConstantBias] | None:
        if self._start is not None or not self.estimate.exists(X(self._k)):
            return None
        k = self._k
        nav = gtsam.NavState(self.estimate.atPose3(X(k)), self.estimate.atVector(V(k)))
        return self._t_key, nav, self.imu_bias()

    def imu_bias(self) -> gtsam.imuBias.ConstantBias:
        """The newest IMU bias: the block's, its gyro part with the gyro factors' offset
        (slam.factors.gyro: the ImuFactors keep too little of the gyro to move it)."""
        bias = self.estimate.atConstantBias(B(self._block))
        offset = self.estimate.atVector(G(0))[3:] if self.estimate.exists(G(0)) else np.zeros(3)
        return gtsam.imuBias.ConstantBias(bias.accelerometer(), bias.gyroscope() + offset)
