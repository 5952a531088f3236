"""The devices a config names, opened and wrapped as sample sources for the recorder.

A source's ``read()`` returns the samples that arrived since the last call, waiting a
few tens of ms at most, so one thread a source keeps up with its device; its ``drops``
counts what was lost on the way (bad frames, samples polled too late, busy timeouts).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import serial
from smbus2 import SMBus

from drivers import lidarlite, tfmini
from drivers.bmp180 import Bmp180
from drivers.bmp280 import Bmp280
from drivers.clock import Clock, monotonic_ns
from drivers.errors import DeviceError
from drivers.i2c import Bus, BusFactory, I2CDevice, open_bus, parse_url
from drivers.icm20948 import Icm20948
from drivers.mpu9255 import Mpu9255
from drivers.samples import Sample
from drivers.serial_port import SerialFactory, open_serial
from slam.config import BarometerDevice, Config, ImuDevice, LidarDevice


@dataclass
class Factories:
    """How buses and ports are made: the real ones unless a test hands in emulators."""

    bus: BusFactory = SMBus
    serial: SerialFactory = serial.serial_for_url
    clock: Clock = monotonic_ns
    _buses: dict[int, Bus] = field(default_factory=dict)

    def i2c(self, bus: int) -> Bus:
        if bus not in self._buses:
            self._buses[bus] = open_bus(bus, self.bus)
        return self._buses[bus]


class Source:
    name: str
    kind: str  # "lidar", "imu" or "barometer"
    drops: int = 0

    def start(self) -> None:
        """Called once, when regular reading begins."""

    def read(self) -> list[Sample]:
        raise NotImplementedError

    def close(self) -> None:
        pass


class TfSource(Source):
    kind = "lidar"

    def __init__(self, spec: LidarDevice, make: Factories) -> None:
        model = tfmini.MODELS[spec.driver]
        port = open_serial(spec.url, spec.baud, f"{model.name} lidar", factory=make.serial)
        self.port = port
        self.lidar = tfmini.TfLidar(port, spec.driver, spec.url, spec.baud, make.clock)
        self.name = self.lidar.name
        try:
            self.lidar.configure(spec.rate_hz)
            self.lidar.probe()
        except DeviceError:
            port.close()
            raise

    @property
    def drops(self) -> int:  # type: ignore[override]
        return self.lidar.parser.bad_checksum

    def start(self) -> None:
        self.lidar.discard_input()

    def read(self) -> list[Sample]:
        return list(self.lidar.read())

    def close(self) -> None:
        self.port.close()


class LidarLiteSource(Source):
    kind = "lidar"

    def __init__(self, spec: LidarDevice, make: Factories) -> None:
        where = parse_url(spec.url, default_address=lidarlite.ADDRESS)
        version = "v3hp" if spec.driver == "lidarlite_v3hp" else "v3"
        device = I2CDevice(make.i2c(where.bus), where, f"LIDAR-Lite {version}")
        self.lidar = lidarlite.LidarLite(device, version, make.clock, spec.preset)
        self.name = self.lidar.name

    @property
    def drops(self) -> int:  # type: ignore[override]
        return self.lidar.counters.busy_timeouts

    def read(self) -> list[Sample]:
        out: list[Sample] = []
        deadline = time.monotonic() + 0.02
        while time.monotonic() < deadline:
            sample = self.lidar.measure()
            if sample is not None:
                out.append(sample)
        return out


class ImuSource(Source):
    """Accel/gyro through the chip's FIFO, and the magnetometer; a gap of more than 1.5
    periods between stamps counts the samples lost in it."""

    kind = "imu"

    def __init__(self, spec: ImuDevice, config: Config, make: Factories) -> None:
        where = parse_url(spec.url)
        chip = {"icm20948": ("ICM-20948", Icm20948), "mpu9255": ("MPU-9255", Mpu9255)}[spec.driver]
        device = I2CDevice(make.i2c(where.bus), where, chip[0])
        profile = config.imu_profile
        options = {} if spec.dlpf_cfg is None else {"dlpf_cfg": spec.dlpf_cfg}
        self.imu: Icm20948 | Mpu9255 = chip[1](
            device,
            rate_hz=profile.rate_hz,
            gyro_dps=profile.gyro_range_dps,
            accel_g=profile.accel_range_g,
            magnetometer=spec.magnetometer,
            clock=make.clock,
            **options,
        )
        self.name = self.imu.name
        self._last_ns: int | None = None
        self.drops = 0

    def start(self) -> None:
        self.imu.fifo.clear()  # what piled up since the setup is not part of the recording

    def read(self) -> list[Sample]:
        out: list[Sample] = []
        deadline = time.monotonic_ns() + 20_000_000
        while time.monotonic_ns() < deadline:
            imu, mag = self.imu.poll()
            if imu:
                gap = imu[0].t_ns - self._last_ns if self._last_ns is not None else 0
                if gap > 1.5 * self.imu.period_ns:  # FIFO overflowed (polled far too late)
                    self.drops += round(gap / self.imu.period_ns) - 1
                self._last_ns = imu[-1].t_ns
                out.extend(imu)
            if mag is not None:
                out.append(mag)
            time.sleep(0.008)  # the FIFO holds 42 samples (37 ms at 1125 Hz): a wide margin
        return out


class BarometerSource(Source):
    kind = "barometer"

    def __init__(self, spec: BarometerDevice, make: Factories) -> None:
        where = parse_url(spec.url)
        chip = {"bmp280": ("BMP280", Bmp280), "bmp180": ("BMP180", Bmp180)}[spec.driver]
        device = I2CDevice(make.i2c(where.bus), where, chip[0])
        self.baro: Bmp280 | Bmp180 = chip[1](device, make.clock)
        self.name = f"{chip[0]} at {where}"

    def read(self) -> list[Sample]:
        out: list[Sample] = []
        deadline = time.monotonic_ns() + 50_000_000
        while time.monotonic_ns() < deadline:
            sample = self.baro.poll()
            if sample is not None:
                out.append(sample)
            time.sleep(0.002)
        return out


def open_sources(
    config: Config, make: Factories, kinds: tuple[str, ...] = ("lidar", "imu", "barometer")
) -> list[Source]:
    """The configured devices among ``kinds``, probed and configured; on an error the ones
    already open are closed again."""
    devices = config.devices
    builders: list[Callable[[], Source]] = []
    if "lidar" in kinds and devices.lidar is not None:
        spec = devices.lidar
        if spec.driver.startswith("lidarlite"):
            builders.append(lambda: LidarLiteSource(spec, make))
        else:
            builders.append(lambda: TfSource(spec, make))
    if "imu" in kinds and devices.imu is not None:
        imu_spec = devices.imu
        builders.append(lambda: ImuSource(imu_spec, config, make))
    if "barometer" in kinds and devices.barometer is not None:
        baro_spec = devices.barometer
        builders.append(lambda: BarometerSource(baro_spec, make))
    if not builders:
        wanted = " or ".join(kinds)
        raise DeviceError(
            f"{config.source}: no {wanted} under `devices:`: name them, e.g. "
            "devices: {lidar: {driver: tfmini_plus, url: /dev/ttyUSB0}, "
            "imu: {driver: icm20948, url: 'i2c:1:0x68'}}"
        )
    sources: list[Source] = []
    try:
        for build in builders:
            sources.append(build())
    except BaseException:
        for s in sources:
            s.close()
        raise
    return sources


def pump(source: Source, out: queue.Queue, stop: threading.Event) -> None:
    """A reader thread's body: ``source``'s samples into ``out`` (a list per read) until
    ``stop``; a failure goes into ``out`` as the DeviceError that ends the session."""
    try:
        source.start()
        while not stop.is_set():
            got = source.read()
            if got:
                out.put(got)
    except DeviceError as exc:
        out.put(exc)
    except Exception as exc:  # a driver bug must still end the session loudly
        out.put(DeviceError(f"{source.name}: {type(exc).__name__}: {exc}"))
