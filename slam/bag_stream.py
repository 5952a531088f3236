"""A rosbag2 writer that streams: messages go to disk as they come, and the bag reads
(with rosbags' AnyReader, with ``slam.bag.read_walk``) at any moment, even after the
writing process was killed.

rosbags' sqlite3 storage keeps one transaction open until ``close()`` and writes
``metadata.yaml`` only then, so a killed recorder would leave an empty database and no
metadata. The mcap storage is no better: it holds chunks of 1 MiB in memory and its
reader needs the footer. So this writer uses the sqlite3 storage and every
``flush_s`` commits the transaction (an fsync'd, atomic step: a power cut loses at most
the uncommitted part) and rewrites ``metadata.yaml`` atomically (temporary file and
rename) through rosbags' own metadata code. A killed recorder thus loses at most the
last ``flush_s`` of messages, and the bag's metadata lags its data by that much at most
(readers take the messages from the database, so nothing is hidden).
"""

from __future__ import annotations

import contextlib
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from slam.bag import _LATCHED, IMU, MAG, PRESSURE, RANGE, TF, TYPESTORE, _header, _tf_static_msg
from slam.config import Topics
from slam.errors import HulidarError
from slam.walk import Calibration, ImuSamples, LidarSamples, Walk

_NO_ORIENTATION = np.array([-1.0, 0, 0, 0, 0, 0, 0, 0, 0])
_UNKNOWN = np.zeros(9)


class BagWriteError(HulidarError):
    """The disk refused a write (full, removed, read-only); what was flushed is kept."""


class _MetadataSnapshot:
    """Stands in for the storage while rosbags' ``Writer.close`` computes and writes
    ``metadata.yaml``: its ``close`` only commits, so the real storage stays open."""

    def __init__(self, storage: Sqlite3Writer) -> None:
        self.path = storage.path
        self._storage = storage

    def close(self, version: int, metadata: str) -> None:
        self._storage.conn.commit()


