"""`hulidar info` on a clean walk: what it reports, as a table and as JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from slam.bag import write_walk
from slam.config import load_config
from slam.csv_walk import write_csv_walk
from slam.mounting import calibration_from_config
from slam.walk import ImuSamples, LidarSamples, Walk, status_from_ranges


def _walk() -> Walk:
    """2 s standing still, then 3 s of nodding; a lidar sweeping 1-3 m with dropouts."""
    rng = np.random.default_rng(2)
    t = np.arange(5 * 375) / 375
    gyro = rng.normal(0, 0.003, (len(t), 3)) + np.array([0.05, -0.02, 0.01])
    accel = rng.normal(0, 0.03, (len(t), 3)) + np.array([0.0, 0.0, 9.81])
    moving = t >= 2.0
    gyro[moving, 1] += 0.8 * np.cos(2 * np.pi * (t[moving] - 2.0))
    accel[moving, 0] += 1.5 * np.cos(2 * np.pi * (t[moving] - 2.0))
    tl = np.arange(5 * 500) / 500
    ranges = 2.0 + np.sin(tl)
    ranges[::25] = np.inf
    return Walk(
        imu=ImuSamples(t, gyro, accel),
        lidar=LidarSamples(tl, ranges, status_from_ranges(ranges)),
        calibration=calibration_from_config(load_config()),
        t0_ns=1_700_000_000_000_000_000,
    )


def _info(path: Path, *args: str) -> str:
    run = subprocess.run(
        [sys.executable, "-m", "slam", "info", str(path), *args], capture_output=True, text=True
    )
    assert run.returncode == 0 and run.stderr == "", run.stderr
    return run.stdout


def test_info_reports_a_clean_walk(tmp_path: Path) -> None:
    path = write_walk(_walk(), tmp_path / "walk", load_config(), storage="mcap")
    info = json.loads(_info(path, "--json"))
    assert info["kind"] == "rosbag2, mcap"
    assert abs(info["duration_s"] - (5 - 1 / 500)) < 1e-9  # the last range ends the walk
    topics = {t["name"]: (t["type"], t["count"], t["rate_hz"]) for t in info["topics"]}
    assert topics["/imu/data_raw"][:2] == ("sensor_msgs/msg/Imu", 1875)
    assert topics["/lidar/range"][:2] == ("sensor_msgs/msg/Range", 2500)
    assert abs(topics["/imu/data_raw"][2] - 375) < 0.01 and abs(topics["/lidar/range"][2] - 500) < 0.01
    assert topics["/tf_static"] == ("tf2_msgs/msg/TFMessage", 1, None)
    assert all(g["count"] == 0 for g in info["gaps"].values())
    ((start, end),) = info["stationary"]["periods"]
    assert start == 0.0 and abs(end - 2.0) < 0.01
    assert info["range_status"] == {"ok": 2400, "no_return": 100, "too_close": 0, "invalid": 0}
    assert info["repairs"] == []
    cal = info["calibration"]
    assert cal["source"] == "tf_static" and np.allclose(cal["lidar_xyz"], [0.10, 0.0, 0.03])
    table = _info(path)
    assert "/imu/data_raw  sensor_msgs/msg/Imu" in table
    assert "stationary: 1 period(s), 2.00 s in all: 0.00-2.00 s" in table
    assert "no return 100 (4.0 %)" in table and "calibration (tf_static)" in table


def test_info_on_a_csv_folder(tmp_path: Path) -> None:
    info = json.loads(_info(write_csv_walk(_walk(), tmp_path / "csv"), "--json"))
    assert info["kind"] == "csv" and info["calibration"]["source"] == "config"
    assert [(t["name"], t["count"]) for t in info["topics"]] == [("imu.csv", 1875), ("lidar.csv", 2500)]
