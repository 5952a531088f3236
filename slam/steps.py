"""Steps up and down from the floor under the beam (the virtual cane).

The footprints of the floor rays, placed with a trajectory, are segmented along the path
(slam.floor_profile); every significant jump of the floor between two segments is a
step. Its edge is where the footprints cross the boundary (x, y) at the top of the riser
(z, the higher of the two fits there), its height the jump, its direction that of the
floor beyond the edge in the footprint's travel, its time the first crossing. A head
nodding over one edge crosses it at one place along the path, so it is one step.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from slam import paper
from slam.activity import moving_mask
from slam.config import Config, StepSettings
from slam.floor_profile import Footprints, Path, Profile, floor_footprints, segment_profile
from slam.mapper import ray_points
from slam.result import Label, Step
from slam.trajectory import Trajectory
from slam.walk import Walk

F64 = NDArray[np.float64]
Detector = Literal["smoother", "paper"]
_EDGE_RAYS = 4  # footprints that place an edge


def walking_times(walk: Walk) -> tuple[F64, F64]:
    """(start, end) arrays of the stretches the wearer walks (the IMU's step band)."""
    moving = moving_mask(walk.imu) if len(walk.imu) > 30 else np.zeros(len(walk.imu), dtype=bool)
    edges = np.diff(np.concatenate([[0], moving.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return walk.imu.t[starts], walk.imu.t[ends]


def footprints(walk: Walk, trajectory: Trajectory, config: Config) -> Footprints:
    """The floor footprints of a walk placed with ``trajectory``."""
    lidar = config.lidar_profile
    rays = ray_points(walk, trajectory)
    return floor_footprints(rays, Path.of(trajectory), lidar.sigma, lidar.sigma_per_m, config.steps)


def profile(walk: Walk, trajectory: Trajectory, config: Config) -> Profile:
    """The segmented floor profile of a walk."""
    return segment_profile(footprints(walk, trajectory, config), trajectory, config.steps)


def steps_of(prof: Profile) -> list[Step]:
    """The steps of a segmented profile."""
    fp = prof.footprints
    out = []
    for change in prof.steps:
        a, b = prof.segments[change.before], prof.segments[change.after]
        # the floor before the edge ends at it, whether the riser rises from it or the
        # floor beyond (lower) starts only after the edge's shadow
        i = int(np.searchsorted(fp.s, change.s))
        near = slice(max(i - _EDGE_RAYS, 0), max(i, 1))
        x, y = fp.xy[near].mean(axis=0)
        beyond = fp.t[i : i + 2 * _EDGE_RAYS]  # the first crossing: the first ray past the edge
        top = max(float(a.at(change.s)), float(b.at(change.s)))
        out.append(
            Step(
                t=float(beyond.min() if len(beyond) else fp.t[near].min()),
                x=float(x),
                y=float(y),
                z=top,
                height_m=abs(change.jump),
                direction="up" if change.jump > 0 else "down",
            )
        )
    return sorted(out, key=lambda s: s.t)


def detect_steps(
    walk: Walk, trajectory: Trajectory, config: Config, detector: Detector = "smoother"
) -> list[Step]:
    """Steps in ``walk`` with its ``trajectory``: by the changepoint segmentation along
    the path ("smoother"), or by the paper's sliding-window gradient over time ("paper",
    slam.paper.detect_steps) on the same floor footprints."""
    if detector == "paper":
        fp = footprints(walk, trajectory, config)
        order = np.argsort(fp.t, kind="stable")
        points = np.column_stack([fp.xy, fp.z])[order]
        return paper.detect_steps(fp.t[order], points, config.paper).steps
    return steps_of(profile(walk, trajectory, config))


def label_step_points(
    points: F64, labels: NDArray[np.int32], steps: list[Step], settings: StepSettings
) -> NDArray[np.int32]:
    """``labels`` with the points on each step's riser and near its edge (within
    ``label_radius_m`` horizontally, between the lower floor and the top) marked
    STEP_UP or STEP_DOWN, as the paper colours them."""
    out = labels.copy()
    if not steps or not len(points):
        return out
    edges = np.array([[s.x, s.y] for s in steps])
    top = np.array([s.z for s in steps])
    low = top - np.array([s.height_m for s in steps])
    up = np.array([s.direction == "up" for s in steps])
    kind = np.where(up, Label.STEP_UP, Label.STEP_DOWN).astype(np.int32)
    margin = 0.5 * settings.label_radius_m
    for k in range(len(steps)):  # a handful of steps, each vectorised over the points
        near = np.hypot(*(points[:, :2] - edges[k]).T) <= settings.label_radius_m
        near &= (points[:, 2] >= low[k] - margin) & (points[:, 2] <= top[k] + margin)
        out[near] = kind[k]
    return out
