"""Walks as a folder of CSV files, for people logging from a microcontroller.

The layout (also in ``docs/csv_format.md``): one folder, one file per sensor, each with
a header line naming its columns exactly as below, comma-separated, ``#`` starts a
comment line. Times ``t`` are seconds on one clock shared by all files (any origin, e.g.
``micros() / 1e6``); they are read exactly to the nanosecond (decimal digits beyond the
ninth are dropped).

==============  =========================  ==========================================
file            header                     units
==============  =========================  ==========================================
imu.csv         ``t,gx,gy,gz,ax,ay,az``    rad/s, m/s² (specific force, +9.81 on z
                                           when level), REP-103 axes
lidar.csv       ``t,range``                m; ``inf`` no return, ``-inf`` too close,
                                           ``nan`` invalid (REP-117)
mag.csv         ``t,mx,my,mz``             tesla (optional)
pressure.csv    ``t,pascal``               Pa (optional)
==============  =========================  ==========================================

A folder carries no frames or mounting: those come from the config (``mounting``,
``lidar_profile.min_range`` / ``max_range`` / ``field_of_view``). The same repairs as
for bags apply (sorting, duplicates, non-finite IMU samples, out-of-range ranges).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from slam.config import Config
from slam.errors import InputError
from slam.mounting import calibration_from_config
from slam.repair import RawStream, build_walk
from slam.walk import Walk, ranges_for_bag

COLUMNS = {
    "imu.csv": ("t", "gx", "gy", "gz", "ax", "ay", "az"),
    "lidar.csv": ("t", "range"),
    "mag.csv": ("t", "mx", "my", "mz"),
    "pressure.csv": ("t", "pascal"),
}
REQUIRED = ("imu.csv", "lidar.csv")


def is_csv_walk(path: Path) -> bool:
    """A folder meant as a CSV walk (it holds imu.csv or lidar.csv; reading checks both)."""
    return path.is_dir() and any((path / name).is_file() for name in REQUIRED)


def _seconds_to_ns(text: np.ndarray, where: Path) -> np.ndarray:
    """Second strings to integer ns: plain decimals exactly (float64 would lose ns after
    ~100 days of epoch), anything else float parses (e.g. ``1.5e-3``) to the nearest ns."""
    text = np.char.strip(text)
    whole, _, frac = np.char.partition(text, ".").T
    neg = np.char.startswith(whole, "-")
    whole = np.char.lstrip(whole, "+-")
    whole = np.where(whole == "", "0", whole)
    frac = np.char.ljust(frac, 9, "0").astype("<U9")
    exact = np.char.isdigit(whole) & np.char.isdigit(frac)
    ns = np.zeros(len(text), dtype=np.int64)
    ns[exact] = whole[exact].astype(np.int64) * 1_000_000_000 + frac[exact].astype(np.int64)
    ns[exact & neg] *= -1
    if not exact.all():
        try:
            seconds = text[~exact].astype(np.float64)
        except ValueError as exc:
            raise InputError(f"{where}: time column: {exc}") from None
        if not np.isfinite(seconds).all():
            raise InputError(f"{where}: time column holds inf or nan")
        ns[~exact] = np.round(seconds * 1e9).astype(np.int64)
    return ns


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A file's stamps (ns) and its value columns (float64)."""
    columns = COLUMNS[path.name]
    try:
        lines = path.read_text().splitlines()
        first = next((i for i, line in enumerate(lines) if not line.lstrip().startswith("#")), len(lines))
        header = lines[first] if first < len(lines) else ""
        names = tuple(c.strip().lower() for c in header.strip().split(","))
        if names != columns:
            raise InputError(f"{path}: header is {header.strip()!r}, expected {','.join(columns)!r}")
        with warnings.catch_warnings():  # an empty file is reported below, as an error
            warnings.simplefilter("ignore", UserWarning)
            cells = np.loadtxt(lines[first + 1 :], delimiter=",", dtype=str, comments="#", ndmin=2)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise InputError(f"{path}: {' '.join(str(exc).split())}") from None
    if cells.shape[0] == 0:
        raise InputError(f"{path}: no data rows")
    if cells.shape[1] != len(columns):
        raise InputError(f"{path}: {cells.shape[1]} columns, expected {len(columns)} ({','.join(columns)})")
    try:
        values = np.char.strip(cells[:, 1:]).astype(np.float64)
    except ValueError as exc:
        raise InputError(f"{path}: {' '.join(str(exc).split())}") from None
    return _seconds_to_ns(cells[:, 0], path), values


def read_csv_walk(path: str | Path, config: Config) -> Walk:
    """Read a CSV folder (see the module docstring) into a Walk."""
    path = Path(path)
    for name in REQUIRED:
        if not (path / name).is_file():
            raise InputError(f"{path}: {name} not found (a CSV walk needs {' and '.join(REQUIRED)})")
    calibration = calibration_from_config(config)
    imu_t, imu = _read(path / "imu.csv")
    lidar_t, lidar = _read(path / "lidar.csv")
    n = len(lidar_t)
    optional: dict[str, RawStream] = {}
    for name in ("mag.csv", "pressure.csv"):
        if (path / name).is_file():
            t, v = _read(path / name)
            optional[name] = RawStream(name, t, (v if name == "mag.csv" else v[:, 0],))
    return build_walk(
        imu=RawStream("imu.csv", imu_t, (imu[:, :3].copy(), imu[:, 3:].copy())),
        lidar=RawStream(
            "lidar.csv",
            lidar_t,
            (lidar[:, 0], np.full(n, calibration.min_range), np.full(n, calibration.max_range)),
        ),
        calibration=calibration,
        mag=optional.get("mag.csv"),
        pressure=optional.get("pressure.csv"),
        source=str(path),
    )


def _stamps(walk: Walk, t: np.ndarray) -> np.ndarray:
    """Relative times as exact decimal seconds of the absolute stamps."""
    ns = walk.t0_ns + np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    sec, nsec = np.divmod(ns, 1_000_000_000)
    return np.char.add(np.char.add(sec.astype(str), "."), np.char.zfill(nsec.astype(str), 9))


def _write(path: Path, stamps: np.ndarray, values: np.ndarray) -> None:
    # repr-exact floats; numpy writes inf / -inf / nan as such
    body = np.char.mod("%.17g", values.reshape(len(stamps), -1))
    rows = np.column_stack([stamps, body])
    np.savetxt(path, rows, fmt="%s", delimiter=",", header=",".join(COLUMNS[path.name]), comments="")


def write_csv_walk(walk: Walk, path: str | Path) -> Path:
    """Write ``walk`` as a CSV folder (created if missing) that ``read_csv_walk`` reads back."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    _write(path / "imu.csv", _stamps(walk, walk.imu.t), np.column_stack([walk.imu.gyro, walk.imu.accel]))
    ranges = ranges_for_bag(walk.lidar.range, walk.lidar.status)
    _write(path / "lidar.csv", _stamps(walk, walk.lidar.t), ranges)
    if walk.mag is not None:
        _write(path / "mag.csv", _stamps(walk, walk.mag.t), walk.mag.field)
    if walk.pressure is not None:
        _write(path / "pressure.csv", _stamps(walk, walk.pressure.t), walk.pressure.pascal)
    return path
