"""One entry point for every recording: ``load_walk`` tells the kind by the path."""

from __future__ import annotations

from pathlib import Path

from slam.bag import read_walk
from slam.config import Config
from slam.csv_walk import is_csv_walk, read_csv_walk
from slam.errors import InputError
from slam.walk import Walk

KINDS = {".bag": "ros1", ".mcap": "mcap", ".db3": "sqlite3"}


def resolve(path: str | Path) -> tuple[str, Path]:
    """What the recording at ``path`` is (``rosbag2``, ``ros1``, ``mcap``, ``sqlite3`` or
    ``csv``) and the path to open (a folder holding one bare .mcap opens as that file).
    InputError when it is none of them."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2", path
        if is_csv_walk(path):
            return "csv", path
        if len(mcaps := sorted(path.glob("*.mcap"))) == 1:
            return "mcap", mcaps[0]
        raise InputError(
            f"{path}: not a recording (expected a rosbag2 directory with metadata.yaml, "
            "a .bag, .mcap or .db3 file, or a CSV folder with imu.csv and lidar.csv)"
        )
    if path.suffix in KINDS:
        return KINDS[path.suffix], path
    raise InputError(f"{path}: not a recording (not a .bag, .mcap or .db3 file)")


def load_walk(path: str | Path, config: Config, progress: bool = False) -> Walk:
    """Read any supported recording at ``path`` into a Walk."""
    kind, target = resolve(path)
    if kind == "csv":
        return read_csv_walk(target, config)
    return read_walk(target, config, progress=progress)
