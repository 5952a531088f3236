"""`--source device:CONFIG`: the online mode on the helmet's sensors, here an ICM-20948 on
an emulated I2C bus and a TFmini Plus on a pseudo-terminal serving a walk in real time."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from synthetic_walks import ROOM, sweep_walk

from drivers.devices import Factories
from drivers.emulated.board import imu_board
from drivers.emulated.tfmini_pty import TfminiPty
from slam.config import load_config
from slam.online.device import DeviceSource
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource


@pytest.mark.slow
def test_live_on_emulated_devices(tmp_path: Path) -> None:
    # The IMU at the rate the driver sets the chip to (icm20948 profile: 375 Hz): a walk
    # at 200 Hz served from its FIFO read 2.7 ms apart left the stamps 9.5 ms early.
    walk, _ = sweep_walk(duration=12.0, imu_hz=375.0, lidar_hz=100.0, range_noise=0.01)
    start = time.monotonic_ns() + 300_000_000
    bus = imu_board(walk, start, "icm20948")
    with TfminiPty.from_walk(walk.lidar, start_ns=start) as lidar:
        config_file = tmp_path / "helmet.yaml"
        config_file.write_text(
            yaml.safe_dump(
                {
                    "lidar_profile": "tfmini_plus",
                    "devices": {
                        "lidar": {"driver": "tfmini_plus", "url": lidar.path},
                        "imu": {"driver": "icm20948", "url": "i2c:1:0x68"},
                    },
                }
            )
        )
        source = DeviceSource(config_file, Factories(bus=lambda n: bus))
        session = LiveSession(source, load_config(config_file))

        def stop() -> None:
            session.stop_requested = True
            source.close()

        timer = threading.Timer(8.0, stop)
        timer.start()
        session.run()
        timer.cancel()
    result = session.result()
    report = session.online_report()
    assert report["interrupted"]
    assert report["keyframes"] > 100
    assert len(result.points) > 200
    assert report["reorder"]["dropped_late"] < 0.01 * report["reorder"]["received"]
    # The same walk replayed from memory: the devices' map within a small factor of it
    # (it was 7-28 cm against 1 cm while the reorder delay dropped the late IMU bursts;
    # now 0.67 cm, as the replay).
    replay = LiveSession(ReplaySource(walk, None), load_config(config_file))
    replay.run()
    replayed = ROOM.distance(replay.result().points).mean()
    live = ROOM.distance(result.points).mean()
    assert live < 1.5 * replayed + 0.002, (live, replayed)
    walk_seen = source.seen(session.t_last)
    assert len(walk_seen.imu) > 500 and len(walk_seen.lidar) > 300  # what arrived (the board drops some)
    # The pose carried at each IMU sample as it arrives, once there is an estimate (1.25 s
    # in: the start-up and the reorder delay). How soon in wall time is the machine's
    # load (p95 0.03 s idle, 1 s under four busy loops): tests/test_online_accuracy.py
    # has it in sample time.
    assert session.pose_latency.n >= np.count_nonzero(walk_seen.imu.t > 1.5)
