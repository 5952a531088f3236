"""One live session: samples from a source, through the reorder buffer, into the
estimator; the pose at IMU rate, the map as keyframes become final, step warnings; and
at the end a ProcessResult like the batch method's, with the online figures.

Latencies are measured against the source's clock (the sample time it is now), from
the sample time of what they report on.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gtsam
import numpy as np
from scipy.spatial import cKDTree

from slam.config import Config
from slam.online.estimator import FinalKeyframe, OnlineEstimator, OnlineSettings
from slam.online.latency import LatencySummary
from slam.online.predictor import ImuPredictor
from slam.online.reorder import ReorderBuffer
from slam.online.sources import IMU, Source
from slam.online.spool import KeyframeSpool
from slam.online.stepwatch import StepWatch
from slam.result import Label, ProcessResult
from slam.smoother_map import ISOLATED_NEIGHBOURS, ISOLATED_RADIUS_M
from slam.steps import label_step_points
from slam.trajectory import Trajectory

F64 = np.ndarray


@dataclass
class Status:
    t: float  # sample time reached
    rate: float  # sample time per wall time so far
    update_ms: float  # mean over the last status period
    points: int
    steps: int


class LiveSession:
    def __init__(
        self,
        source: Source,
        config: Config,
        settings: OnlineSettings | None = None,
        reorder_delay_s: float | None = None,
        status: Callable[[Status], None] | None = None,
        status_every_s: float = 0.5,
        spool_dir: Path | None = None,
    ) -> None:
        """``spool_dir``: where the final keyframes are kept until the end (slam.online.spool)."""
        self.source = source
        self.config = config
        self.map = KeyframeSpool(spool_dir)
        self.watch = StepWatch(config, source.calibration, source.clock)
        self.estimator = OnlineEstimator(config, source.calibration, settings, on_final=self._final)
        self.predictor = ImuPredictor(self.estimator.params)
        self.reorder = ReorderBuffer(source.reorder_delay_s if reorder_delay_s is None else reorder_delay_s)
        self.status = status
        self.status_every_s = status_every_s
        self.stop_requested = False
        self.interrupted = False
        self.pose_latency = LatencySummary()
        self.map_latency = LatencySummary()
        self.loop_s = 0.0
        self.t_first = self.t_last = 0.0

    def _final(self, kf: FinalKeyframe) -> None:
        self.map.add(kf)
        rot = gtsam.Rot3(kf.rotation).toQuaternion()  # 6 us, scipy's from_matrix 120 us
        q = np.array([rot.x(), rot.y(), rot.z(), rot.w()])
        self.watch.add_pose(kf.t, q, kf.position)
        if len(kf.ray_t):
            self.map_latency.add(self.source.clock() - float(kf.ray_t.min()))

    def run(self) -> None:
        """Until the source ends or ``stop_requested`` is set (e.g. by a SIGINT handler)."""
        est, pred, reorder = self.estimator, self.predictor, self.reorder
        wall0 = time.perf_counter()
        next_status = wall0 + self.status_every_s
        n_keys = 0
        shown = (0, 0.0)  # updates (count, total s) at the last status line
        clock = self.source.clock
        first = True
        try:
            for sample in self.source:
                if first:
                    self.t_first, first = sample.t, False
                if sample.kind == IMU and pred.add(sample.t, sample.data):
                    self.pose_latency.add(clock() - sample.t)
                for s in reorder.push(sample):
                    self._feed(s)
                if est.counters.keyframes != n_keys:
                    n_keys = est.counters.keyframes
                    self._after_keyframe()
                if self.stop_requested:
                    break
                if self.status is not None and time.perf_counter() >= next_status:
                    next_status += self.status_every_s
                    self.status(self._status(wall0, shown))
                    shown = (est.updates.n, est.updates.total)
        except KeyboardInterrupt:
            self.interrupted = True
        # A stop that closes the source ends its iteration before the check above sees it.
        self.interrupted |= self.stop_requested
        if not self.interrupted:
            for s in reorder.flush():
                self._feed(s)
        est.finish()
        self.loop_s = time.perf_counter() - wall0

    def _feed(self, s: Any) -> None:
        self.t_last = s.t
        if s.kind == IMU:
            self.watch.add_imu(s.t, s.data)
            self.estimator.add_imu(s.t, s.data)
        else:
            self.watch.add_lidar(s.t, s.data)
            self.estimator.add_lidar(s.t, s.data)

    def _after_keyframe(self) -> None:
        state = self.estimator.latest_state()
        if state is not None:
            self.predictor.reset(*state)
        self.watch.check(self.estimator.window_poses(), None if state is None else state[2])

    def _status(self, wall0: float, since: tuple[int, float]) -> Status:
        n, total = self.estimator.updates.n - since[0], self.estimator.updates.total - since[1]
        elapsed = max(time.perf_counter() - wall0, 1e-9)
        return Status(
            t=self.t_last,
            rate=self.t_last / elapsed if self.t_last > 0 else 0.0,
            update_ms=total / n * 1e3 if n else float("nan"),
            points=self.map.n_points,
            steps=len(self.watch.warnings),
        )

    # ----------------------------------------------------------------- results
    def result(self) -> ProcessResult:
        t, rotation, position = self.map.poses()
        if len(t):
            traj = Trajectory.from_rotations(t, rotation, position)
        else:
            traj = Trajectory(np.zeros(1), np.zeros((1, 3)), np.array([[0.0, 0.0, 0.0, 1.0]]))
        points, point_t, plane = self.map.points()
        plane_labels = self.estimator.planes.labels()
        labels = np.full(len(points), Label.OTHER, dtype=np.int32)
        on = plane >= 0
        labels[on] = plane_labels[plane[on]]
        keep = self._not_isolated(points, plane)
        points, point_t, plane, labels = points[keep], point_t[keep], plane[keep], labels[keep]
        steps = [w.step for w in self.watch.warnings]
        labels = label_step_points(points, labels, steps, self.config.steps)
        return ProcessResult("online", traj, points, point_t, labels, steps, {"online": self.online_report()})

    @staticmethod
    def _not_isolated(points: F64, plane: F64) -> F64:
        """The batch smoother's rule: a point on no plane with too few neighbours goes."""
        keep = np.ones(len(points), dtype=bool)
        loose = np.flatnonzero(plane < 0)
        if len(loose):
            counts = cKDTree(points).query_ball_point(points[loose], ISOLATED_RADIUS_M, return_length=True)
            keep[loose[counts - 1 < ISOLATED_NEIGHBOURS]] = False
        return keep

    def online_report(self) -> dict[str, Any]:
        est = self.estimator
        duration = max(self.t_last - self.t_first, 0.0)
        alerts = np.array([w.latency_s for w in self.watch.warnings])
        c = est.counters
        planes = est.planes
        return {
            "realtime_factor": duration / self.loop_s if self.loop_s > 0 else float("nan"),
            "update_ms": {k: v * 1e3 for k, v in est.updates.stats().items()},
            "step_alert_latency_s": {
                "mean": float(alerts.mean()) if len(alerts) else float("nan"),
                "p95": float(np.percentile(alerts, 95)) if len(alerts) else float("nan"),
                "n": len(alerts),
            },
            "pose_latency_s": self.pose_latency.stats(),
            "map_latency_s": self.map_latency.stats(),
            "loop_s": self.loop_s,
            "interrupted": self.interrupted,
            "keyframe_hz": est.settings.keyframe_hz,
            "lag_s": est.settings.lag_s,
            "reorder": {"delay_s": self.reorder.delay_s, **self.reorder.stats.as_dict()},
            "keyframes": c.keyframes,
            "bridged_keyframes": c.bridged_keyframes,
            "reacquired": c.reacquired,
            "reacquire_failed": c.reacquire_failed,
            "rays_used": c.rays_used,
            "rays_unassociated": c.rays_unassociated,
            "rays_without_imu": c.rays_without_imu,
            "nonfinite_imu": c.nonfinite_imu,
            "recoveries": c.recoveries,
            "failures": c.failures[:20],
            "planes": {
                "created": planes.created,
                "merged": planes.merged,
                "returned": planes.returned,
                "dropped": planes.dropped,
            },
        }
