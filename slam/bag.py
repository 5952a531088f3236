"""Walks in and out of ROS bags (rosbag2 sqlite3 and mcap, ROS 1 ``.bag``), with rosbags.

The recording contract is ``INTERFACE.md``: standard message types only (Imu, Range,
MagneticField, FluidPressure, TFMessage), ``header.stamp`` as the sample time (never the
bag's record time), REP-117 range statuses, the lidar's mounting on ``/tf_static`` when
the bag carries it (it wins over the config).

Bags are written with the ROS 2 *Humble* typestore: its ``sensor_msgs/msg/Range`` has no
``variance`` field (added in Iron), so Humble and every later distribution read the bags,
whereas a Jazzy-typed Range would not deserialize on Humble. Readers take the types a bag
carries, so Jazzy bags read too (Humble is only the fallback for bags without them).
"""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any, Literal

import apsw
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag1 import ReaderError as Rosbag1ReaderError
from rosbags.rosbag2 import ReaderError as Rosbag2ReaderError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_typestore
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from slam.config import Config
from slam.errors import HulidarError, InputError
from slam.mounting import calibration_from_config
from slam.msg_arrays import IMU, MAG, PRESSURE, RANGE, Decoded, concat, decode, encode_block
from slam.repair import RawStream, build_walk
from slam.walk import Calibration, Walk, ranges_for_bag

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)

TF = "tf2_msgs/msg/TFMessage"

# What rosbags (and the storage libraries under it) raise on a file that is not a bag,
# is cut short or is otherwise damaged; each becomes an InputError naming the path.
BAG_ERRORS = (
    AnyReaderError,
    Rosbag1ReaderError,
    Rosbag2ReaderError,
    SerdeError,
    TypesysError,
    apsw.Error,
    sqlite3.Error,
    struct.error,
    EOFError,
    OSError,
    KeyError,
    IndexError,
    ValueError,
    UnicodeDecodeError,
    AssertionError,
)

# /tf_static is latched: players and late subscribers must still get the mounting.
_LATCHED = Qos(
    QosHistory.KEEP_LAST,
    1,
    QosReliability.RELIABLE,
    QosDurability.TRANSIENT_LOCAL,
    QosTime(0, 0),
    QosTime(0, 0),
    QosLiveliness.AUTOMATIC,
    QosTime(0, 0),
    False,
)


# ---------------------------------------------------------------------------- writing


def _stamp(t_ns: int) -> Any:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return TYPESTORE.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _header(t_ns: int, frame: str) -> Any:
    return TYPESTORE.types["std_msgs/msg/Header"](stamp=_stamp(t_ns), frame_id=frame)


def _abs_ns(walk: Walk, t: np.ndarray) -> np.ndarray:
    t_ns = walk.t0_ns + np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    if len(t_ns) and t_ns.min() < 0:
        raise ValueError("walk has samples before the epoch: set Walk.t0_ns to an absolute stamp")
    return t_ns


def _templates(cal: Calibration) -> dict[str, Any]:
    """One message of each type, with the frame and constants a walk writes; the stamp
    and the values are filled in per sample (msg_arrays.encode_block)."""
    t = TYPESTORE.types
    vec, zero = t["geometry_msgs/msg/Vector3"], _header(0, cal.imu_frame)
    no_orientation = np.zeros(9)
    no_orientation[0] = -1.0  # REP-145: a raw IMU has no orientation estimate
    return {
        IMU: t[IMU](
            header=zero,
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=no_orientation,
            angular_velocity=vec(x=0.0, y=0.0, z=0.0),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=vec(x=0.0, y=0.0, z=0.0),
            linear_acceleration_covariance=np.zeros(9),
        ),
        RANGE: t[RANGE](
            header=_header(0, cal.lidar_frame),
            radiation_type=t[RANGE].INFRARED,
            field_of_view=cal.field_of_view,
            min_range=cal.min_range,
            max_range=cal.max_range,
            range=0.0,
        ),
        MAG: t[MAG](
            header=zero, magnetic_field=vec(x=0.0, y=0.0, z=0.0), magnetic_field_covariance=np.zeros(9)
        ),
        PRESSURE: t[PRESSURE](header=zero, fluid_pressure=0.0, variance=0.0),
    }


