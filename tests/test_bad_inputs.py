"""Inputs that are not clean, through the real CLI (`python -m slam info`).

Each row is either a repair (exit 0, counted and reported) or a one-line error naming
the file and topic (exit 1), never a traceback.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import IMU, MAG, RANGE, Msgs, typestore, write_bag

T0 = 1_700_000_000_000_000_000
N_IMU, N_LIDAR = 750, 1000  # 2 s at 375 Hz and 500 Hz


def _base() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {
        "imu_t": T0 + np.arange(N_IMU, dtype=np.int64) * 2_666_667,
        "gyro": rng.normal(0, 0.003, (N_IMU, 3)),
        "accel": rng.normal(0, 0.02, (N_IMU, 3)) + np.array([0.0, 0.0, 9.81]),
        "lidar_t": T0 + np.arange(N_LIDAR, dtype=np.int64) * 2_000_000,
        "range": rng.uniform(0.5, 5.0, N_LIDAR),
    }


def _bag(
    tmp: Path,
    edit: Callable[[dict[str, np.ndarray]], None] | None = None,
    fmt: str = "sqlite3",
    imu_topic: str | None = "/imu/data_raw",
    lidar_topic: str | None = "/lidar/range",
    extra: Callable[[Msgs], list[tuple]] | None = None,
    empty: tuple[tuple[str, str], ...] = (),
) -> Path:
    rec = _base()
    if edit is not None:
        edit(rec)
    ts = typestore(fmt)
    m = Msgs(ts)
    msgs: list[tuple] = []
    if imu_topic:
        msgs += [
            (imu_topic, IMU, T0 + 10 * i, m.imu(int(t), "imu_link", g, a))
            for i, (t, g, a) in enumerate(zip(rec["imu_t"], rec["gyro"], rec["accel"], strict=True))
        ]
    if lidar_topic:
        msgs += [
            (lidar_topic, RANGE, T0 + 10 * i + 5, m.range(int(t), "lidar_link", r))
            for i, (t, r) in enumerate(zip(rec["lidar_t"], rec["range"], strict=True))
        ]
    if extra is not None:
        msgs += extra(m)
    msgs.sort(key=lambda x: x[2])
    return write_bag(tmp / ("walk.bag" if fmt == "ros1" else "walk"), fmt, ts, msgs, empty)


def _truncate(fmt: str) -> Callable[[Path], Path]:
    def make(tmp: Path) -> Path:
        path = _bag(tmp, fmt=fmt)
        data_file = (
            path if fmt == "ros1" else next(f for f in path.iterdir() if f.suffix in (".db3", ".mcap"))
        )
        data = data_file.read_bytes()
        data_file.write_bytes(data[: len(data) // 2])
        return path

    return make


def _swap(rec: dict[str, np.ndarray]) -> None:
    for i in (50, 150, 250, 350, 450):  # five stamps that go backwards
        rec["imu_t"][[i, i + 1]] = rec["imu_t"][[i + 1, i]]


def _duplicate(rec: dict[str, np.ndarray]) -> None:
    for key in ("imu_t", "gyro", "accel"):
        rec[key] = np.insert(rec[key], [100, 200, 300], rec[key][[100, 200, 300]], axis=0)


def _gap(rec: dict[str, np.ndarray]) -> None:
    keep = (rec["imu_t"] < T0 + 800_000_000) | (rec["imu_t"] > T0 + 1_300_000_000)
    for key in ("imu_t", "gyro", "accel"):
        rec[key] = rec[key][keep]


def _nan_imu(rec: dict[str, np.ndarray]) -> None:
    rec["gyro"][[10, 20, 30]] = np.nan
    rec["accel"][40, 2] = np.inf


def _rep117(rec: dict[str, np.ndarray]) -> None:
    rec["range"][:30] = np.inf
    rec["range"][30:50] = -np.inf
    rec["range"][50:60] = np.nan
    rec["range"][[100, 101]] = 55.0  # above max_range 40 m
    rec["range"][200] = 0.01  # below min_range 0.05 m


def _all_nan_imu(rec: dict[str, np.ndarray]) -> None:
    rec["gyro"][:] = np.nan


def _csv(files: dict[str, str]) -> Callable[[Path], Path]:
    """A folder holding these files."""

    def make(tmp: Path) -> Path:
        for name, text in files.items():
            (tmp / name).write_text(text)
        return tmp

    return make


def _file(name: str, text: str) -> Callable[[Path], Path]:
    def make(tmp: Path) -> Path:
        (tmp / name).write_text(text)
        return tmp / name

    return make


IMU_CSV = "t,gx,gy,gz,ax,ay,az\n" + "".join(f"{i / 375:.6f},0,0,0,0,0,9.81\n" for i in range(400))
LIDAR_CSV = "t,range\n" + "".join(f"{i / 500:.6f},2.5\n" for i in range(500))

# (id, make the input in a temp dir -> path, exit code, expected text, extra CLI args)
CASES: list[tuple[str, Callable[[Path], Path], int, str, list[str]]] = [
    # repairs: counted and reported, exit 0
    ("unsorted", lambda p: _bag(p, _swap), 0, "/imu/data_raw: unsorted x5", []),
    ("duplicates", lambda p: _bag(p, _duplicate), 0, "/imu/data_raw: duplicate x3", []),
    ("gap", lambda p: _bag(p, _gap), 0, "/imu/data_raw: 1, longest 0.5", []),
    ("nan_imu", lambda p: _bag(p, _nan_imu), 0, "/imu/data_raw: nonfinite x4", []),
    ("rep117", lambda p: _bag(p, _rep117), 0, "no return 32 (3.2 %), too close 21 (2.1 %), invalid 10", []),
    ("out_of_range", lambda p: _bag(p, _rep117), 0, "/lidar/range: above_max_range x2", []),
    ("below_range", lambda p: _bag(p, _rep117), 0, "/lidar/range: below_min_range x1", []),
    ("no_mag_is_fine", lambda p: _bag(p), 0, "repairs: none", []),
    ("csv_ok", _csv({"imu.csv": IMU_CSV, "lidar.csv": LIDAR_CSV}), 0, "imu.csv", []),
    # errors: one line naming the file and topic, exit 1
    ("missing_path", lambda p: p / "nowhere", 1, "nowhere: no such file or directory", []),
    ("not_a_bag_dir", lambda p: p, 1, "not a recording", []),
    ("unknown_file", _file("walk.txt", "hello"), 1, "not a recording", []),
    ("missing_imu", lambda p: _bag(p, imu_topic=None), 1, "topic /imu/data_raw not found", []),
    ("missing_lidar", lambda p: _bag(p, lidar_topic=None), 1, "topic /lidar/range not found", []),
    (
        "renamed_topic",
        lambda p: _bag(p, imu_topic="/imu"),
        1,
        "/imu/data_raw not found (topics in the bag: /imu,",
        [],
    ),
    (
        "wrong_type_imu",
        lambda p: _bag(
            p, imu_topic=None, extra=lambda m: [("/imu/data_raw", RANGE, T0, m.range(T0, "x", 1.0))]
        ),
        1,
        "topic /imu/data_raw has type sensor_msgs/msg/Range, expected sensor_msgs/msg/Imu",
        [],
    ),
    (
        "wrong_type_mag",
        lambda p: _bag(p, extra=lambda m: [("/imu/mag", IMU, T0, m.imu(T0, "x", [0, 0, 0], [0, 0, 0]))]),
        1,
        f"topic /imu/mag has type {IMU}, expected {MAG}",
        [],
    ),
    ("empty_bag", lambda p: _bag(p, imu_topic=None, lidar_topic=None), 1, "(topics in the bag: none)", []),
    (
        "empty_topics",
        lambda p: _bag(p, imu_topic=None, empty=(("/imu/data_raw", IMU),)),
        1,
        "topic /imu/data_raw has no messages",
        [],
    ),
    ("all_nan_imu", lambda p: _bag(p, _all_nan_imu), 1, "/imu/data_raw: no usable samples", []),
    ("truncated_sqlite3", _truncate("sqlite3"), 1, "walk: cannot read the bag (", []),
    ("truncated_mcap", _truncate("mcap"), 1, "walk: cannot read the bag (", []),
    ("truncated_ros1", _truncate("ros1"), 1, "walk.bag: cannot read the bag (", []),
    ("not_a_ros1_bag", _file("walk.bag", "not a bag at all\n"), 1, "walk.bag: cannot read the bag (", []),
    (
        "bad_metadata",
        _csv({"metadata.yaml": "rosbag2_bagfile_information: [1, 2"}),
        1,
        "cannot read the bag (",
        [],
    ),
    ("csv_no_lidar", _csv({"imu.csv": IMU_CSV}), 1, "lidar.csv not found", []),
    (
        "csv_bad_header",
        _csv({"imu.csv": "time,wx\n1,2\n", "lidar.csv": LIDAR_CSV}),
        1,
        "imu.csv: header is",
        [],
    ),
    (
        "csv_bad_value",
        _csv({"imu.csv": IMU_CSV + "3.0,0,x,0,0,0,9.8\n", "lidar.csv": LIDAR_CSV}),
        1,
        "imu.csv: ",
        [],
    ),
    (
        "csv_empty",
        _csv({"imu.csv": "t,gx,gy,gz,ax,ay,az\n", "lidar.csv": LIDAR_CSV}),
        1,
        "imu.csv: no data rows",
        [],
    ),
    ("bad_config", lambda p: _bag(p), 1, "no such config file", ["--config", "missing.yaml"]),
]


@pytest.mark.parametrize(
    ("make", "code", "expected", "args"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_through_the_cli(
    tmp_path: Path, make: Callable[[Path], Path], code: int, expected: str, args: list[str]
) -> None:
    path = make(tmp_path)
    run = subprocess.run(
        [sys.executable, "-m", "slam", "info", str(path), *args], capture_output=True, text=True, cwd=tmp_path
    )
    assert "Traceback" not in run.stderr
    assert run.returncode == code, run.stderr
    if code == 0:
        assert expected in run.stdout, run.stdout
    else:
        lines = run.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr
        assert expected in lines[0]


def test_repairs_in_json_are_counted(tmp_path: Path) -> None:
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "slam",
            "info",
            str(_bag(tmp_path, lambda r: (_swap(r), _rep117(r)))),
            "--json",
        ],
        capture_output=True,
        text=True,
    )
    info = json.loads(run.stdout)
    kinds = {(r["topic"], r["kind"]): r["count"] for r in info["repairs"]}
    assert kinds == {
        ("/imu/data_raw", "unsorted"): 5,
        ("/lidar/range", "below_min_range"): 1,
        ("/lidar/range", "above_max_range"): 2,
    }
    assert info["range_status"] == {"ok": 937, "no_return": 32, "too_close": 21, "invalid": 10}
    imu = next(t for t in info["topics"] if t["name"] == "/imu/data_raw")
    assert imu["count"] == N_IMU and abs(imu["rate_hz"] - 375.0) < 0.01
