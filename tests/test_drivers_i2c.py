"""The I2C drivers against register models on an emulated bus: identification, setup,
scaling to SI, axes, timing rules and the bus rules each device needs."""

from __future__ import annotations

import errno
import time

import numpy as np
import pytest
from drivers_walks import turning_walk

from drivers import bmp180, bmp280, lidarlite
from drivers.emulated.barometers import BMP180_EXAMPLE, BMP280_EXAMPLE, Bmp180Model, Bmp280Model
from drivers.emulated.board import imu_board, lidarlite_bus
from drivers.emulated.bus import EmulatedBus
from drivers.emulated.lidarlite import LidarLiteModel
from drivers.errors import DeviceError
from drivers.i2c import I2CAddress, I2CDevice, open_bus, parse_url
from drivers.icm20948 import Icm20948
from drivers.inertial import AK09916_TO_IMU, AK8963_TO_IMU
from drivers.mpu9255 import Mpu9255
from drivers.samples import ImuSample, MagSample
from slam.walk import PressureSamples, RangeStatus, Walk


def device(bus: EmulatedBus, address: int, name: str) -> I2CDevice:
    return I2CDevice(bus, I2CAddress(1, address), name)


def test_bmp280_compensation_reproduces_boschs_worked_example() -> None:
    temp, t_fine, p = bmp280.compensate(BMP280_EXAMPLE, 519888, 415148)
    assert (temp, t_fine) == (2508, 128422)
    assert p == 25767233 and p / 256 == pytest.approx(100653.25, abs=0.01)


def test_bmp180_compensation_reproduces_boschs_worked_example() -> None:
    assert bmp180.compensate(BMP180_EXAMPLE, 27898, 23843, 0) == (150, 69964)


def test_bmp280_reads_the_served_pressure() -> None:
    start = time.monotonic_ns()
    bus = EmulatedBus({0x77: Bmp280Model(PressureSamples([0.0], [98765.4]), start)})
    baro = bmp280.Bmp280(device(bus, 0x77, "BMP280"))
    sample = baro.poll()
    assert sample is not None
    assert sample.pascal == pytest.approx(98765.4, abs=0.3)  # one ADC step is ~0.16 Pa
    assert sample.temperature_c == pytest.approx(25.08)


def test_bmp180_waits_for_each_conversion() -> None:
    model = Bmp180Model(PressureSamples([0.0], [100234.0]), time.monotonic_ns())
    baro = bmp180.Bmp180(device(EmulatedBus({0x77: model}), 0x77, "BMP180"))
    got = []
    deadline = time.monotonic() + 1.0
    while len(got) < 3 and time.monotonic() < deadline:
        s = baro.poll()
        if s is not None:
            got.append(s)
        time.sleep(0.001)
    assert len(got) == 3
    assert model.early_reads == 0
    assert [s.pascal for s in got] == pytest.approx([100234.0] * 3, abs=1.0)
    assert got[0].temperature_c == 15.0


def test_a_wrong_chip_id_names_what_was_read_and_expected() -> None:
    bus = EmulatedBus({0x77: Bmp280Model(None, 0, chip_id=0x55)})
    with pytest.raises(DeviceError) as err:
        bmp280.Bmp280(device(bus, 0x77, "BMP280"))
    msg = str(err.value)
    assert "\n" not in msg
    assert "BMP280 at i2c:1:0x77" in msg and "reads 0x55" in msg and "expected 0x58" in msg


def test_a_missing_device_is_a_nack_error_that_suggests_i2cdetect() -> None:
    with pytest.raises(DeviceError, match=r"no answer \(NACK\).*i2cdetect -y 1"):
        Icm20948(device(EmulatedBus({}), 0x68, "ICM-20948"))


def test_bus_opening_errors_say_what_to_check() -> None:
    with pytest.raises(DeviceError, match=r"no /dev/i2c-97: .*raspi-config"):
        open_bus(97)  # the real smbus2 on a bus this machine does not have

    def denied(bus: int) -> EmulatedBus:
        raise PermissionError(errno.EACCES, "Permission denied", f"/dev/i2c-{bus}")

    with pytest.raises(DeviceError, match=r"permission denied on /dev/i2c-1: add your user to the i2c group"):
        open_bus(1, denied)


