"""Reading bags written straight with rosbags, and the write_walk -> read_walk round trip."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import IMU, MAG, PRESSURE, RANGE, TF, Msgs, typestore, write_bag
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from scipy.spatial.transform import Rotation

import slam.bag
from slam.bag import read_walk, write_walk
from slam.config import load_config
from slam.errors import HulidarError
from slam.io import load_walk
from slam.mounting import calibration_from_config
from slam.msg_arrays import WANTED, decode, decode_block, encode_block
from slam.walk import (
    Calibration,
    ImuSamples,
    LidarSamples,
    MagSamples,
    PressureSamples,
    RangeStatus,
    Walk,
    status_from_ranges,
)

CONFIG = load_config()
T0 = 1_700_000_123_456_789_012
MOUNT_XYZ = np.array([0.11, -0.02, 0.04])
MOUNT_Q = Rotation.from_euler("xyz", [0.0, 30.0, 5.0], degrees=True).as_quat()


def _stamps(rng: np.random.Generator, n: int, period_ns: int, start: int) -> np.ndarray:
    """Increasing ns stamps with jitter, so that no stamp sits on a round number."""
    return start + np.cumsum(period_ns + rng.integers(-period_ns // 10, period_ns // 10, n))


def _recording(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.3, 8.0, 250).astype(np.float32)
    ranges[[5, 17, 90]] = np.inf
    ranges[[33, 34]] = -np.inf
    ranges[[120]] = np.nan
    return {
        "imu_t": _stamps(rng, 200, 2_666_667, T0),
        "gyro": rng.normal(0, 0.5, (200, 3)),
        "accel": rng.normal(0, 1, (200, 3)) + np.array([0.0, 0.0, 9.81]),
        "lidar_t": _stamps(rng, 250, 2_000_000, T0 - 1_000_000),
        "range": ranges,
        "mag_t": _stamps(rng, 50, 10_000_000, T0 + 3_000_000),
        "mag": rng.normal(0, 3e-5, (50, 3)),
        "pressure_t": _stamps(rng, 20, 25_000_000, T0 + 5_000_000),
        "pressure": rng.uniform(99_000, 102_000, 20),
    }


def _messages(m: Msgs, rec: dict[str, np.ndarray], tf: str | None = "forward") -> list[tuple]:
    # record time is the stamp plus 7 ms, as a recorder's clock would be: the reader
    # must use header.stamp, not the record time
    late = 7_000_000
    out = [
        ("/imu/data_raw", IMU, int(t) + late, m.imu(int(t), "helmet_imu", g, a))
        for t, g, a in zip(rec["imu_t"], rec["gyro"], rec["accel"], strict=True)
    ]
    out += [
        ("/lidar/range", RANGE, int(t) + late, m.range(int(t), "brim_lidar", r))
        for t, r in zip(rec["lidar_t"], rec["range"], strict=True)
    ]
    out += [
        ("/imu/mag", MAG, int(t) + late, m.mag(int(t), "helmet_imu", f))
        for t, f in zip(rec["mag_t"], rec["mag"], strict=True)
    ]
    out += [
        ("/imu/pressure", PRESSURE, int(t) + late, m.pressure(int(t), "helmet_imu", p))
        for t, p in zip(rec["pressure_t"], rec["pressure"], strict=True)
    ]
    if tf == "forward":
        out.append(("/tf_static", TF, T0, m.tf(T0, "helmet_imu", "brim_lidar", MOUNT_XYZ, MOUNT_Q)))
    elif tf == "inverse":
        inv = Rotation.from_quat(MOUNT_Q).inv()
        out.append(
            ("/tf_static", TF, T0, m.tf(T0, "brim_lidar", "helmet_imu", -inv.apply(MOUNT_XYZ), inv.as_quat()))
        )
    out.sort(key=lambda x: x[2])
    return out


def _abs_ns(walk: Walk, t: np.ndarray) -> np.ndarray:
    return walk.t0_ns + np.round(t * 1e9).astype(np.int64)


FORMATS = [
    ("ros1", "noetic"),
    ("sqlite3", "humble"),
    ("mcap", "humble"),
    ("sqlite3", "jazzy"),
    ("mcap", "jazzy"),
]


@pytest.mark.parametrize(("fmt", "distro"), FORMATS)
def test_bag_written_with_rosbags_reads_every_sample(tmp_path: Path, fmt: str, distro: str) -> None:
    ts = typestore(fmt, distro)
    rec = _recording()
    path = tmp_path / ("walk.bag" if fmt == "ros1" else "walk")
    write_bag(path, fmt, ts, _messages(Msgs(ts), rec))
    walk = load_walk(path, CONFIG)

    assert walk.t0_ns == rec["imu_t"][0]
    assert len(walk.imu) == 200 and len(walk.lidar) == 250
    np.testing.assert_array_equal(_abs_ns(walk, walk.imu.t), rec["imu_t"])
    np.testing.assert_array_equal(_abs_ns(walk, walk.lidar.t), rec["lidar_t"])
    assert walk.lidar.t[0] < 0  # the first range is 1 ms before the first IMU sample
    np.testing.assert_array_equal(walk.imu.gyro, rec["gyro"])
    np.testing.assert_array_equal(walk.imu.accel, rec["accel"])
    np.testing.assert_array_equal(walk.lidar.range, rec["range"].astype(np.float64))
    np.testing.assert_array_equal(walk.lidar.status, status_from_ranges(rec["range"].astype(np.float64)))
    assert np.count_nonzero(walk.lidar.status == RangeStatus.NO_RETURN) == 3
    assert np.count_nonzero(walk.lidar.status == RangeStatus.TOO_CLOSE) == 2
    assert np.count_nonzero(walk.lidar.status == RangeStatus.INVALID) == 1
    assert walk.mag is not None and walk.pressure is not None
    np.testing.assert_array_equal(_abs_ns(walk, walk.mag.t), rec["mag_t"])
    np.testing.assert_array_equal(walk.mag.field, rec["mag"])
    np.testing.assert_array_equal(_abs_ns(walk, walk.pressure.t), rec["pressure_t"])
    np.testing.assert_array_equal(walk.pressure.pascal, rec["pressure"])

    cal = walk.calibration
    assert (cal.imu_frame, cal.lidar_frame, cal.source) == ("helmet_imu", "brim_lidar", "tf_static")
    np.testing.assert_array_equal(cal.lidar_translation, MOUNT_XYZ)
    np.testing.assert_array_equal(cal.lidar_quaternion, MOUNT_Q)
    assert (
        cal.min_range == np.float32(0.05) and cal.max_range == 40.0 and cal.field_of_view == np.float32(0.008)
    )
    assert walk.repairs == ()


def test_inverse_tf_static_gives_the_same_mounting(tmp_path: Path) -> None:
    ts = typestore("sqlite3")
    write_bag(tmp_path / "walk", "sqlite3", ts, _messages(Msgs(ts), _recording(), tf="inverse"))
    cal = read_walk(tmp_path / "walk", CONFIG).calibration
    assert cal.source == "tf_static"
    np.testing.assert_allclose(cal.lidar_translation, MOUNT_XYZ, atol=1e-12)
    assert abs(abs(np.dot(cal.lidar_quaternion, MOUNT_Q)) - 1) < 1e-12


def test_without_tf_static_the_config_mounting_is_used(tmp_path: Path) -> None:
    ts = typestore("mcap")
    write_bag(tmp_path / "walk", "mcap", ts, _messages(Msgs(ts), _recording(), tf=None))
    config = load_config(
        overrides={"mounting": {"lidar_xyz": [0.2, 0.0, 0.05], "lidar_rpy_deg": [0.0, 45.0, 0.0]}}
    )
    cal = read_walk(tmp_path / "walk", config).calibration
    assert cal.source == "config"
    assert (cal.imu_frame, cal.lidar_frame) == ("helmet_imu", "brim_lidar")  # from the headers
    np.testing.assert_allclose(cal.lidar_translation, [0.2, 0.0, 0.05])
    # 45 deg pitch down (REP-103: +pitch turns x towards -z): the beam points forward-down
    np.testing.assert_allclose(cal.beam_in_imu(), [np.sqrt(0.5), 0.0, -np.sqrt(0.5)], atol=1e-12)


def _walk() -> Walk:
    rec = _recording(3)
    rel = (rec["imu_t"] - rec["imu_t"][0]) * 1e-9

    def t(key: str) -> np.ndarray:
        return (rec[key] - rec["imu_t"][0]).astype(np.float64) * 1e-9

    ranges = rec["range"].astype(np.float64)
    ranges[200] = 1 / 3  # not a float32: stored as the nearest float32
    cal = calibration_from_config(CONFIG)
    return Walk(
        imu=ImuSamples(rel, rec["gyro"], rec["accel"]),
        lidar=LidarSamples(t("lidar_t"), ranges, status_from_ranges(ranges)),
        calibration=Calibration(
            imu_frame="imu_link",
            lidar_frame="lidar_link",
            lidar_translation=MOUNT_XYZ,
            lidar_quaternion=MOUNT_Q,
            min_range=cal.min_range,
            max_range=cal.max_range,
            field_of_view=cal.field_of_view,
        ),
        mag=MagSamples(t("mag_t"), rec["mag"]),
        pressure=PressureSamples(t("pressure_t"), rec["pressure"]),
        t0_ns=int(rec["imu_t"][0]),
    )


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_write_read_round_trip_is_exact(tmp_path: Path, storage: str) -> None:
    walk = _walk()
    back = read_walk(write_walk(walk, tmp_path / "walk", CONFIG, storage=storage), CONFIG)
    assert back.t0_ns == walk.t0_ns
    for a, b in (
        (walk.imu, back.imu),
        (walk.lidar, back.lidar),
        (walk.mag, back.mag),
        (walk.pressure, back.pressure),
    ):
        np.testing.assert_array_equal(_abs_ns(back, b.t), _abs_ns(walk, a.t))
    np.testing.assert_array_equal(back.imu.gyro, walk.imu.gyro)
    np.testing.assert_array_equal(back.imu.accel, walk.imu.accel)
    np.testing.assert_array_equal(back.lidar.range, walk.lidar.range.astype(np.float32).astype(np.float64))
    assert back.lidar.range[200] != 1 / 3 and back.lidar.range[200] == np.float32(1 / 3)
    np.testing.assert_array_equal(back.lidar.status, walk.lidar.status)
    np.testing.assert_array_equal(back.mag.field, walk.mag.field)
    np.testing.assert_array_equal(back.pressure.pascal, walk.pressure.pascal)
    np.testing.assert_array_equal(back.calibration.lidar_translation, MOUNT_XYZ)
    np.testing.assert_allclose(back.calibration.lidar_quaternion, MOUNT_Q, rtol=0, atol=1e-15)
    assert back.calibration.source == "tf_static" and back.repairs == ()


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_write_walk_is_byte_for_byte_deterministic(tmp_path: Path, storage: str) -> None:
    def digest(folder: Path) -> dict[str, str]:
        write_walk(_walk(), folder / "walk", CONFIG, storage=storage)
        return {
            p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((folder / "walk").iterdir())
        }

    first, second = digest(tmp_path / "a"), digest(tmp_path / "b")
    assert len(first) == 2 and first == second
    # and reading it back and writing again gives the same bytes once more
    again = tmp_path / "c" / "walk"
    write_walk(read_walk(tmp_path / "a" / "walk", CONFIG), again, CONFIG, storage=storage)
    assert {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(again.iterdir())} == first


def test_written_bag_follows_the_contract(tmp_path: Path) -> None:
    path = write_walk(_walk(), tmp_path / "walk", CONFIG)
    with AnyReader([path]) as reader:
        topics = reader.topics
        assert {name: (info.msgtype, info.msgcount) for name, info in topics.items()} == {
            "/imu/data_raw": (IMU, 200),
            "/lidar/range": (RANGE, 250),
            "/imu/mag": (MAG, 50),
            "/imu/pressure": (PRESSURE, 20),
            "/tf_static": (TF, 1),
        }
        (tf_conn,) = topics["/tf_static"].connections
        assert tf_conn.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
        conns = topics["/imu/data_raw"].connections + topics["/lidar/range"].connections
        for conn, record_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert record_ns == stamp
            if conn.msgtype == IMU:
                assert msg.orientation_covariance[0] == -1
            else:
                assert msg.radiation_type == msg.INFRARED and msg.max_range == 40.0


def test_load_walk_opens_bare_storage_files(tmp_path: Path) -> None:
    walk = _walk()
    mcap_dir = write_walk(walk, tmp_path / "m", CONFIG, storage="mcap")
    db_dir = write_walk(walk, tmp_path / "s", CONFIG, storage="sqlite3")
    (mcap_dir / "metadata.yaml").unlink()  # a folder holding one .mcap, as some recorders leave it
    for path in (mcap_dir / "m.mcap", mcap_dir, db_dir / "s.db3"):
        back = load_walk(path, CONFIG)
        assert len(back.imu) == 200 and len(back.lidar) == 250 and back.t0_ns == walk.t0_ns


def test_progress_bar_only_when_asked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_walk(_walk(), tmp_path / "walk", CONFIG)
    read_walk(path, CONFIG)
    assert capsys.readouterr().err == ""
    read_walk(path, CONFIG, progress=True)
    assert "521/521" in capsys.readouterr().err  # 200 + 250 + 50 + 20 + 1 messages


@pytest.mark.parametrize(("fmt", "distro"), FORMATS)
def test_columnwise_decoding_matches_the_typestore(fmt: str, distro: str) -> None:
    """Frames of every length (so every CDR padding) mixed in one topic, in order."""
    ts = typestore(fmt, distro)
    m = Msgs(ts)
    rng = np.random.default_rng(9)
    frames = ["", "a", "ab", "imu", "imu_", "imu_l", "imu_li", "imu_lin", "imu_link", "/helmet/imu_link"]
    pick = rng.integers(0, len(frames), 300)
    stamps = T0 + rng.integers(0, 10**9, 300)
    built = {
        IMU: [
            m.imu(int(t), frames[k], rng.normal(size=3), rng.normal(size=3))
            for t, k in zip(stamps, pick, strict=True)
        ],
        RANGE: [
            m.range(int(t), frames[k], rng.uniform(0, 9), 0.1, 12.0, 0.03)
            for t, k in zip(stamps, pick, strict=True)
        ],
        MAG: [m.mag(int(t), frames[k], rng.normal(size=3)) for t, k in zip(stamps, pick, strict=True)],
        PRESSURE: [
            m.pressure(int(t), frames[k], rng.uniform(9e4, 1e5)) for t, k in zip(stamps, pick, strict=True)
        ],
    }
    serialize = ts.serialize_ros1 if fmt == "ros1" else ts.serialize_cdr
    deserialize = ts.deserialize_ros1 if fmt == "ros1" else ts.deserialize_cdr
    for msgtype, msgs in built.items():
        raws = [bytes(serialize(msg, msgtype)) for msg in msgs]
        got = decode(raws, msgtype, fmt != "ros1", lambda raw, t=msgtype: deserialize(raw, t))
        np.testing.assert_array_equal(got.t_ns, stamps)
        assert got.frame_id == frames[pick[0]]
        for name in WANTED[msgtype]:
            want = [getattr(deserialize(raw, msgtype), name) for raw in raws]
            want = [(v.x, v.y, v.z) if hasattr(v, "x") else v for v in want]
            np.testing.assert_array_equal(got.fields[name], np.array(want, dtype=np.float64))
            # and the column-wise path itself, not its message-by-message fallback, got them
            for k in range(len(frames)):
                group = np.flatnonzero(pick == k)
                block = np.array([np.frombuffer(raws[i], dtype=np.uint8) for i in group])
                columns = decode_block(block, msgtype, fmt != "ros1")
                assert columns is not None, (msgtype, frames[k])
                np.testing.assert_array_equal(columns[0], stamps[group])
                np.testing.assert_array_equal(columns[1][name], got.fields[name][group])


def test_big_endian_cdr_is_decoded_message_by_message() -> None:
    ts = typestore("sqlite3")
    m = Msgs(ts)
    msgs = [m.range(T0 + i, "lidar_link", 0.5 + i, 0.1, 12.0, 0.03) for i in range(5)]
    raws = [bytes(ts.serialize_cdr(msg, RANGE, little_endian=False)) for msg in msgs]
    assert raws[0][1] == 0  # CDR_BE: the column-wise path does not apply
    got = decode(raws, RANGE, True, lambda raw: ts.deserialize_cdr(raw, RANGE))
    np.testing.assert_array_equal(got.fields["range"], [0.5, 1.5, 2.5, 3.5, 4.5])
    np.testing.assert_array_equal(got.t_ns, T0 + np.arange(5))


def test_write_walk_does_not_overwrite(tmp_path: Path) -> None:
    path = write_walk(_walk(), tmp_path / "walk", CONFIG)
    with pytest.raises(HulidarError, match="exists already"):
        write_walk(_walk(), path, CONFIG)


@pytest.mark.parametrize("frame", ["", "imu", "imu_link", "/helmet/lidar_link"])
def test_columnwise_encoding_is_the_typestore_serialization(frame: str) -> None:
    ts, rng = typestore("sqlite3"), np.random.default_rng(4)
    m = Msgs(ts)
    stamps = T0 + np.sort(rng.integers(0, 10**10, 50))
    vec_a, vec_b = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    ranges = rng.uniform(0, 40, 50)
    ranges[[1, 2, 3]] = [np.inf, -np.inf, np.nan]
    scalars = rng.uniform(9e4, 1e5, 50)
    cases = {
        IMU: (
            [m.imu(int(t), frame, a, b) for t, a, b in zip(stamps, vec_a, vec_b, strict=True)],
            {"angular_velocity": vec_a, "linear_acceleration": vec_b},
        ),
        RANGE: ([m.range(int(t), frame, r) for t, r in zip(stamps, ranges, strict=True)], {"range": ranges}),
        MAG: (
            [m.mag(int(t), frame, a) for t, a in zip(stamps, vec_a, strict=True)],
            {"magnetic_field": vec_a},
        ),
        PRESSURE: (
            [m.pressure(int(t), frame, p) for t, p in zip(stamps, scalars, strict=True)],
            {"fluid_pressure": scalars},
        ),
    }
    for msgtype, (msgs, fields) in cases.items():
        template = bytes(ts.serialize_cdr(msgs[0], msgtype))
        block = encode_block(template, msgtype, stamps, fields)
        assert [row.tobytes() for row in block] == [bytes(ts.serialize_cdr(msg, msgtype)) for msg in msgs]


def test_long_walks_are_decoded_in_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_walk(_walk(), tmp_path / "walk", CONFIG)
    whole = read_walk(path, CONFIG)
    monkeypatch.setattr(slam.bag, "CHUNK", 7)  # 200 IMU messages: 29 chunks, the last one short
    chunked = read_walk(path, CONFIG)
    for a, b in ((whole.imu, chunked.imu), (whole.lidar, chunked.lidar), (whole.mag, chunked.mag)):
        np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(whole.imu.gyro, chunked.imu.gyro)
    np.testing.assert_array_equal(whole.lidar.range, chunked.lidar.range)
    np.testing.assert_array_equal(whole.lidar.status, chunked.lidar.status)