class StreamingBagWriter:
    """Writes one message at a time; ``flush()`` makes everything so far durable."""

    def __init__(
        self,
        path: str | Path,
        topics: Topics,
        calibration: Calibration,
        streams: tuple[str, ...] = ("imu", "lidar", "mag", "pressure"),
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.calibration = calibration
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.SQLITE3)
        for key, value in (custom_data or {}).items():
            self.writer.set_custom_data(key, value)
        t = TYPESTORE.types
        self._imu, self._range, self._mag = t[IMU], t[RANGE], t[MAG]
        self._pressure, self._vec, self._quat = (
            t[PRESSURE],
            t["geometry_msgs/msg/Vector3"],
            t["geometry_msgs/msg/Quaternion"],
        )
        self.counts = {name: 0 for name in streams}
        self.first_ns: int | None = None
        self.last_ns = 0
        try:
            self.writer.open()
            self._tf = self.writer.add_connection(
                topics.tf_static, TF, typestore=TYPESTORE, offered_qos_profiles=[_LATCHED]
            )
            names = {"imu": (topics.imu, IMU), "lidar": (topics.lidar, RANGE), "mag": (topics.mag, MAG)}
            names["pressure"] = (topics.pressure, PRESSURE)
            self.conns = {
                s: self.writer.add_connection(names[s][0], names[s][1], typestore=TYPESTORE) for s in streams
            }
            self.flush()  # metadata.yaml exists from the start
        except (OSError, sqlite3.Error) as exc:
            raise BagWriteError(f"{self.path}: cannot create the bag ({exc})") from None
        self._tf_written = False

    def _write(self, stream: str, t_ns: int, data: bytes) -> None:
        if not self._tf_written:
            empty = Walk(
                ImuSamples(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))),
                LidarSamples(np.zeros(0), np.zeros(0), np.zeros(0)),
                self.calibration,
            )
            self._put(self._tf, t_ns, _tf_static_msg(empty, t_ns))
            self._tf_written = True
        self._put(self.conns[stream], t_ns, data)
        self.counts[stream] += 1
        self.first_ns = t_ns if self.first_ns is None else min(self.first_ns, t_ns)
        self.last_ns = max(self.last_ns, t_ns)

    def _put(self, conn: Any, t_ns: int, data: bytes) -> None:
        try:
            self.writer.write(conn, t_ns, data)
        except sqlite3.Error as exc:
            raise self._failed(exc) from None

    def _failed(self, exc: Exception) -> BagWriteError:
        self._rollback()
        kept = (self.last_ns - self.first_ns) / 1e9 if self.first_ns is not None else 0.0
        return BagWriteError(
            f"{self.path}: writing failed ({exc}): is the disk full? the bag keeps what was flushed "
            f"(up to {kept:.1f} s recorded)"
        )

    def _rollback(self) -> None:
        storage = self.writer.storage
        if storage is not None:
            with contextlib.suppress(sqlite3.Error):
                storage.conn.rollback()

    def imu(self, t_ns: int, gyro: tuple[float, float, float], accel: tuple[float, float, float]) -> None:
        msg = self._imu(
            header=_header(t_ns, self.calibration.imu_frame),
            orientation=self._quat(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=_NO_ORIENTATION,
            angular_velocity=self._vec(x=gyro[0], y=gyro[1], z=gyro[2]),
            angular_velocity_covariance=_UNKNOWN,
            linear_acceleration=self._vec(x=accel[0], y=accel[1], z=accel[2]),
            linear_acceleration_covariance=_UNKNOWN,
        )
        self._write("imu", t_ns, TYPESTORE.serialize_cdr(msg, IMU))

    def range(self, t_ns: int, value: float) -> None:
        """``value`` already REP-117 encoded (+inf no return, -inf too close, NaN invalid)."""
        cal = self.calibration
        msg = self._range(
            header=_header(t_ns, cal.lidar_frame),
            radiation_type=self._range.INFRARED,
            field_of_view=cal.field_of_view,
            min_range=cal.min_range,
            max_range=cal.max_range,
            range=value,
        )
        self._write("lidar", t_ns, TYPESTORE.serialize_cdr(msg, RANGE))

    def mag(self, t_ns: int, field: tuple[float, float, float]) -> None:
        msg = self._mag(
            header=_header(t_ns, self.calibration.imu_frame),
            magnetic_field=self._vec(x=field[0], y=field[1], z=field[2]),
            magnetic_field_covariance=_UNKNOWN,
        )
        self._write("mag", t_ns, TYPESTORE.serialize_cdr(msg, MAG))

    def pressure(self, t_ns: int, pascal: float) -> None:
        msg = self._pressure(
            header=_header(t_ns, self.calibration.imu_frame), fluid_pressure=pascal, variance=0.0
        )
        self._write("pressure", t_ns, TYPESTORE.serialize_cdr(msg, PRESSURE))

    def flush(self) -> None:
        """Commit, then rewrite metadata.yaml (rosbags' own code, via a snapshot storage)."""
        storage = self.writer.storage
        assert isinstance(storage, Sqlite3Writer)
        self.writer.storage = _MetadataSnapshot(storage)  # type: ignore[assignment]
        try:
            Writer.close(self.writer)
        except (OSError, sqlite3.Error) as exc:
            self.writer.storage = storage
            raise self._failed(exc) from None
        finally:
            self.writer.storage = storage

    def close(self) -> None:
        try:
            self.writer.close()
        except (OSError, sqlite3.Error) as exc:
            raise self._failed(exc) from None

    def abort(self) -> None:
        """Give up on the unflushed part; the bag keeps what was flushed."""
        self._rollback()
        storage, self.writer.storage = self.writer.storage, None
        if storage is not None:
            with contextlib.suppress(sqlite3.Error):
                storage.conn.close()


def recover(path: str | Path) -> bool:
    """Make a bag left by a killed recorder consistent: roll back a transaction that was
    cut half-way (a hot ``-journal`` beside the database, which readers opening the file
    immutable would ignore) and bring metadata.yaml's counts up to the database. Returns
    whether anything was changed."""
    path = Path(path)
    changed = False
    meta_path = path / "metadata.yaml"
    for db in sorted(path.glob("*.db3")):
        journal = db.with_name(db.name + "-journal")
        if journal.exists():
            con = sqlite3.connect(db)  # opening it read-write rolls the hot journal back
            con.execute("SELECT count(*) FROM messages").fetchone()
            con.close()
            changed = True
        if not meta_path.exists():
            continue
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        rows = con.execute(
            "SELECT topics.name, count(messages.id), min(messages.timestamp), max(messages.timestamp) "
            "FROM topics LEFT JOIN messages ON messages.topic_id = topics.id GROUP BY topics.id"
        ).fetchall()
        con.close()
        meta = yaml.safe_load(meta_path.read_text())
        info = meta["rosbag2_bagfile_information"]
        counts = {name: n for name, n, _, _ in rows}
        stamps = [(lo, hi) for _, n, lo, hi in rows if n]
        total = sum(counts.values())
        if total == info["message_count"]:
            continue
        start = min(lo for lo, _ in stamps)
        duration = max(hi for _, hi in stamps) - start
        info["message_count"] = total
        info["starting_time"] = {"nanoseconds_since_epoch": start}
        info["duration"] = {"nanoseconds": duration}
        for topic in info["topics_with_message_count"]:
            topic["message_count"] = counts.get(topic["topic_metadata"]["name"], 0)
        for entry in info.get("files", []):
            entry.update(message_count=total, starting_time={"nanoseconds_since_epoch": start})
            entry["duration"] = {"nanoseconds": duration}
        tmp = meta_path.with_suffix(".yaml.tmp")
        tmp.write_text(yaml.safe_dump(meta, sort_keys=False))
        tmp.replace(meta_path)
        changed = True
    return changed