def test_urls() -> None:
    assert parse_url("i2c:1:0x62") == I2CAddress(1, 0x62)
    assert parse_url("i2c:0:104") == I2CAddress(0, 0x68)
    assert parse_url("i2c:1", default_address=0x62) == I2CAddress(1, 0x62)
    with pytest.raises(DeviceError, match="i2c:<bus>:<address>"):
        parse_url("/dev/i2c-1")
    with pytest.raises(DeviceError, match=r"0x03\.\.0x77"):
        parse_url("i2c:1:0x80")


def _poll(imu: Icm20948 | Mpu9255, seconds: float) -> tuple[list[ImuSample], list[MagSample]]:
    samples: list[ImuSample] = []
    mags: list[MagSample] = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        got, mag = imu.poll()
        samples.extend(got)
        if mag is not None:
            mags.append(mag)
        time.sleep(0.004)
    return samples, mags


def _check_against_walk(walk: Walk, start_ns: int, samples: list[ImuSample], mags: list[MagSample]) -> None:
    """Each sample read is one of the walk's, to one LSB, and stamped within 2 ms of it
    (half a sample period plus scheduling) for nearly all."""
    t = (np.array([s.t_ns for s in samples]) - start_ns) / 1e9
    keep = t > 0.001
    assert keep.sum() > 300
    both = np.hstack([np.array([s.gyro for s in samples]), np.array([s.accel for s in samples])])[keep]
    lsb = np.array([2.67e-4] * 3 + [1.2e-3] * 3) / 2 + 1e-9
    k0 = np.searchsorted(walk.imu.t, t[keep]) - 4
    cands = np.clip(k0[:, None] + np.arange(9)[None, :], 0, len(walk.imu) - 1)
    ref = np.hstack([walk.imu.gyro, walk.imu.accel])
    within = (np.abs(ref[cands] - both[:, None, :]) <= lsb).all(axis=2)
    assert within.any(axis=1).all()  # every sample is a walk sample, quantised
    best = cands[np.arange(len(cands)), within.argmax(axis=1)]
    assert np.all(np.diff(best) == 1)  # through the FIFO: every sample, in order, none twice
    lag = t[keep] - walk.imu.t[best]
    assert np.mean(np.abs(lag) < 0.002) > 0.98
    assert walk.mag is not None and len(mags) > 20
    tm = (np.array([m.t_ns for m in mags]) - start_ns) / 1e9
    field = np.array([m.field for m in mags])
    k0 = np.searchsorted(walk.mag.t, tm) - 2
    cands = np.clip(k0[:, None] + np.arange(4)[None, :], 0, len(walk.mag) - 1)
    err = np.abs(walk.mag.field[cands] - field[:, None, :]).max(axis=2).min(axis=1)
    assert err.max() < 0.6 * 0.15e-6 * 1.2  # half an LSB (ASA-adjusted LSB up to 1.2x)


def test_icm20948_reads_the_walk_in_si_units_and_imu_axes() -> None:
    walk = turning_walk(seconds=1.5)
    start = time.monotonic_ns() + 100_000_000
    bus = imu_board(walk, start, "icm20948")
    imu = Icm20948(device(bus, 0x68, "ICM-20948"), rate_hz=375.0, gyro_dps=500, accel_g=4)
    samples, mags = _poll(imu, 1.5)
    _check_against_walk(walk, start, samples, mags)
    model = bus.devices[0x68]
    assert model.overwritten == 0  # type: ignore[attr-defined]


def test_mpu9255_applies_the_sensitivity_adjustment_and_axes() -> None:
    walk = turning_walk(seconds=1.5, imu_hz=500.0)
    start = time.monotonic_ns() + 100_000_000
    bus = imu_board(walk, start, "mpu9255")
    imu = Mpu9255(device(bus, 0x68, "MPU-9255"), rate_hz=500.0, gyro_dps=500, accel_g=4)
    assert imu.chip == "MPU-9255"
    samples, mags = _poll(imu, 1.5)
    _check_against_walk(walk, start, samples, mags)


def test_magnetometer_axes_are_proper_rotations_into_the_imu_frame() -> None:
    for m in (AK09916_TO_IMU, AK8963_TO_IMU):
        np.testing.assert_allclose(m @ m.T, np.eye(3))
        assert np.linalg.det(m) == pytest.approx(1.0)
    # MPU-9255: the AK8963's x is the IMU's y (SENSORS.md: x<->y swapped, z negated)
    np.testing.assert_allclose(AK8963_TO_IMU @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(AK8963_TO_IMU @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0])


