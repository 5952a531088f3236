"""Rays to points, and plane labels of the points."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation
from synthetic_walks import ROOM, sweep_walk

from slam.mapper import label_points, ray_points
from slam.result import Label
from slam.trajectory import Trajectory
from slam.walk import Calibration, ImuSamples, LidarSamples, RangeStatus, Walk


def test_ray_points_place_each_ok_ray_with_the_lever_arm():
    quat = Rotation.from_euler("z", 90, degrees=True).as_quat()
    traj = Trajectory(np.array([0.0, 10.0]), np.array([[1.0, 2.0, 3.0]] * 2), np.array([quat, quat]))
    status = np.array([RangeStatus.OK, RangeStatus.NO_RETURN, RangeStatus.OK], dtype=np.uint8)
    walk = Walk(
        imu=ImuSamples(np.array([0.0, 10.0]), np.zeros((2, 3)), np.zeros((2, 3))),
        lidar=LidarSamples(np.array([1.0, 2.0, 3.0]), np.array([2.0, np.inf, 0.5]), status),
        calibration=Calibration(lidar_translation=np.array([0.1, 0.0, 0.03])),
    )
    rays = ray_points(walk, traj)
    np.testing.assert_array_equal(rays.index, [0, 2])
    np.testing.assert_allclose(rays.origin[0], [1.0, 2.1, 3.03], atol=1e-12)
    np.testing.assert_allclose(rays.direction[0], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(rays.point, [[1.0, 4.1, 3.03], [1.0, 2.6, 3.03]], atol=1e-12)
    np.testing.assert_allclose(rays.t, [1.0, 3.0])


def _true_labels(points: np.ndarray) -> np.ndarray:
    out = np.full(len(points), Label.WALL, dtype=np.int32)
    out[np.abs(points[:, 2] - ROOM.lo[2]) < 1e-4] = Label.FLOOR
    out[np.abs(points[:, 2] - ROOM.hi[2]) < 1e-4] = Label.CEILING
    return out


def test_labels_find_floor_walls_and_ceiling():
    walk, truth = sweep_walk(30.0, yaw_amp=1.4, pitch_amp=1.0, range_noise=0.0)
    rays = ray_points(walk, truth)
    expected = _true_labels(rays.point)
    assert (
        np.count_nonzero(expected == Label.FLOOR) > 500 and np.count_nonzero(expected == Label.CEILING) > 500
    )
    labels = label_points(rays.point, rays.direction, eye_z=0.0)
    for label in (Label.FLOOR, Label.WALL, Label.CEILING):
        sel = expected == label
        agree = np.mean(labels[sel] == label)
        print(f"{label.name}: {agree:.3f} of {sel.sum()} points")
        assert agree > 0.95


def test_a_level_sweep_ring_on_the_walls_is_no_floor_or_ceiling():
    walk, truth = sweep_walk(20.0, yaw_amp=1.4, pitch_amp=0.12, range_noise=0.01)
    rays = ray_points(walk, truth)
    labels = label_points(rays.point, rays.direction, eye_z=0.0)
    assert not np.isin(labels, [Label.FLOOR, Label.CEILING]).any()
    assert np.mean(labels == Label.WALL) > 0.95
