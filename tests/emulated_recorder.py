"""`hulidar record` on emulated devices, as a process of its own, for the tests that
kill it or starve it of disk: an ICM-20948 board on an emulated I2C bus and a TFmini Plus
on a pseudo-terminal, both serving a numpy walk in real time.

    python tests/emulated_recorder.py OUT SECONDS
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from drivers_walks import turning_walk

from drivers.devices import Factories
from drivers.emulated.board import imu_board
from drivers.emulated.tfmini_pty import TfminiPty
from slam.cli.record import record
from slam.config import load_config
from slam.errors import HulidarError


def main(out: str, seconds: float) -> int:
    walk = turning_walk(seconds=seconds + 2.0)
    start = time.monotonic_ns() + 300_000_000
    bus = imu_board(walk, start, "icm20948")
    with TfminiPty.from_walk(walk.lidar, start_ns=start) as lidar:
        config = load_config(
            overrides={
                "lidar_profile": "tfmini_plus",
                "devices": {
                    "lidar": {"driver": "tfmini_plus", "url": lidar.path},
                    "imu": {"driver": "icm20948", "url": "i2c:1:0x68"},
                    "barometer": {"driver": "bmp280", "url": "i2c:1:0x77"},
                },
            }
        )
        try:
            rec = record(
                config, out, seconds, Factories(bus=lambda n: bus), lambda line: print(line, flush=True)
            )
        except HulidarError as exc:
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return 1
    print(f"done {rec.seconds:.2f} {rec.reason}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], float(sys.argv[2])))
