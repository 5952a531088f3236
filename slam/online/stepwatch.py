"""Step warnings while walking: the floor under the beam over the last ``window_s``,
placed with the IMU's own motion since then, tested for a step at its front
(slam.online.floor_edge) every ``every_s``.

Why the IMU's motion and not the window's poses: the smoother's estimate of the head's
height wanders by centimetres over a second (the rays tied to the floor's plane pull it,
most of all just past a step: the very place a step is told), while the IMU integrated
over a second from a smoothed keyframe is good to millimetres, but for a vertical drift
(its start velocity) that the edge test fits. The anchor: the estimate at the start of
the window (its orientation, position and horizontal velocity, and the biases).

A step is warned of the first time it is found, and counted once however often it is
found again (a nod over its edge). Its height is measured again while its edge stays in
the window, on the floor beyond as it comes in (the warning's time stays the first).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import gtsam
import numpy as np
from numpy.typing import NDArray

from slam.config import Config
from slam.dead_reckoning import dead_reckon, orientations
from slam.floor_profile import Footprints, Path
from slam.mapper import RayPoints
from slam.online.floor_edge import (
    Edge,
    EdgeSettings,
    cross_tilt,
    find_edge,
    floor_ahead,
    measure_step,
    riser_clear,
)
from slam.result import Step
from slam.trajectory import Trajectory
from slam.walk import Calibration, ImuSamples, RangeStatus

F64 = NDArray[np.float64]
# A step found again lies this close (m, horizontally) to the first sighting.
SAME_STEP_M = 0.4
# A step found again after a warning: its edge this near the first one's along the path.
SAME_EDGE_M = 0.15
# A warned edge's footprint found again in a later check: the footprint this near its
# ray in time (s; 1 cm along the path at 1.1 m/s), else the one nearest its place,
# this near it (m).
EDGE_RAY_S = 0.01
EDGE_NEAR_M = 0.1
# The beam's heading (from the gyro alone) spread over more than this in the window: a
# turn, whose footprints do not lie along the path. Head turns while walking straight
# spread it by 5-6 deg (median), 11-12 deg at most, over 1.5 s; a corner by 20-90.
MAX_TURN_DEG = 12.0
# Of the rays of the last NEWEST_S, at least this share on the floor: else no test.
NEWEST_S = 0.1
MIN_FLOOR_SHARE = 0.8
# Each check's slope of the floor across the path moves the smoothed one this far: the
# attitude's error it corrects changes over seconds.
TILT_GAIN = 0.05
MAX_TILT_RAD = 0.15  # a wall ahead, a turn: no floor's slope
# Walking: the accelerometer's magnitude scatters by at least this (m/s², over the last
# GAIT_S) with the steps' impacts and the bob: 2.0-2.2 walking at 0.9-1.1 m/s, under 0.5
# from a second before a stop, 0.05 standing. The window's estimate of the speed will not
# do: it jumps by decimetres as the wearer slows, and the beam then rests on a wall's
# foot (a riser of a step up that never ends) at the walk's ends and its stops.
WALKING_GAIT_M_S2 = 1.0
GAIT_S = 0.5
# Rays of the last WALL_S hitting this far above the floor in the window (its median, m),
# more than WALL_SHARE of them: a wall ahead, no floor to test (a corridor's end).
WALL_S = 0.5
WALL_ABOVE_M = 0.3
WALL_SHARE = 0.05
# Of the rays of the last FRONT_S, at least FRONT_SHARE on one of the two floors of a
# step found (within FRONT_SIGMAS of its height), else it is no step yet: the beam on a
# wall's foot as a corner nears, a riser still climbed.
FRONT_S = 0.05
FRONT_SHARE = 0.8
FRONT_SIGMAS = 3.0
# A step down measured again deeper than this times its first height is a stair's next
# step as well (walk_stair_down seed 3: the wearer paused at the top, the first tread in
# the shadow, 13.9 cm found, 30 measured again); found, a step down's height is that of
# the floor right past its shadow, 0.8-1.1 times the true one.
MAX_DROP_GROWTH = 1.5
# A step up measured again at this times its first height or more was found on its
# riser's foot: the beam held there, under the top, before it went on (walk_steps seeds
# 4/6/11's 10 cm step up: found at 1.6/2.0/3.9 cm, 9.7/8.2/9.8 measured again). A step
# up found next, from the floor it was found on (within half its height of it), is its
# top: the same step, not another (seed 6: warned again at 9.5 cm, 0.3 s later). And the
# floor before the next edge starts past a riser of the height measured, not the one
# found (seed 4: its riser and top, 5 cm past the edge found, read as 4.6 cm down).
MIN_FOOT_GROWTH = 2.0
FOOT_FLOOR_M = 0.2  # the floor before a warned edge: this far before its footprint
_UNSET = (np.nan,) * 9


@dataclass
class Warning:
    step: Step
    latency_s: float  # from the sample time of the beam crossing the edge


@dataclass(frozen=True)
class _Track:
    """Poses at the IMU samples (world <- IMU rotations and positions)."""

    t: F64
    rotation: F64
    position: F64

    def rays(self, lidar: F64, calibration: Calibration) -> RayPoints:
        """The OK rays of ``lidar`` (rows t, range, status) placed at their times. The
        rotation is interpolated linearly between samples: a few milliradians apart,
        its error is of their square."""
        ok = lidar[:, 2] == RangeStatus.OK
        t, rng = lidar[ok, 0], lidar[ok, 1]
        i = np.clip(np.searchsorted(self.t, t) - 1, 0, len(self.t) - 2)
        f = np.clip((t - self.t[i]) / (self.t[i + 1] - self.t[i]), 0.0, 1.0)
        rot = self.rotation[i] + f[:, None, None] * (self.rotation[i + 1] - self.rotation[i])
        pos = self.position[i] + f[:, None] * (self.position[i + 1] - self.position[i])
        origin = pos + rot @ np.asarray(calibration.lidar_translation, dtype=np.float64)
        direction = rot @ calibration.beam_in_imu()
        return RayPoints(np.flatnonzero(ok), t, rng, origin, direction, origin + rng[:, None] * direction)


class _Samples:
    """The newest rows of a sample stream (time first), as one array."""

    def __init__(self, width: int) -> None:
        self._rows = np.empty((4096, width))
        self._start = self._end = 0

    def append(self, row: tuple[float, ...]) -> None:
        if self._end == len(self._rows):
            live = self._rows[self._start : self._end]
            size = max(len(self._rows), 2 * len(live))
            self._rows = np.empty((size, self._rows.shape[1]))
            self._rows[: len(live)] = live
            self._start, self._end = 0, len(live)
        self._rows[self._end] = row
        self._end += 1

    def drop_before(self, t: float) -> None:
        live = self._rows[self._start : self._end, 0]
        self._start += int(np.searchsorted(live, t))

    def live(self) -> F64:
        return self._rows[self._start : self._end]

    def between(self, t0: float, t1: float) -> F64:
        live = self.live()
        return live[np.searchsorted(live[:, 0], t0) : np.searchsorted(live[:, 0], t1, side="right")]

    def __len__(self) -> int:
        return self._end - self._start


@dataclass
class StepWatch:
    config: Config
    calibration: Calibration
    clock: Callable[[], float]  # the sample time it is now
    window_s: float = 1.5  # the floor tested
    anchor_s: float = 4.0  # the IMU's motion fitted to the estimate over this long
    every_s: float = 0.04
    edge: EdgeSettings = field(default_factory=EdgeSettings)
    warnings: list[Warning] = field(default_factory=list)
    _imu: _Samples = field(default_factory=lambda: _Samples(16))  # t, gyro, accel, chain
    _lidar: _Samples = field(default_factory=lambda: _Samples(3))
    _poses: deque[tuple[float, F64, F64]] = field(default_factory=deque)
    _next: float = -np.inf
    _integrated_to: float = -np.inf
    # per warning, the ray before its edge, how far past it the floor beyond starts, and
    # how many footprints (on the weaker side, then the stronger) measured the height it
    # has now
    _edges: list[tuple[float, float]] = field(default_factory=list)
    _measured_on: list[tuple[int, int]] = field(default_factory=list)
    _first_height: list[float] = field(default_factory=list)
    _tilt: float = 0.0  # the floor's slope across the path, smoothed over the checks

    def add_imu(self, t: float, data: tuple[float, ...]) -> None:
        self._imu.append((t, *data, *_UNSET))

    def add_lidar(self, t: float, data: tuple[float, ...]) -> None:
        self._lidar.append((t, data[0], data[1]))

    def add_pose(self, t: float, quaternion: F64, position: F64) -> None:
        """A keyframe that is final."""
        self._poses.append((t, quaternion, position))

    def check(
        self, poses: list[tuple[float, F64, F64]], bias: gtsam.imuBias.ConstantBias | None = None
    ) -> list[Warning]:
        """``poses``: (t, quaternion xyzw, position) of the keyframes not yet final (the
        final ones come through ``add_pose``), at the current estimate, the newest last;
        ``bias``: the newest estimate of the IMU's biases. New warnings."""
        if not poses or poses[-1][0] < self._next:
            return []
        now = poses[-1][0]
        self._next = now + self.every_s
        keep = now - self.anchor_s - 1.0
        while self._poses and self._poses[0][0] < keep:
            self._poses.popleft()
        self._imu.drop_before(keep)
        self._lidar.drop_before(keep)
        track = [p for p in self._poses if p[0] < poses[0][0]] + list(poses)
        if len(track) < 2 or track[0][0] > now - self.window_s:
            return []
        estimate = Trajectory(
            np.array([p[0] for p in track]), np.array([p[2] for p in track]), np.array([p[1] for p in track])
        )
        if not self._walking(now):
            return []
        imu_track = self._imu_track(estimate, now, bias)
        if imu_track is None:
            return []
        lidar = self._lidar.between(max(now - self.window_s, imu_track.t[0]), imu_track.t[-1])
        if not len(lidar):
            return []
        return self._test(imu_track, estimate, lidar)

    def _walking(self, now: float) -> bool:
        accel = self._imu.between(now - GAIT_S, now)[:, 4:7]
        return len(accel) > 10 and float(np.linalg.norm(accel, axis=1).std()) >= WALKING_GAIT_M_S2

    def _imu_track(
        self, estimate: Trajectory, now: float, bias: gtsam.imuBias.ConstantBias | None
    ) -> _Track | None:
        """The IMU frame's poses at the IMU samples of the last ``anchor_s``: the gyro and
        the accelerometer integrated, turned onto the estimate's attitude at the first of
        them, and the position less a quadratic in time fitted to the estimate's (the
        accelerometer's bias and scale, which the estimate knows to a few tenths of a
        m/s² only, bend the double integral by centimetres within a second)."""
        accel_bias, gyro_bias = (
            (np.zeros(3), np.zeros(3)) if bias is None else (bias.accelerometer(), bias.gyroscope())
        )
        self._integrate_gyro(gyro_bias)
        rows = self._imu.between(max(now - self.anchor_s, float(estimate.t[0])), now)
        if len(rows) < 2:
            return None
        imu = ImuSamples(rows[:, 0], rows[:, 1:4], rows[:, 4:7])
        chain = rows[:, 7:16].reshape(-1, 3, 3)
        rot0, _ = estimate.at(imu.t[:1])
        rot = np.einsum("ij,njk->nik", rot0[0] @ chain[0].T, chain)
        pos, _ = dead_reckon(imu, rot, accel_bias, np.zeros(3), [])
        keys = (estimate.t >= imu.t[0]) & (estimate.t <= imu.t[-1])
        if np.count_nonzero(keys) < 8:
            return None
        tk = estimate.t[keys] - imu.t[0]
        off = estimate.position[keys] - np.column_stack(
            [np.interp(estimate.t[keys], imu.t, pos[:, k]) for k in range(3)]
        )
        coef = np.polynomial.polynomial.polyfit(tk, off, 2)
        pos += np.polynomial.polynomial.polyval(imu.t - imu.t[0], coef).T
        return _Track(imu.t, rot, pos)

    def _integrate_gyro(self, gyro_bias: F64) -> None:
        """The gyro's rotation chain (columns 7-15: a rotation from an arbitrary start)
        carried over the samples that came since the last check."""
        rows = self._imu.live()
        todo = int(np.searchsorted(rows[:, 0], self._integrated_to, side="right"))
        if todo >= len(rows):
            return
        first = max(todo - 1, 0)
        start = rows[first, 7:16].reshape(3, 3) if todo > 0 else np.eye(3)
        part = rows[first:]
        chain = orientations(ImuSamples(part[:, 0], part[:, 1:4], part[:, 4:7]), start, gyro_bias)
        rows[first:, 7:16] = chain.reshape(-1, 9)
        self._integrated_to = float(rows[-1, 0])

    def _test(self, track: _Track, estimate: Trajectory, lidar: F64) -> list[Warning]:
        st = self.config.steps
        path = Path.of(estimate)  # at keyframe rate: the track's smoothing is over a stride
        now = float(track.t[-1])
        if self._turning(track, now):
            return []  # the beam sweeps across the floor, not along it
        rays = track.rays(lidar, self.calibration)
        newest = rays.t > now - NEWEST_S
        fp, side = floor_ahead(rays, path, self.config.lidar_profile, st)
        tilt = cross_tilt(fp, side)
        if tilt is not None and abs(tilt) < MAX_TILT_RAD:
            self._tilt += TILT_GAIN * (tilt - self._tilt)
        fp = replace(fp, z=fp.z - self._tilt * side)
        if np.count_nonzero(fp.t > now - NEWEST_S) < MIN_FLOOR_SHARE * np.count_nonzero(newest):
            return []  # the beam leaves the floor: a wall ahead, a turn
        if _wall_ahead(rays, fp, now):
            return []
        if len(fp) < self.edge.min_before_rays + self.edge.min_after_rays:
            return []
        warned = self._warned_edges(fp, float(track.t[0]))
        self._measure_again(fp, side, warned)
        last, clear = (warned[-1][1], warned[-1][2]) if warned else (-np.inf, 0.0)
        edge = find_edge(fp, side, last + clear, self.edge, last + SAME_EDGE_M)
        jump = None if edge is None else _front_jump(rays, fp, edge, now)
        if edge is None or jump is None:
            return []
        if warned and jump > 0 and self._riser_top(fp, warned[-1], edge, jump):
            return []
        step = Step(
            t=float(fp.t[edge.first]),
            x=float(edge.xy[0]),
            y=float(edge.xy[1]),
            z=max(edge.level, edge.level + jump),
            height_m=abs(jump),
            direction="up" if jump > 0 else "down",
        )
        # Past an edge warned of in this window, an edge is another step (a stair's
        # next, its tread 0.3 m): only one not placed from a warned one may be it again.
        if last == -np.inf and any(self._same(step, w.step) for w in self.warnings):
            return []
        warning = Warning(step, self.clock() - step.t)
        self.warnings.append(warning)
        self._edges.append((float(fp.t[edge.last]), edge.clear_m))
        self._measured_on.append((0, 0))
        self._first_height.append(step.height_m)
        return [warning]

    def _riser_top(self, fp: Footprints, warned: tuple[int, float, float], edge: Edge, jump: float) -> bool:
        """Whether a step up found past the warned step ``warned`` is that step's top, its
        first sighting on its riser's foot (see ``MIN_FOOT_GROWTH``); if so, the warned
        step takes the new edge and its height."""
        i, s, _ = warned
        step = self.warnings[i].step
        if step.direction != "up" or step.height_m < MIN_FOOT_GROWTH * self._first_height[i]:
            return False
        before = (fp.s > s - FOOT_FLOOR_M) & (fp.s <= s)
        if not before.any() or abs(edge.level - float(np.median(fp.z[before]))) >= jump / 2:
            return False
        low = step.z - step.height_m
        self.warnings[i].step = replace(step, height_m=jump, z=low + jump)
        self._edges[i] = (float(fp.t[edge.last]), edge.clear_m)
        self._measured_on[i] = (0, 0)
        return True

    def _turning(self, track: _Track, now: float) -> bool:
        beam = track.rotation[track.t >= now - self.window_s] @ self.calibration.beam_in_imu()
        heading = np.unwrap(np.arctan2(beam[:, 1], beam[:, 0]))
        return len(heading) > 0 and float(np.ptp(heading)) > np.radians(MAX_TURN_DEG)

    def _warned_edges(self, fp: Footprints, since: float) -> list[tuple[int, float, float]]:
        """The edges warned of since ``since`` whose footprint of the floor before them
        (the one nearest the edge) is among ``fp``, found again by its ray's time (the
        placement of each check differs by centimetres), or else by its place: (the
        warning, where along the path in ``fp``'s frame, how far past it the floor beyond
        starts), along the path. By its place when that ray has left the window (or is no
        floor footprint now) while the footprints past it have not: walk_steps seed 2's
        10 cm step up, its edge's ray 1.5 s old at 33.66 s, its riser and the floor below
        it were taken for the floor before a 3.8 cm step down."""
        order = np.argsort(fp.t)
        out = []
        for i, (ray_t, clear) in enumerate(self._edges):
            if ray_t < since - self.window_s:
                continue  # no footprint of this window lies past it any more
            k = int(np.searchsorted(fp.t[order], ray_t))
            j = min(order[max(k - 1, 0) : k + 1], key=lambda j: abs(fp.t[j] - ray_t))
            if ray_t >= since and abs(fp.t[j] - ray_t) < EDGE_RAY_S:
                out.append((i, float(fp.s[j]), clear))
                continue
            step = self.warnings[i].step
            off = np.hypot(fp.xy[:, 0] - step.x, fp.xy[:, 1] - step.y)
            j = int(np.argmin(off))
            if off[j] < EDGE_NEAR_M:
                out.append((i, float(fp.s[j]), clear))
        return sorted(out, key=lambda e: e[1])

    def _measure_again(self, fp: Footprints, side: F64, warned: list[tuple[int, float, float]]) -> None:
        """Each warned step in the window measured again between the edges warned of
        beside it; its height replaced when measured on more footprints than before (on
        the weaker side: the first, ``find_edge``'s, had a short floor beyond, on a riser's
        foot at times; on as many there, on the stronger: a stair's second step has the
        same tread before it in every window), its direction kept. A step up found on its
        riser's foot (``MIN_FOOT_GROWTH``) clears a riser of the height measured, in
        ``warned`` too."""
        for n, (i, s, _) in enumerate(warned):
            floor_from = warned[n - 1][1] + warned[n - 1][2] if n > 0 else -np.inf
            to = warned[n + 1][1] if n + 1 < len(warned) else np.inf
            step = self.warnings[i].step
            height = step.height_m if step.direction == "up" else -step.height_m
            measured = measure_step(fp, side, s, height, floor_from, to, self.edge)
            if measured is None:
                continue
            jump, count = measured
            if count <= self._measured_on[i] or (jump > 0) != (step.direction == "up"):
                continue
            if not self.edge.min_step_m <= abs(jump) <= self.edge.max_step_m:
                continue
            if jump < 0 and -jump > MAX_DROP_GROWTH * self._first_height[i]:
                continue  # a stair's next step too, its tread unseen in the shadow
            low = step.z - step.height_m if step.direction == "up" else step.z
            self.warnings[i].step = replace(step, height_m=abs(jump), z=max(low, low + jump))
            self._measured_on[i] = count
            if jump >= MIN_FOOT_GROWTH * self._first_height[i]:
                clear = riser_clear(jump, fp.direction, self.edge)
                if clear > warned[n][2]:
                    warned[n] = (i, s, clear)
                    self._edges[i] = (self._edges[i][0], clear)

    @staticmethod
    def _same(a: Step, b: Step) -> bool:
        return a.direction == b.direction and float(np.hypot(a.x - b.x, a.y - b.y)) < SAME_STEP_M


