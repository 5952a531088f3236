"""`hulidar calibrate imu`: gyro bias and accelerometer offsets from a still period, read
from the config's IMU and written into a config file."""

from __future__ import annotations

import time
from datetime import UTC, datetime

import click
import numpy as np

from drivers.devices import Factories, ImuSource, open_sources
from drivers.inertial import G
from drivers.samples import ImuSample, walk_from_samples
from slam.config import ImuCalibration, load_config, update_config_file
from slam.errors import HulidarError
from slam.walk import ImuSamples

MAX_TILT_DEG = 5.0


class CalibrationError(HulidarError):
    """A still period that was not still, or not level."""


def still_calibration(
    imu: ImuSamples, max_gyro_std: float, max_tilt_deg: float = MAX_TILT_DEG
) -> ImuCalibration:
    """The mean gyro is its bias; the mean specific force minus +g on z is the accelerometer
    offset, which needs the IMU level (z up): a tilt beyond ``max_tilt_deg`` is refused,
    as is a period with the gyro moving more than ``max_gyro_std`` (rad/s, any axis)."""
    if len(imu) < 50:
        raise CalibrationError(f"only {len(imu)} IMU samples: record for longer (--seconds)")
    gyro_std = imu.gyro.std(axis=0).max()
    if gyro_std > max_gyro_std:
        raise CalibrationError(
            f"the IMU moved during the still period (gyro std {gyro_std:.3f} rad/s > {max_gyro_std:.3f}): "
            "keep the helmet still and try again"
        )
    accel = imu.accel.mean(axis=0)
    tilt = np.degrees(np.arccos(np.clip(accel[2] / np.linalg.norm(accel), -1.0, 1.0)))
    if tilt > max_tilt_deg:
        raise CalibrationError(
            f"the IMU is tilted {tilt:.1f} deg from level: lay the helmet level (IMU z up) for the "
            "accelerometer offsets"
        )
    bias = imu.gyro.mean(axis=0)
    offset = accel - np.array([0.0, 0.0, G])
    return ImuCalibration(
        gyro_bias=(float(bias[0]), float(bias[1]), float(bias[2])),
        accel_offset=(float(offset[0]), float(offset[1]), float(offset[2])),
        note=f"still period of {imu.t[-1] - imu.t[0]:.1f} s, {len(imu)} samples, "
        f"{datetime.now(UTC):%Y-%m-%dT%H:%M:%SZ}",
    )


def collect_imu(source: ImuSource, seconds: float) -> ImuSamples:
    samples: list[ImuSample] = []
    source.start()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        samples.extend(s for s in source.read() if isinstance(s, ImuSample))
    return walk_from_samples(samples).imu


@click.group(name="calibrate")
def command() -> None:
    """Calibration helpers that read the devices named in the config."""


@command.command(name="imu")
@click.option("--config", "config_path", type=click.Path(dir_okay=False), required=True)
@click.option("--seconds", type=float, default=10.0, show_default=True, help="length of the still period")
@click.option(
    "--write", "write_path", type=click.Path(dir_okay=False), default=None, help="config file to update"
)
@click.pass_context
def imu(ctx: click.Context, config_path: str, seconds: float, write_path: str | None) -> None:
    """Gyro bias and accelerometer offsets: keep the helmet still and level."""
    config = load_config(config_path)
    make = ctx.obj.get("factories") if isinstance(ctx.obj, dict) else None
    (source,) = open_sources(config, make or Factories(), kinds=("imu",))
    assert isinstance(source, ImuSource)
    click.echo(f"{source.name}: hold still for {seconds:g} s ...", err=True)
    try:
        samples = collect_imu(source, seconds)
    finally:
        source.close()
    cal = still_calibration(samples, config.smoother.stationary_gyro_rad_s)
    click.echo(f"gyro_bias: [{', '.join(f'{v:.6f}' for v in cal.gyro_bias)}]  # rad/s")
    click.echo(f"accel_offset: [{', '.join(f'{v:.5f}' for v in cal.accel_offset)}]  # m/s^2")
    if write_path:
        update_config_file(write_path, "imu_calibration", cal.model_dump())
        click.echo(f"written to {write_path} (imu_calibration)", err=True)
