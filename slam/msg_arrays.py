"""Standard sensor messages decoded into numpy arrays in one go.

Imu, Range, MagneticField and FluidPressure have one variable-length field, the
header's ``frame_id``, so every message of a topic with the same frame has the same
byte layout. The raw messages of one length are joined into a (N, length) byte matrix
and each field is read as a column, for CDR (ROS 2: little-endian, fields aligned to
their size from the end of the 4-byte encapsulation header) and for ROS 1 (packed).
The first and last message of every such group are also decoded by the typestore and
must agree exactly; a group that does not (or any other layout) is decoded message by
message instead, so the fast path can be skipped but never be wrong.

Writing goes the same way round: one message serialized by the typestore is the
template (frame, constants), repeated, and each row gets its stamp and values written in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

IMU = "sensor_msgs/msg/Imu"
RANGE = "sensor_msgs/msg/Range"
MAG = "sensor_msgs/msg/MagneticField"
PRESSURE = "sensor_msgs/msg/FluidPressure"

# The fields after the header, in wire order, up to the last one read: name, dtype, count.
LAYOUT: dict[str, tuple[tuple[str, str, int], ...]] = {
    IMU: (
        ("orientation", "f8", 4),
        ("orientation_covariance", "f8", 9),
        ("angular_velocity", "f8", 3),
        ("angular_velocity_covariance", "f8", 9),
        ("linear_acceleration", "f8", 3),
    ),
    RANGE: (
        ("radiation_type", "u1", 1),
        ("field_of_view", "f4", 1),
        ("min_range", "f4", 1),
        ("max_range", "f4", 1),
        ("range", "f4", 1),
    ),
    MAG: (("magnetic_field", "f8", 3),),
    PRESSURE: (("fluid_pressure", "f8", 1),),
}
# What the readers use of each type.
WANTED: dict[str, tuple[str, ...]] = {
    IMU: ("angular_velocity", "linear_acceleration"),
    RANGE: ("range", "min_range", "max_range", "field_of_view"),
    MAG: ("magnetic_field",),
    PRESSURE: ("fluid_pressure",),
}


@dataclass(frozen=True)
class Decoded:
    t_ns: NDArray[np.int64]  # header.stamp
    fields: dict[str, NDArray[np.float64]]  # (N,) for scalars, (N, 3) for vectors
    frame_id: str  # of the first message


def _offsets(msgtype: str, strlen: int, cdr: bool) -> dict[str, int]:
    """Byte offset of every wanted field in a message whose frame_id takes ``strlen``
    bytes on the wire (the length word's value)."""
    pos = 16 + strlen  # CDR: 4 header + sec + nanosec + len; ROS 1: seq + sec + nsec + len
    out = {}
    for name, dtype, count in LAYOUT[msgtype]:
        size = int(dtype[1])
        if cdr:
            pos = 4 + -(-(pos - 4) // size) * size
        out[name] = pos
        pos += size * count
    return out


def _column(block: NDArray[np.uint8], offset: int, dtype: str, count: int) -> NDArray[np.float64]:
    width = int(dtype[1]) * count
    col = np.ascontiguousarray(block[:, offset : offset + width]).view("<" + dtype).astype(np.float64)
    return col[:, 0] if count == 1 else col


def _from_message(msg: Any, msgtype: str) -> tuple[int, dict[str, Any]]:
    stamp = msg.header.stamp
    values: dict[str, Any] = {}
    for name in WANTED[msgtype]:
        v = getattr(msg, name)
        values[name] = (v.x, v.y, v.z) if hasattr(v, "x") else v
    return stamp.sec * 1_000_000_000 + stamp.nanosec, values


def decode_block(
    block: NDArray[np.uint8], msgtype: str, cdr: bool
) -> tuple[NDArray[np.int64], dict[str, NDArray]] | None:
    """The group decoded column-wise, or None when its layout is not the expected one."""
    if cdr and not (block[:, :2] == (0, 1)).all():  # CDR_LE
        return None
    strlen = np.ascontiguousarray(block[:, 12:16]).view("<u4")[:, 0]
    if not (strlen == strlen[0]).all():
        return None
    offsets = _offsets(msgtype, int(strlen[0]), cdr)
    last = LAYOUT[msgtype][-1]
    if offsets[last[0]] + int(last[1][1]) * last[2] > block.shape[1]:
        return None
    words = np.ascontiguousarray(block[:, 4:12])  # sec, nsec: after the CDR header / the ROS 1 seq
    sec = (words[:, :4].view("<i4") if cdr else words[:, :4].view("<u4"))[:, 0].astype(np.int64)
    nsec = words[:, 4:8].view("<u4")[:, 0].astype(np.int64)
    dtypes = {name: (dtype, count) for name, dtype, count in LAYOUT[msgtype]}
    fields = {name: _column(block, offsets[name], *dtypes[name]) for name in WANTED[msgtype]}
    return sec * 1_000_000_000 + nsec, fields


def _same(a: Any, b: NDArray) -> bool:
    a = np.asarray(a, dtype=np.float64)
    return bool(((a == b) | (np.isnan(a) & np.isnan(b))).all())


def decode(raws: list[bytes], msgtype: str, cdr: bool, deserialize: Callable[[bytes], Any]) -> Decoded:
    """Decode the raw messages of one topic (in their order) into arrays."""
    n = len(raws)
    first = deserialize(raws[0])
    t_ns = np.empty(n, dtype=np.int64)
    fields: dict[str, NDArray[np.float64]] = {}
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    for length in np.unique(lengths).tolist():
        idx = np.flatnonzero(lengths == length)
        group = raws if len(idx) == n else [raws[i] for i in idx.tolist()]
        block = np.frombuffer(b"".join(group), dtype=np.uint8).reshape(len(idx), length)
        got = decode_block(block, msgtype, cdr)
        if got is not None:
            for k in (0, len(idx) - 1):  # the typestore must agree
                stamp, values = _from_message(deserialize(group[k]), msgtype)
                if stamp != got[0][k] or not all(_same(values[f], got[1][f][k]) for f in values):
                    got = None
                    break
        if got is None:
            rows = [_from_message(deserialize(raw), msgtype) for raw in group]
            got = (
                np.array([r[0] for r in rows], dtype=np.int64),
                {f: np.array([r[1][f] for r in rows], dtype=np.float64) for f in WANTED[msgtype]},
            )
        t_ns[idx] = got[0]
        for name, col in got[1].items():
            if name not in fields:
                fields[name] = np.empty((n, *col.shape[1:]), dtype=np.float64)
            fields[name][idx] = col
    return Decoded(t_ns, fields, first.header.frame_id)


def concat(parts: list[Decoded]) -> Decoded:
    """Decoded chunks of one topic joined, in order."""
    if len(parts) == 1:
        return parts[0]
    return Decoded(
        np.concatenate([p.t_ns for p in parts]),
        {name: np.concatenate([p.fields[name] for p in parts]) for name in parts[0].fields},
        parts[0].frame_id,
    )


def encode_block(
    template: bytes, msgtype: str, t_ns: NDArray[np.int64], fields: dict[str, Any]
) -> NDArray[np.uint8]:
    """Little-endian CDR messages as rows of a (N, len) byte matrix: ``template`` (one
    message as the typestore serializes it) with each row's stamp and ``fields`` (the
    WANTED ones, (N,) or (N, 3)) written in. Floats are rounded as the typestore does."""
    n = len(t_ns)
    if template[:2] != b"\x00\x01":
        raise ValueError("template is not little-endian CDR")
    block = np.tile(np.frombuffer(template, dtype=np.uint8), (n, 1))
    sec, nsec = np.divmod(np.asarray(t_ns, dtype=np.int64), 1_000_000_000)
    if n and (sec.min() < -(2**31) or sec.max() >= 2**31):
        raise ValueError("stamps beyond the int32 seconds of builtin_interfaces/Time")
    block[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    block[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    offsets = _offsets(msgtype, int.from_bytes(template[12:16], "little"), cdr=True)
    dtypes = {name: (dtype, count) for name, dtype, count in LAYOUT[msgtype]}
    for name, values in fields.items():
        dtype, count = dtypes[name]
        width = int(dtype[1]) * count
        col = np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(n, count).astype("<" + dtype))
        block[:, offsets[name] : offsets[name] + width] = col.view(np.uint8).reshape(n, width)
    return block
