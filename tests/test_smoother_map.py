"""The smoother's map: isolated outliers go, clutter (rays on no plane) stays."""

from __future__ import annotations

import numpy as np
from synthetic_imu import sweep_imu

from slam.activity import moving_mask, standing_intervals
from slam.config import load_config
from slam.result import Label
from slam.smoother_map import label_map, range_residuals
from slam.walk import ImuSamples


def test_isolated_points_go_and_clutter_lines_stay() -> None:
    rng = np.random.default_rng(5)
    wall = np.column_stack([np.full(2000, 2.0), rng.uniform(-1, 1, 2000), rng.uniform(-1, 1, 2000)])
    # A sweep line across a box: points 5 mm apart, on no plane landmark.
    clutter = np.column_stack([np.linspace(0.5, 1.5, 200), np.full(200, 0.3), np.full(200, -0.5)])
    outliers = rng.uniform(-3, 3, (20, 3)) + np.array([0.0, 0.0, 5.0])  # far from everything
    points = np.vstack([wall, clutter, outliers])
    index = np.arange(len(points))
    plane_of = np.concatenate([np.zeros(2000, dtype=np.int64), np.full(220, -1)])
    planes = np.array([[1.0, 0.0, 0.0, -2.0]])
    labels, keep, plane_labels = label_map(points, index, index, plane_of, planes, eye_z=0.0)
    assert plane_labels.tolist() == [Label.WALL]
    assert np.all(labels[:2000] == Label.WALL) and np.all(labels[2000:] == Label.OTHER)
    assert np.all(keep[:2200]) and not np.any(keep[2200:])


def test_range_residuals_against_each_ray_plane() -> None:
    origin = np.zeros((3, 3))
    direction = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    ranges = np.array([2.05, 1.68, 3.0])
    planes = np.array([[1.0, 0, 0, -2.0], [0, 0, 1.0, 1.7]])
    r = range_residuals(origin, direction, ranges, np.array([0, 1, -1]), planes)
    np.testing.assert_allclose(r[:2], [0.05, -0.02], atol=1e-12)
    assert np.isnan(r[2])


def test_walking_is_told_from_head_sweeps() -> None:
    config = load_config()
    imu, _ = sweep_imu(config, 20.0, np.zeros(3), seed=1)
    assert standing_intervals(imu) == [(imu.t[0], imu.t[-1])]
    # The same head, bobbing 3 cm at a 1.8 Hz gait from t = 8 s to 16 s.
    t = imu.t
    gait = (t > 8.0) & (t < 16.0)
    bob = np.where(gait, 0.015 * (2 * np.pi * 1.8) ** 2 * np.cos(2 * np.pi * 1.8 * t), 0.0)
    walking = ImuSamples(
        t, imu.gyro, imu.accel + bob[:, None] * imu.accel / np.linalg.norm(imu.accel, axis=1)[:, None]
    )
    moving = moving_mask(walking)
    assert moving[(t > 9.5) & (t < 14.5)].all()
    assert not moving[(t < 6.0) | (t > 18.0)].any()
