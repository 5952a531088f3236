"""Bags written straight with rosbags (not through slam.bag), for the reader's tests.

Standard message types only, built from the typestore of the format: ROS 1 Noetic for
``.bag`` files, ROS 2 Humble or Jazzy (whose Range has ``variance``) for rosbag2.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

IMU = "sensor_msgs/msg/Imu"
RANGE = "sensor_msgs/msg/Range"
MAG = "sensor_msgs/msg/MagneticField"
PRESSURE = "sensor_msgs/msg/FluidPressure"
TF = "tf2_msgs/msg/TFMessage"


def typestore(fmt: str, distro: str = "humble") -> Any:
    if fmt == "ros1":
        ts = get_typestore(Stores.ROS1_NOETIC)
        # Noetic's store lacks tf2_msgs; its definition is one line
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
        return ts
    return get_typestore(Stores.ROS2_JAZZY if distro == "jazzy" else Stores.ROS2_HUMBLE)


class Msgs:
    """Constructors of the standard messages for one typestore."""

    def __init__(self, ts: Any) -> None:
        self.ts = ts
        self.t = ts.types
        self.ros1 = "seq" in {f.name for f in dataclasses.fields(self.t["std_msgs/msg/Header"])}

    def header(self, stamp_ns: int, frame: str) -> Any:
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        stamp = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vec(self, v: Any) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def imu(self, stamp: int, frame: str, gyro: Any, accel: Any) -> Any:
        cov = np.zeros(9)
        ocov = cov.copy()
        ocov[0] = -1
        return self.t[IMU](
            header=self.header(stamp, frame),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=ocov,
            angular_velocity=self.vec(gyro),
            angular_velocity_covariance=cov,
            linear_acceleration=self.vec(accel),
            linear_acceleration_covariance=cov,
        )

    def range(
        self, stamp: int, frame: str, r: float, lo: float = 0.05, hi: float = 40.0, fov: float = 0.008
    ) -> Any:
        cls = self.t[RANGE]
        kw = {"variance": 0.0} if "variance" in {f.name for f in dataclasses.fields(cls)} else {}
        return cls(
            header=self.header(stamp, frame),
            radiation_type=1,
            field_of_view=fov,
            min_range=lo,
            max_range=hi,
            range=float(r),
            **kw,
        )

    def mag(self, stamp: int, frame: str, field: Any) -> Any:
        return self.t[MAG](
            header=self.header(stamp, frame),
            magnetic_field=self.vec(field),
            magnetic_field_covariance=np.zeros(9),
        )

    def pressure(self, stamp: int, frame: str, pascal: float) -> Any:
        return self.t[PRESSURE](header=self.header(stamp, frame), fluid_pressure=float(pascal), variance=0.0)

    def tf(self, stamp: int, parent: str, child: str, xyz: Any, quat_xyzw: Any) -> Any:
        t = self.t
        q = t["geometry_msgs/msg/Quaternion"](
            x=float(quat_xyzw[0]), y=float(quat_xyzw[1]), z=float(quat_xyzw[2]), w=float(quat_xyzw[3])
        )
        transform = t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp, parent),
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](translation=self.vec(xyz), rotation=q),
        )
        return t[TF](transforms=[transform])


def write_bag(
    path: Path,
    fmt: str,
    ts: Any,
    messages: list[tuple[str, str, int, Any]],
    empty: tuple[tuple[str, str], ...] = (),
) -> Path:
    """Write (topic, msgtype, record time ns, message) tuples in the given order as a
    ``.bag`` (fmt "ros1") or a rosbag2 directory (fmt "sqlite3" / "mcap"), plus the
    (topic, msgtype) connections in ``empty`` without messages."""
    topics = dict.fromkeys([*((topic, msgtype) for topic, msgtype, _, _ in messages), *empty])
    if fmt == "ros1":
        with Writer1(path) as w:
            conns = {key: w.add_connection(key[0], key[1], typestore=ts) for key in topics}
            for topic, msgtype, t_ns, msg in messages:
                w.write(conns[(topic, msgtype)], t_ns, ts.serialize_ros1(msg, msgtype))
        return path
    plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        conns = {key: w.add_connection(key[0], key[1], typestore=ts) for key in topics}
        for topic, msgtype, t_ns, msg in messages:
            w.write(conns[(topic, msgtype)], t_ns, ts.serialize_cdr(msg, msgtype))
    return path