def _tf_static_msg(walk: Walk, stamp: int) -> bytes:
    t = TYPESTORE.types
    cal = walk.calibration
    x, y, z = (float(v) for v in cal.lidar_translation)
    qx, qy, qz, qw = (float(v) for v in cal.lidar_quaternion / np.linalg.norm(cal.lidar_quaternion))
    transform = t["geometry_msgs/msg/TransformStamped"](
        header=_header(stamp, cal.imu_frame),
        child_frame_id=cal.lidar_frame,
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
            rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    return TYPESTORE.serialize_cdr(t[TF](transforms=[transform]), TF)


def write_walk(
    walk: Walk,
    path: str | Path,
    config: Config,
    storage: Literal["sqlite3", "mcap"] = "sqlite3",
) -> Path:
    """Write ``walk`` as a rosbag2 directory at ``path`` (which must not exist yet).

    Topics are ``config.topics``; the mounting goes to ``/tf_static`` from
    ``walk.calibration``. Messages are written in stamp order with record time = stamp,
    so the same Walk always gives the same bytes."""
    path = Path(path)
    if path.exists():
        raise HulidarError(f"{path}: exists already; not overwriting a recording")
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    topics = config.topics
    walk_ranges = ranges_for_bag(walk.lidar.range, walk.lidar.status)
    streams = [
        (
            topics.imu,
            IMU,
            walk.imu,
            {"angular_velocity": walk.imu.gyro, "linear_acceleration": walk.imu.accel},
        ),
        (topics.lidar, RANGE, walk.lidar, {"range": walk_ranges}),
    ]
    if walk.mag is not None:
        streams.append((topics.mag, MAG, walk.mag, {"magnetic_field": walk.mag.field}))
    if walk.pressure is not None:
        streams.append((topics.pressure, PRESSURE, walk.pressure, {"fluid_pressure": walk.pressure.pascal}))
    templates = _templates(walk.calibration)
    stamps = [_abs_ns(walk, samples.t) for _, _, samples, _ in streams]
    blocks = [
        encode_block(TYPESTORE.serialize_cdr(templates[msgtype], msgtype), msgtype, t_ns, fields)
        for (_, msgtype, _, fields), t_ns in zip(streams, stamps, strict=True)
    ]
    # The write order: all messages sorted by stamp, ties broken by topic order (stable).
    every = np.concatenate(stamps)
    which = np.concatenate([np.full(len(t), i, dtype=np.int64) for i, t in enumerate(stamps)])
    row = np.concatenate([np.arange(len(t)) for t in stamps])
    order = np.argsort(every, kind="stable")
    first = int(every.min())

    with Writer(path, version=9, storage_plugin=plugin) as writer:
        tf_conn = writer.add_connection(
            topics.tf_static, TF, typestore=TYPESTORE, offered_qos_profiles=[_LATCHED]
        )
        writer.write(tf_conn, first, _tf_static_msg(walk, first))
        conns = [
            writer.add_connection(topic, msgtype, typestore=TYPESTORE) for topic, msgtype, _, _ in streams
        ]
        for i, k in zip(which[order].tolist(), row[order].tolist(), strict=True):
            writer.write(conns[i], int(stamps[i][k]), blocks[i][k].tobytes())
    return path


# ---------------------------------------------------------------------------- reading


def _check_topic(reader: AnyReader, path: Path, topic: str, msgtype: str, required: bool) -> list[Any]:
    """The connections of ``topic``, after checking it exists with the right type."""
    info = reader.topics.get(topic)
    if info is None:
        if required:
            have = ", ".join(sorted(reader.topics)) or "none"
            raise InputError(f"{path}: topic {topic} not found (topics in the bag: {have})")
        return []
    types = {c.msgtype for c in info.connections}
    if types != {msgtype}:
        raise InputError(f"{path}: topic {topic} has type {', '.join(sorted(types))}, expected {msgtype}")
    return list(info.connections)


# Raw messages held before they are decoded into arrays: bounds the memory of long
# walks (an hour at 375 Hz is 1.35 M IMU messages) at a few tens of MB.
CHUNK = 1 << 16


def _read_topics(
    reader: AnyReader, path: Path, wanted: dict[str, list[Any]], types: dict[str, str], progress: bool
) -> tuple[dict[str, Decoded], list[bytes]]:
    """The wanted sensor topics decoded into arrays (in bag order), and the raw
    messages of the topics not in ``types`` (/tf_static)."""
    by_id = {id(c): topic for topic, conns in wanted.items() for c in conns}
    raws: dict[str, list[bytes]] = {topic: [] for topic in wanted}
    parts: dict[str, list[Decoded]] = {topic: [] for topic in types}
    others: list[bytes] = []

    def flush(topic: str) -> None:
        if raws[topic]:
            msgtype = types[topic]
            parts[topic].append(
                decode(raws[topic], msgtype, reader.is2, partial(reader.deserialize, typ=msgtype))
            )
            raws[topic] = []

    total = sum(c.msgcount for conns in wanted.values() for c in conns)
    messages = reader.messages(connections=[c for cs in wanted.values() for c in cs])
    for conn, _, raw in tqdm(messages, total=total, disable=not progress, unit="msg", desc=path.name):
        topic = by_id[id(conn)]
        if topic not in types:
            others.append(raw)
            continue
        got = raws[topic]
        got.append(raw)
        if len(got) >= CHUNK:
            flush(topic)
    for topic in types:
        flush(topic)
    return {topic: concat(p) for topic, p in parts.items() if p}, others


def _mounting(
    transforms: list[Any], imu_frame: str, lidar_frame: str
) -> tuple[np.ndarray, np.ndarray] | None:
    """The lidar's pose in the IMU frame from /tf_static (either direction), if there."""

    def frame(name: str) -> str:
        return name.lstrip("/")

    for tf in transforms:
        parent, child = frame(tf.header.frame_id), frame(tf.child_frame_id)
        tr, rot = tf.transform.translation, tf.transform.rotation
        p = np.array([tr.x, tr.y, tr.z])
        q = np.array([rot.x, rot.y, rot.z, rot.w])
        if (parent, child) == (frame(imu_frame), frame(lidar_frame)):
            return p, q
        if (parent, child) == (frame(lidar_frame), frame(imu_frame)):
            inv = Rotation.from_quat(q).inv()
            return -inv.apply(p), inv.as_quat()
    return None


@contextmanager
def open_bag(path: Path) -> Iterator[AnyReader]:
    """An open AnyReader; whatever rosbags raises on a damaged bag becomes an InputError."""
    try:
        with AnyReader([path], default_typestore=TYPESTORE) as reader:
            yield reader
    except HulidarError:
        raise
    except BAG_ERRORS as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__  # one line, whatever rosbags says
        raise InputError(f"{path}: cannot read the bag ({reason})") from None


def bag_topics(path: str | Path) -> list[tuple[str, str, int]]:
    """(topic, message type, message count) of every topic in the bag, by name."""
    with open_bag(Path(path)) as reader:
        return [
            (name, info.msgtype or "(mixed)", info.msgcount) for name, info in sorted(reader.topics.items())
        ]


def read_walk(path: str | Path, config: Config, progress: bool = False) -> Walk:
    """Read a walk from a ROS 2 bag (directory, or a bare ``.db3`` / ``.mcap`` file) or a
    ROS 1 ``.bag`` file. Raises InputError naming the file (and topic) when it cannot."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file or directory")
    topics = config.topics
    sensors = {topics.imu: IMU, topics.lidar: RANGE, topics.mag: MAG, topics.pressure: PRESSURE}
    required = (topics.imu, topics.lidar)
    with open_bag(path) as reader:
        wanted = {
            topic: conns
            for topic, msgtype in [*sensors.items(), (topics.tf_static, TF)]
            if (conns := _check_topic(reader, path, topic, msgtype, topic in required))
        }
        types = {topic: msgtype for topic, msgtype in sensors.items() if topic in wanted}
        decoded, tf_raws = _read_topics(reader, path, wanted, types, progress)
        for topic in required:
            if topic not in decoded:
                raise InputError(f"{path}: topic {topic} has no messages")
        transforms = [tf for raw in tf_raws for tf in reader.deserialize(raw, TF).transforms]
    return _assemble(path, config, decoded, transforms)


def _assemble(path: Path, config: Config, decoded: dict[str, Decoded], transforms: list[Any]) -> Walk:
    topics = config.topics
    imu, lidar = decoded[topics.imu], decoded[topics.lidar]
    calibration = replace(
        calibration_from_config(config),
        imu_frame=imu.frame_id or config.mounting.imu_frame,
        lidar_frame=lidar.frame_id or config.mounting.lidar_frame,
        min_range=float(lidar.fields["min_range"][0]),
        max_range=float(lidar.fields["max_range"][0]),
        field_of_view=float(lidar.fields["field_of_view"][0]),
    )
    mounting = _mounting(transforms, calibration.imu_frame, calibration.lidar_frame)
    if mounting is not None:
        calibration = replace(
            calibration, lidar_translation=mounting[0], lidar_quaternion=mounting[1], source="tf_static"
        )
    optional = {
        topic: RawStream(topic, decoded[topic].t_ns, (decoded[topic].fields[name],))
        for topic, name in ((topics.mag, "magnetic_field"), (topics.pressure, "fluid_pressure"))
        if topic in decoded
    }
    f = lidar.fields
    return build_walk(
        imu=RawStream(
            topics.imu, imu.t_ns, (imu.fields["angular_velocity"], imu.fields["linear_acceleration"])
        ),
        lidar=RawStream(topics.lidar, lidar.t_ns, (f["range"], f["min_range"], f["max_range"])),
        calibration=calibration,
        mag=optional.get(topics.mag),
        pressure=optional.get(topics.pressure),
        source=str(path),
    )
