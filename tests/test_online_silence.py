"""A sensor that goes silent: the estimate runs on the other one and resumes cleanly."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic_walks import ROOM, sweep_walk

from slam.config import load_config
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource
from slam.result import ProcessResult
from slam.trajectory import Trajectory
from slam.walk import ImuSamples, LidarSamples, Walk


def _walk() -> tuple[Walk, Trajectory]:
    return sweep_walk(duration=14.0, gyro_bias=(0.0, 0.0, 0.00087), gyro_noise=0.002, range_noise=0.01)


def _run(walk: Walk) -> tuple[ProcessResult, LiveSession]:
    session = LiveSession(ReplaySource(walk, None), load_config())
    session.run()
    return session.result(), session


def _rotation_error_deg(result: ProcessResult, truth: Trajectory) -> np.ndarray:
    R, _ = truth.at(result.trajectory.t)
    rel = np.einsum("nji,njk->nik", R, result.trajectory.rotations())
    return np.degrees(Rotation.from_matrix(rel).magnitude())


def test_three_seconds_without_lidar() -> None:
    walk, truth = _walk()
    lid = walk.lidar
    keep = (lid.t < 5.0) | (lid.t > 8.0)
    result, session = _run(replace(walk, lidar=LidarSamples(lid.t[keep], lid.range[keep], lid.status[keep])))
    report = result.report["online"]
    assert report["recoveries"] == 0
    assert report["bridged_keyframes"] == 0  # the IMU carried on alone
    t = result.trajectory.t
    period = 1.0 / session.estimator.settings.keyframe_hz
    assert t[-1] > 13.8 and np.all(np.diff(t) < 1.5 * period)  # keyframes right through the silence
    err = _rotation_error_deg(result, truth)
    assert err[t > 9.0].mean() < 0.4  # back on the planes after the silence
    after = result.point_t > 8.0
    assert after.sum() > 2500
    assert ROOM.distance(result.points[after]).mean() < 0.015


def _without_imu(walk: Walk, t0: float, t1: float) -> Walk:
    imu = walk.imu
    keep = (imu.t < t0) | (imu.t > t1)
    return replace(walk, imu=ImuSamples(imu.t[keep], imu.gyro[keep], imu.accel[keep]))


@pytest.mark.parametrize("t0", [2.0, 5.0])
def test_a_lost_fifo_in_a_sweep_is_integrated_across(t0: float) -> None:
    """0.2 s without IMU, as an overflowing FIFO loses (512 bytes at 375 Hz, and the read
    after): no bridge, the samples either side integrated across. Bridged from 0.1 s on
    (before 9495882), the map was 9.1 and 15.9 cm here; the emulated devices' test under
    load 4.4 cm against 0.65."""
    walk, _ = _walk()
    whole = ROOM.distance(_run(walk)[0].points).mean()
    result, _ = _run(_without_imu(walk, t0, t0 + 0.2))
    report = result.report["online"]
    assert report["bridged_keyframes"] == 0 and report["recoveries"] == 0
    assert ROOM.distance(result.points).mean() < 1.3 * whole  # 1.14, 1.05


def test_imu_silence_is_bridged_by_lidar_time_keyframes() -> None:
    walk, truth = _walk()
    result, session = _run(_without_imu(walk, 6.0, 6.4))
    report = result.report["online"]
    period = 1.0 / session.estimator.settings.keyframe_hz
    gap = session.estimator.settings.imu_gap_s
    assert report["bridged_keyframes"] >= (0.35 - gap) / period  # from imu_gap_s into the 0.4 s silence
    assert report["recoveries"] == 0
    t = result.trajectory.t
    assert np.all(np.diff(t) <= gap + 1.5 * period)  # the silence is noticed after imu_gap_s
    err = _rotation_error_deg(result, truth)
    assert err[t > 7.3].mean() < 0.4  # the IMU resumed cleanly
    # 0.95 cm: the IMU factor across the silence; the held turn rate alone 1.8 cm
    assert ROOM.distance(result.points).mean() < 0.013


@pytest.mark.parametrize("silence_s", [1.0, 3.0])
def test_long_imu_silence_in_a_fast_sweep_is_reacquired_on_the_planes(silence_s: float) -> None:
    """A second of a sweep turning at up to 1.6 rad/s is more than a motion prior can
    bridge (it came back 73 deg off); the orientation is found again on the planes."""
    walk, truth = _walk()
    t_back = 6.0 + silence_s
    result, session = _run(_without_imu(walk, 6.0, t_back))
    report = result.report["online"]
    assert report["reacquired"] == 1 and report["reacquire_failed"] == 0
    assert report["recoveries"] == 0
    period = 1.0 / session.estimator.settings.keyframe_hz
    assert report["bridged_keyframes"] <= 0.3 / period + 1  # bridged no longer than bridge_max_s
    t = result.trajectory.t
    err = _rotation_error_deg(result, truth)
    assert err[t > t_back + 1.0].mean() < 1.0  # 0.31 deg after 1 s, 0.59 deg after 3 s
    assert t[-1] > 13.8
    after = result.point_t > t_back
    assert ROOM.distance(result.points[after]).mean() < 0.015  # 0.95 cm, 1.3 cm