def test_a_fifo_that_overflowed_is_reset_and_counted() -> None:
    walk = turning_walk(seconds=1.0)
    bus = imu_board(walk, time.monotonic_ns(), "icm20948")
    imu = Icm20948(device(bus, 0x68, "ICM-20948"), rate_hz=375.0)
    time.sleep(0.02)
    assert imu.poll()[0]  # the stamps run on from here
    time.sleep(0.2)  # 75 samples: more than the 42 the FIFO holds
    samples, _ = imu.poll()
    assert samples == [] and imu.fifo.overflows == 1
    time.sleep(0.05)
    samples, _ = imu.poll()
    read_ns = time.monotonic_ns()
    assert 10 <= len(samples) <= 30
    # dated from this read, not run on past the lost samples (that was 0.2 s early)
    assert abs(samples[-1].t_ns - read_ns) < 10_000_000


def test_imu_wrong_who_am_i_is_one_line_naming_the_device() -> None:
    bus = imu_board(turning_walk(0.5), time.monotonic_ns(), "icm20948", who_am_i=0x71)
    with pytest.raises(DeviceError) as err:
        Icm20948(device(bus, 0x68, "ICM-20948"))
    msg = str(err.value)
    assert "\n" not in msg
    assert "ICM-20948 at i2c:1:0x68" in msg and "reads 0x71" in msg and "expected 0xea" in msg


def test_mpu9255_needs_bypass_to_see_its_magnetometer() -> None:
    bus = imu_board(turning_walk(0.5), time.monotonic_ns(), "mpu9255")
    with pytest.raises(DeviceError, match="NACK"):
        device(bus, 0x0C, "AK8963").read_byte(0x00)  # before the driver turns bypass on
    Mpu9255(device(bus, 0x68, "MPU-9255"))
    assert device(bus, 0x0C, "AK8963").read_byte(0x00) == 0x48


def test_unavailable_rates_and_ranges_are_refused() -> None:
    bus = imu_board(turning_walk(0.5), time.monotonic_ns(), "icm20948")
    with pytest.raises(DeviceError, match=r"1125/\(1\+n\) Hz"):
        Icm20948(device(bus, 0x68, "ICM-20948"), rate_hz=400.0)
    with pytest.raises(DeviceError, match="gyro"):
        Icm20948(device(bus, 0x68, "ICM-20948"), gyro_dps=300)


def _lidarlite(
    statuses: list[RangeStatus], version: str = "v3"
) -> tuple[lidarlite.LidarLite, LidarLiteModel]:
    n = len(statuses)
    from slam.walk import ImuSamples, LidarSamples

    walk = Walk(
        imu=ImuSamples(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3))),
        lidar=LidarSamples(np.arange(n) * 1.0, np.linspace(0.5, 3.0, n), np.array(statuses, dtype=np.uint8)),
    )
    bus = lidarlite_bus(walk, time.monotonic_ns(), version)
    model = bus.devices[lidarlite.ADDRESS]
    assert isinstance(model, LidarLiteModel)
    driver = lidarlite.LidarLite(device(bus, lidarlite.ADDRESS, "LIDAR-Lite"), version)  # type: ignore[arg-type]
    return driver, model


def test_lidarlite_uses_split_transfers_and_bias_corrects_every_100() -> None:
    driver, model = _lidarlite([RangeStatus.OK])
    got = [driver.measure() for _ in range(250)]
    assert all(s is not None for s in got)
    assert model.repeated_start_reads == 0
    assert model.commands.count(0x04) == 3 and model.commands.count(0x03) == 247
    first = got[0]
    assert first is not None and first.status == RangeStatus.OK and first.range_m == pytest.approx(0.5)
    assert first.raw_status & lidarlite.HEALTH


@pytest.mark.parametrize("version", ["v3", "v3hp"])
def test_lidarlite_statuses_follow_the_rules(version: str) -> None:
    want = [RangeStatus.NO_RETURN, RangeStatus.INVALID, RangeStatus.TOO_CLOSE]
    for state in want:
        driver, _ = _lidarlite([state], version)
        sample = driver.measure()
        assert sample is not None and sample.status == state and np.isnan(sample.range_m)


def test_lidarlite_combined_reads_would_have_failed() -> None:
    """The model reproduces the fault the driver avoids: a repeated-start read gives 0."""
    _, model = _lidarlite([RangeStatus.OK])
    dev = device(EmulatedBus({lidarlite.ADDRESS: model}), lidarlite.ADDRESS, "LIDAR-Lite")
    assert dev.read(0x8F, 2) == b"\x00\x00"
    assert model.repeated_start_reads == 1