def _wall_ahead(rays: RayPoints, fp: Footprints, now: float) -> bool:
    """Whether the beam's newest rays climb a wall ahead: hits well above the floor in
    the window (a riser's face is no higher than its step)."""
    recent = rays.t > now - WALL_S
    above = rays.point[recent, 2] > float(np.median(fp.z)) + WALL_ABOVE_M
    return np.count_nonzero(above) > WALL_SHARE * np.count_nonzero(recent)


def _front_jump(rays: RayPoints, fp: Footprints, edge: Edge, now: float) -> float | None:
    """The step's height as the newest rays see it: ``edge``'s when they lie on the floor
    before it or the one beyond it; None when they lie on neither (the beam on a wall's
    foot as a corner nears, a riser still climbed). Down a stair the fit's floor beyond
    can mix two treads (walk_stair_down seed 3: the wearer paused at the top, the beam
    on the first tread, the fit 19-22 cm down for 15): newest rays together on a floor
    between the two are the step down to it."""
    newest = fp.t > now - FRONT_S
    z = fp.z[newest]
    near = FRONT_SIGMAS * fp.sigma[newest]
    enough = FRONT_SHARE * np.count_nonzero(rays.t > now - FRONT_S)
    on = (np.abs(z - edge.level) < near) | (np.abs(z - edge.level - edge.jump) < near)
    if np.count_nonzero(on) >= enough:
        return edge.jump
    if edge.jump > 0 or not len(z):
        return None
    tread = float(np.median(z))
    between = edge.level + edge.jump < tread < edge.level - 2 * float(np.median(near))
    return tread - edge.level if between and np.count_nonzero(np.abs(z - tread) < near) >= enough else None
