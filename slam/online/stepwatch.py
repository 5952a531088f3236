"""Step warnings while walking: the virtual cane's detector (slam.steps) run again and
again over a trailing window of the newest samples, placed with the newest estimate;
a step is warned of the first time it is seen, and counted once however many windows
see it again."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from slam.config import Config
from slam.floor_profile import segment_profile
from slam.result import Step
from slam.steps import footprints, steps_of, walking_times
from slam.trajectory import Trajectory
from slam.walk import Calibration, ImuSamples, LidarSamples, Walk

# A step seen again lies this close (m, horizontally) to the first sighting.
SAME_STEP_M = 0.4


@dataclass
class Warning:
    step: Step
    latency_s: float  # from the sample time of the beam crossing the edge


@dataclass
class StepWatch:
    config: Config
    calibration: Calibration
    clock: Callable[[], float]  # the sample time it is now
    window_s: float = 3.0
    every_s: float = 0.1
    warnings: list[Warning] = field(default_factory=list)
    _imu: deque[tuple[float, tuple[float, ...]]] = field(default_factory=deque)
    _lidar: deque[tuple[float, float, float]] = field(default_factory=deque)
    _poses: deque[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=deque)
    _next: float = -np.inf
    detector_errors: int = 0

    def add_imu(self, t: float, data: tuple[float, ...]) -> None:
        self._imu.append((t, data))

    def add_lidar(self, t: float, data: tuple[float, ...]) -> None:
        self._lidar.append((t, data[0], data[1]))

    def check(self, poses: list[tuple[float, np.ndarray, np.ndarray]]) -> list[Warning]:
        """``poses``: (t, quaternion xyzw, position) of the keyframes not yet final (the
        final ones come through ``add_pose``), at the current estimate. New warnings."""
        if not self._imu or self._imu[-1][0] < self._next:
            return []
        now = self._imu[-1][0]
        self._next = now + self.every_s
        start = now - self.window_s
        for q in (self._imu, self._lidar, self._poses):
            while q and q[0][0] < start:
                q.popleft()
        track = list(self._poses) + [p for p in poses if not self._poses or p[0] > self._poses[-1][0]]
        if len(track) < 2 or len(self._imu) < 64 or not self._lidar:
            return []
        imu = np.array([(s[0], *s[1]) for s in self._imu])
        lidar = np.array(self._lidar)
        walk = Walk(
            ImuSamples(imu[:, 0], imu[:, 1:4], imu[:, 4:7]),
            LidarSamples(lidar[:, 0], lidar[:, 1], lidar[:, 2].astype(np.uint8)),
            self.calibration,
        )
        traj = Trajectory(
            np.array([p[0] for p in track]), np.array([p[2] for p in track]), np.array([p[1] for p in track])
        )
        if not len(walking_times(walk)[0]):
            return []  # standing: the cane has no path to follow
        fp = footprints(walk, traj, self.config)
        if len(fp) < 2 * self.config.steps.min_segment_rays:
            return []
        try:
            found = steps_of(segment_profile(fp, traj, self.config.steps))
        except (IndexError, ValueError):  # a window the detector cannot segment: wait for more
            self.detector_errors += 1
            return []
        new = []
        for step in found:
            if not any(self._same(step, w.step) for w in self.warnings):
                w = Warning(step, self.clock() - step.t)
                self.warnings.append(w)
                new.append(w)
        return new

    def add_pose(self, t: float, quaternion: np.ndarray, position: np.ndarray) -> None:
        """A keyframe that is final."""
        self._poses.append((t, quaternion, position))

    @staticmethod
    def _same(a: Step, b: Step) -> bool:
        return a.direction == b.direction and float(np.hypot(a.x - b.x, a.y - b.y)) < SAME_STEP_M
