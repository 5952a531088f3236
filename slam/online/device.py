"""The helmet's sensors as a live source: the config's devices (drivers.devices), one
reader thread each (as the recorder does), their samples in arrival order on the host's
monotonic clock. What arrived is spooled to disk (slam.online.spool: 20-45 kB per second
of walk, too much to hold for hours), so that the outputs can describe it."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from drivers.devices import Factories, open_sources, pump
from drivers.errors import DeviceError
from drivers.samples import ImuSample, RangeSample
from slam.config import Config, load_config
from slam.mounting import calibration_from_config
from slam.online.sources import IMU, LIDAR, Sample
from slam.online.spool import RowSpool
from slam.walk import ImuSamples, LidarSamples, Walk


class DeviceSource:
    # The IMU's FIFO arrives in bursts, its samples 31 ms late (p50; p95 48 ms, 162 ms when
    # the estimator holds the reader threads back), the lidar's within 1 ms: a 20 ms
    # reorder delay dropped 25 % of the samples as late (the emulated ICM-20948 + TFmini
    # test's map: 7-13 cm), 0.25 s drops none (1.2 cm).
    reorder_delay_s = 0.25

    def __init__(
        self, config_file: Path, make: Factories | None = None, spool_dir: Path | None = None
    ) -> None:
        """``config_file``: a config with a ``devices:`` section; ``make``: the buses and
        ports (emulated ones in tests); ``spool_dir``: where the samples are kept."""
        self.config: Config = load_config(config_file)
        self.calibration = calibration_from_config(self.config)
        self.make = make or Factories()
        self.name = f"devices of {config_file}"
        self.t0_ns = 0
        self._stop = threading.Event()
        cal = self.config.imu_calibration
        self._gyro_bias, self._accel_offset = np.array(cal.gyro_bias), np.array(cal.accel_offset)
        self._imu = RowSpool(7, spool_dir)  # t, gx, gy, gz, ax, ay, az per sample
        self._lidar = RowSpool(3, spool_dir)  # t, range, status

    def clock(self) -> float:
        return (self.make.clock() - self.t0_ns) * 1e-9

    def close(self) -> None:
        self._stop.set()

    def __iter__(self) -> Iterator[Sample]:
        sources = open_sources(self.config, self.make, kinds=("lidar", "imu"))
        inbox: queue.Queue = queue.Queue()
        threads = [threading.Thread(target=pump, args=(s, inbox, self._stop), daemon=True) for s in sources]
        self.t0_ns = self.make.clock()
        for th in threads:
            th.start()
        try:
            while not self._stop.is_set():
                try:
                    got = inbox.get(timeout=0.05)
                except queue.Empty:
                    continue
                if isinstance(got, DeviceError):
                    raise got
                for s in got:
                    out = self._convert(s)
                    if out is not None:
                        yield out
        finally:
            self._stop.set()
            for th in threads:
                th.join(timeout=1.0)
            for s in sources:
                s.close()

    def _convert(self, s: object) -> Sample | None:
        if isinstance(s, ImuSample):
            t = (s.t_ns - self.t0_ns) * 1e-9
            g = np.subtract(s.gyro, self._gyro_bias)
            a = np.subtract(s.accel, self._accel_offset)
            row = (*g.tolist(), *a.tolist())
            self._imu.add_row(t, *row)
            return Sample(t, IMU, row)
        if isinstance(s, RangeSample):
            t = (s.t_ns - self.t0_ns) * 1e-9
            self._lidar.add_row(t, s.range_m, float(s.status))
            return Sample(t, LIDAR, (s.range_m, float(s.status)))
        return None  # magnetometer, barometer: not used online

    def seen(self, t_end: float) -> Walk:
        imu, lidar = self._imu.read(), self._lidar.read()
        imu, lidar = imu[np.argsort(imu[:, 0], kind="stable")], lidar[np.argsort(lidar[:, 0], kind="stable")]
        return Walk(
            ImuSamples(imu[:, 0], imu[:, 1:4], imu[:, 4:7]),
            LidarSamples(lidar[:, 0], lidar[:, 1], lidar[:, 2].astype(np.uint8)),
            self.calibration,
            t0_ns=self.t0_ns,
            source=self.name,
        )
