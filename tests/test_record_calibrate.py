"""`hulidar calibrate imu` on an emulated still IMU, and the recovery of a bag whose last
commit was cut half-way."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from drivers.devices import Factories
from drivers.emulated.board import imu_board
from drivers.inertial import G
from slam.bag_stream import StreamingBagWriter, recover
from slam.cli import cli
from slam.cli.calibrate import CalibrationError, still_calibration
from slam.config import load_config
from slam.mounting import calibration_from_config
from slam.walk import ImuSamples, Walk

BIAS = np.array([0.012, -0.034, 0.0056])  # rad/s
OFFSET = np.array([0.15, -0.08, 0.21])  # m/s^2


def still_walk(seconds: float, tilt_deg: float = 0.0, shake: float = 0.0, seed: int = 2) -> Walk:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1 / 375.0)
    tilt = np.radians(tilt_deg)
    up = np.array([np.sin(tilt), 0.0, np.cos(tilt)]) * G
    gyro = BIAS + rng.normal(0, 2e-3, (len(t), 3)) + shake * np.sin(2 * np.pi * 2 * t)[:, None]
    accel = up + OFFSET + rng.normal(0, 0.02, (len(t), 3))
    from slam.walk import LidarSamples

    return Walk(ImuSamples(t, gyro, accel), LidarSamples(np.zeros(1), np.ones(1), np.zeros(1)))


def test_calibrate_imu_writes_the_offsets_into_the_config(tmp_path: Path) -> None:
    walk = still_walk(3.0)
    bus = imu_board(walk, time.monotonic_ns(), "icm20948")
    cfg = tmp_path / "helmet.yaml"
    cfg.write_text(
        "# my helmet\ndevices:\n  imu: {driver: icm20948, url: 'i2c:1:0x68', magnetometer: false}\n"
    )
    args = ["calibrate", "imu", "--config", str(cfg), "--seconds", "1.5", "--write", str(cfg)]
    cli.main(args, standalone_mode=False, obj={"factories": Factories(bus=lambda n: bus)})
    text = cfg.read_text()
    assert text.startswith("# my helmet") and "imu_calibration:" in text  # the rest of the file is kept
    cal = load_config(cfg).imu_calibration
    np.testing.assert_allclose(cal.gyro_bias, BIAS, atol=3e-4)  # counts of 2.7e-4 rad/s, noise averaged
    np.testing.assert_allclose(cal.accel_offset, OFFSET, atol=3e-3)
    assert "still period of 1." in cal.note


def test_a_moving_or_tilted_imu_is_refused() -> None:
    with pytest.raises(CalibrationError, match="the IMU moved during the still period"):
        still_calibration(still_walk(2.0, shake=0.1).imu, max_gyro_std=0.02)
    with pytest.raises(CalibrationError, match=r"tilted 1\d\.\d deg from level"):
        still_calibration(still_walk(2.0, tilt_deg=10.0).imu, max_gyro_std=0.02)
    with pytest.raises(CalibrationError, match="record for longer"):
        still_calibration(still_walk(0.05).imu, max_gyro_std=0.02)


def test_recover_rolls_back_a_commit_cut_half_way(tmp_path: Path) -> None:
    """A process killed inside a large transaction leaves a hot journal and pages of the
    unfinished transaction in the database; recover() rolls them back, and the bag reads
    with what was flushed before."""
    config = load_config()
    out = tmp_path / "walk"
    bag = StreamingBagWriter(out, config.topics, calibration_from_config(config), ("imu",))
    for i in range(200):
        bag.imu(1_700_000_000_000_000_000 + i * 2_666_667, (0.0, 0.0, 0.0), (0.0, 0.0, G))
    bag.flush()
    db = next(out.glob("*.db3"))
    script = (
        "import os, sqlite3, sys\n"
        "con = sqlite3.connect(sys.argv[1])\n"
        "con.execute('PRAGMA cache_size=10')\n"  # spill dirty pages into the file mid-transaction
        "con.execute('BEGIN')\n"
        "for i in range(3000):\n"
        "    con.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (2, ?, ?)',\n"
        "                (i, bytes(300)))\n"
        "os._exit(9)\n"
    )
    subprocess.run([sys.executable, "-c", script, str(db)], check=False)
    assert db.with_name(db.name + "-journal").exists()
    assert recover(out)
    assert not db.with_name(db.name + "-journal").exists()
    with AnyReader([out]) as reader:
        assert reader.topics["/imu/data_raw"].msgcount == 200
        assert sum(1 for _ in reader.messages()) == 201  # and /tf_static
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)


def test_recover_brings_metadata_up_to_the_database(tmp_path: Path) -> None:
    """Killed between a commit and the metadata rewrite: the database holds more than
    metadata.yaml says; recover() counts again."""
    config = load_config()
    out = tmp_path / "walk"
    bag = StreamingBagWriter(out, config.topics, calibration_from_config(config), ("imu",))
    for i in range(50):
        bag.imu(1_700_000_000_000_000_000 + i * 2_666_667, (0.0, 0.0, 0.0), (0.0, 0.0, G))
    bag.flush()
    for i in range(50, 80):
        bag.imu(1_700_000_000_000_000_000 + i * 2_666_667, (0.0, 0.0, 0.0), (0.0, 0.0, G))
    assert bag.writer.storage is not None
    bag.writer.storage.conn.commit()  # committed, metadata not rewritten: then the kill
    with AnyReader([out]) as reader:
        assert reader.topics["/imu/data_raw"].msgcount == 50
    assert recover(out)
    with AnyReader([out]) as reader:
        assert reader.topics["/imu/data_raw"].msgcount == 80
        assert reader.duration == 79 * 2_666_667 + 1
    assert not recover(out)  # nothing left to do
