"""The CSV folder layout for microcontroller logs (docs/csv_format.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.config import load_config
from slam.csv_walk import read_csv_walk, write_csv_walk
from slam.errors import InputError
from slam.io import load_walk
from slam.walk import (
    ImuSamples,
    LidarSamples,
    MagSamples,
    PressureSamples,
    RangeStatus,
    Walk,
    status_from_ranges,
)

CONFIG = load_config()


def test_hand_written_folder_reads(tmp_path: Path) -> None:
    (tmp_path / "imu.csv").write_text(
        "# logged by an ESP32, micros()/1e6 on one clock\n"
        "t,gx,gy,gz,ax,ay,az\n"
        "1700000000.000000001,0.01,-0.02,0.03,0.1,0.2,9.81\n"
        "1700000000.002666668, 0.02,-0.01,0.00,0.0,0.1,9.80\n"
        "1700000000.005333335,0.03,0.00,-0.01,0.2,0.0,9.79\n"
    )
    (tmp_path / "lidar.csv").write_text(
        "t,range\n1700000000.0005,2.50\n1700000000.0025,inf\n1700000000.0045,-inf\n"
        "1700000000.0065,nan\n1700000000.0085,45.0\n1700000000.0105,1.25\n"
    )
    (tmp_path / "pressure.csv").write_text("t,pascal\n1700000000.001,101325.5\n1700000000.011,101325.0\n")
    walk = load_walk(tmp_path, CONFIG)
    assert walk.t0_ns == 1_700_000_000_000_000_001
    np.testing.assert_array_equal(np.round(walk.imu.t * 1e9), [0, 2_666_667, 5_333_334])
    np.testing.assert_array_equal(walk.imu.gyro[1], [0.02, -0.01, 0.0])
    np.testing.assert_array_equal(walk.imu.accel[:, 2], [9.81, 9.80, 9.79])
    np.testing.assert_array_equal(
        np.round(walk.lidar.t * 1e9), [499_999, 2_499_999, 4_499_999, 6_499_999, 8_499_999, 10_499_999]
    )
    ok, nr, tc, inv = RangeStatus.OK, RangeStatus.NO_RETURN, RangeStatus.TOO_CLOSE, RangeStatus.INVALID
    assert walk.lidar.status.tolist() == [ok, nr, tc, inv, nr, ok]  # 45 m is beyond max_range 40 m
    assert walk.lidar.range[[0, 5]].tolist() == [2.5, 1.25]
    assert [(r.kind, r.count) for r in walk.repairs] == [("above_max_range", 1)]
    assert walk.mag is None and walk.pressure is not None
    np.testing.assert_array_equal(walk.pressure.pascal, [101325.5, 101325.0])
    cal = walk.calibration
    assert cal.source == "config" and cal.max_range == CONFIG.lidar_profile.max_range


def test_round_trip_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    t = np.arange(300) / 375.0
    tl = np.arange(400) / 500.0 - 0.001
    ranges = rng.uniform(0.1, 30, 400)
    ranges[::37] = np.inf
    ranges[::53] = np.nan
    walk = Walk(
        imu=ImuSamples(t, rng.normal(size=(300, 3)), rng.normal(size=(300, 3))),
        lidar=LidarSamples(tl, ranges, status_from_ranges(ranges)),
        mag=MagSamples(t[::10], rng.normal(0, 4e-5, (30, 3))),
        pressure=PressureSamples(t[::50], rng.uniform(9e4, 1e5, 6)),
        t0_ns=1_765_000_000_987_654_321,
    )
    back = read_csv_walk(write_csv_walk(walk, tmp_path / "walk"), CONFIG)
    assert back.t0_ns == walk.t0_ns and back.repairs == ()
    for a, b in (
        (walk.imu, back.imu),
        (walk.lidar, back.lidar),
        (walk.mag, back.mag),
        (walk.pressure, back.pressure),
    ):
        np.testing.assert_array_equal(np.round(b.t * 1e9), np.round(a.t * 1e9))
    np.testing.assert_array_equal(back.imu.gyro, walk.imu.gyro)
    np.testing.assert_array_equal(back.imu.accel, walk.imu.accel)
    np.testing.assert_array_equal(back.lidar.range, walk.lidar.range)  # float64 kept in CSV
    np.testing.assert_array_equal(back.lidar.status, walk.lidar.status)
    np.testing.assert_array_equal(back.mag.field, walk.mag.field)
    np.testing.assert_array_equal(back.pressure.pascal, walk.pressure.pascal)


def test_repairs_apply_to_csv(tmp_path: Path) -> None:
    (tmp_path / "imu.csv").write_text(
        "t,gx,gy,gz,ax,ay,az\n0.000,0,0,0,0,0,9.8\n0.010,0,0,0,0,0,9.8\n0.005,0,0,0,0,0,9.8\n"
        "0.010,0,0,0,0,0,9.8\n0.015,nan,0,0,0,0,9.8\n2.5e-2,0,0,0,0,0,9.8\n"
    )
    (tmp_path / "lidar.csv").write_text("t,range\n0.001,1.0\n0.003,1.0\n")
    walk = read_csv_walk(tmp_path, CONFIG)
    assert {r.kind: r.count for r in walk.repairs} == {"unsorted": 1, "duplicate": 1, "nonfinite": 1}
    np.testing.assert_array_equal(np.round(walk.imu.t * 1e3), [0, 5, 10, 25])  # 2.5e-2 parses too


@pytest.mark.parametrize(
    ("files", "message"),
    [
        (
            {"imu.csv": "t,gx,gy,gz,ax,ay\n0,0,0,0,0,0\n"},
            "header is 't,gx,gy,gz,ax,ay', expected 't,gx,gy,gz,ax,ay,az'",
        ),
        ({"imu.csv": "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0\n"}, "imu.csv: "),
        ({"imu.csv": "t,gx,gy,gz,ax,ay,az\nnoon,0,0,0,0,0,9.8\n"}, "imu.csv: time column"),
        ({"lidar.csv": "t,range\n0.001,far\n"}, "lidar.csv: "),
    ],
)
def test_bad_files_name_the_file(tmp_path: Path, files: dict[str, str], message: str) -> None:
    (tmp_path / "imu.csv").write_text("t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n")
    (tmp_path / "lidar.csv").write_text("t,range\n0.001,1.0\n")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    with pytest.raises(InputError) as err:
        read_csv_walk(tmp_path, CONFIG)
    assert message in str(err.value) and "\n" not in str(err.value)
