"""`hulidar record` on emulated devices: what the bag holds, how a recording ends (time,
Ctrl-C, kill -9, a full disk, a device that disappears or stalls) and the one-line
errors of devices that are missing, wrong or not permitted."""

from __future__ import annotations

import contextlib
import errno
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import serial
from drivers_walks import turning_walk
from rosbags.highlevel import AnyReader

from drivers.devices import Factories
from drivers.emulated.board import imu_board, lidarlite_bus
from drivers.emulated.tfmini_pty import Faults, TfminiPty, frames_from_walk
from drivers.errors import DeviceError
from slam.bag import read_walk
from slam.bag_stream import recover
from slam.cli import cli
from slam.cli.record import _signals_stop, record
from slam.config import Config, load_config
from slam.errors import HulidarError
from slam.walk import RangeStatus, status_from_ranges

HERE = Path(__file__).resolve().parent
# The entry point of the interpreter running the tests (any venv, any checkout).
HULIDAR = [str(Path(sys.executable).parent / "hulidar")]


def devices_config(lidar_url: str | None, imu: bool = True, **extra: object) -> Config:
    devices: dict[str, object] = {}
    if lidar_url is not None:
        devices["lidar"] = {"driver": "tfmini_plus", "url": lidar_url}
    if imu:
        devices["imu"] = {"driver": "icm20948", "url": "i2c:1:0x68"}
        devices["barometer"] = {"driver": "bmp280", "url": "i2c:1:0x77"}
    return load_config(overrides={"lidar_profile": "tfmini_plus", "devices": devices, **extra})


def test_a_recording_holds_every_stream_with_tf_static(tmp_path: Path) -> None:
    walk = turning_walk(seconds=3.0)
    start = time.monotonic_ns() + 200_000_000
    bus = imu_board(walk, start)
    bias = (0.01, -0.02, 0.03)
    with TfminiPty.from_walk(walk.lidar, start_ns=start) as lidar:
        config = devices_config(lidar.path, imu_calibration={"gyro_bias": list(bias)})
        rec = record(config, tmp_path / "walk", 2.0, Factories(bus=lambda n: bus))
    assert rec.reason == "time" and len(rec.status_lines) >= 1
    assert "imu" in rec.status_lines[0] and "dropped" in rec.status_lines[0]
    with AnyReader([tmp_path / "walk"]) as reader:
        assert set(reader.topics) == {
            "/imu/data_raw",
            "/lidar/range",
            "/imu/mag",
            "/imu/pressure",
            "/tf_static",
        }
        assert reader.topics["/tf_static"].msgcount == 1
    got = read_walk(tmp_path / "walk", config)
    assert got.calibration.source == "tf_static"
    np.testing.assert_allclose(got.calibration.lidar_translation, config.mounting.lidar_xyz)
    n_imu = len(got.imu)
    assert 0.95 * 375 * 1.8 < n_imu < 375 * 2.3
    assert 0.95 * 100 * 1.8 < len(got.lidar) < 100 * 2.3
    assert got.mag is not None and len(got.mag) > 150 and got.pressure is not None and len(got.pressure) >= 20
    assert got.pressure.pascal == pytest.approx(101325.0, abs=30)
    # statuses survive as REP-117 values: the walk has ~5 % no-returns and ~2 % invalid
    assert 0 < np.mean(got.lidar.status == RangeStatus.NO_RETURN) < 0.15
    assert 0 < np.mean(got.lidar.status == RangeStatus.INVALID) < 0.08
    # the configured gyro bias was subtracted: the walk's gyro x is 0.3 sin(.), mean ~0
    i = np.argmin(np.abs(walk.imu.gyro[:, 0] - (got.imu.gyro[0, 0] + bias[0])))
    assert abs(walk.imu.gyro[i, 0] - bias[0] - got.imu.gyro[0, 0]) < 3e-4


def test_a_stop_closes_the_bag_cleanly(tmp_path: Path) -> None:
    walk = turning_walk(seconds=3.0)
    start = time.monotonic_ns()
    stop = threading.Event()
    with TfminiPty.from_walk(walk.lidar, start_ns=start) as lidar:
        threading.Timer(1.0, stop.set).start()
        rec = record(devices_config(lidar.path, imu=False), tmp_path / "walk", None, stop=stop)
    assert rec.reason == "stopped" and 0.5 < rec.seconds < 1.5
    with AnyReader([tmp_path / "walk"]) as reader:
        assert reader.topics["/lidar/range"].msgcount == rec.counts["lidar"]


@pytest.fixture
def spawn() -> Iterator[Callable[..., subprocess.Popen]]:
    """Starts tests/emulated_recorder.py in a session of its own; what is left running at
    teardown (the device emulators, or all of it after a failing assertion) is killed."""
    procs: list[subprocess.Popen] = []

    def start(out: Path, seconds: float, **kwargs: object) -> subprocess.Popen:
        env = {**os.environ, "PYTHONPATH": str(HERE)}
        proc = subprocess.Popen(
            [sys.executable, str(HERE / "emulated_recorder.py"), str(out), str(seconds)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            start_new_session=True,
            **kwargs,  # type: ignore[call-overload]
        )
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        # The emulated TFmini's forked child outlives a SIGKILLed recorder and holds its
        # pipes open: end the whole process group.
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)


@pytest.mark.slow
def test_kill_9_leaves_a_bag_short_by_at_most_a_second(
    tmp_path: Path, spawn: Callable[..., subprocess.Popen]
) -> None:
    out = tmp_path / "walk"
    proc = spawn(out, 30.0)
    assert proc.stdout is not None
    for _ in range(3):  # three status lines: three seconds recorded
        assert "imu" in proc.stdout.readline()
    killed_ns = time.time_ns()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    recover(out)  # only rolls back a commit cut half-way, if there was one
    with AnyReader([out]) as reader:
        imu = reader.topics["/imu/data_raw"]
        assert imu.msgcount > 0
        stamps = [t for _, t, _ in reader.messages(connections=imu.connections)]
    assert killed_ns - stamps[-1] < 1_000_000_000
    walk = read_walk(out, load_config(overrides={"lidar_profile": "tfmini_plus"}))
    assert walk.duration_s > 2.5
    assert (killed_ns - walk.t0_ns) / 1e9 - walk.imu.t[-1] < 1.0


@pytest.mark.slow
def test_a_full_disk_fails_loudly_and_keeps_what_was_flushed(
    tmp_path: Path, spawn: Callable[..., subprocess.Popen]
) -> None:
    out = tmp_path / "walk"

    def small_files() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (400_000, 400_000))

    proc = spawn(out, 30.0, preexec_fn=small_files)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "is the disk full?" in lines[0] and "keeps what was flushed" in lines[0]
    walk = read_walk(out, load_config(overrides={"lidar_profile": "tfmini_plus"}))
    assert walk.duration_s > 0.5


def test_a_device_that_disappears_ends_the_recording_with_an_error(tmp_path: Path) -> None:
    """Unplugged at the first status line, a second into the recording, whatever the
    start-up took (a stall 0.8 s after the emulator's start came after 37-41 frames, in 2
    runs of 6 under two busy loops)."""
    walk = turning_walk(seconds=10.0)
    with TfminiPty.from_walk(walk.lidar) as lidar, pytest.raises(DeviceError) as err:
        config = devices_config(lidar.path, imu=False)
        record(config, tmp_path / "walk", 5.0, on_status=lambda _: lidar.hang_up())
    msg = str(err.value)
    assert "\n" not in msg and "unplugged or lost power" in msg and "kept in" in msg
    with AnyReader([tmp_path / "walk"]) as reader:
        assert reader.topics["/lidar/range"].msgcount > 50


def test_a_stalled_sensor_ends_the_recording_with_an_error(tmp_path: Path) -> None:
    """Silent from the first status line on, the port open."""
    walk = turning_walk(seconds=10.0)
    with (
        TfminiPty.from_walk(walk.lidar) as lidar,
        pytest.raises(DeviceError, match=r"no frames for 1\.\d s: the sensor stalled"),
    ):
        config = devices_config(lidar.path, imu=False)
        record(config, tmp_path / "walk", 5.0, on_status=lambda _: lidar.stall())
    with AnyReader([tmp_path / "walk"]) as reader:
        assert reader.topics["/lidar/range"].msgcount > 50


def test_a_noisy_line_loses_only_the_broken_frames(tmp_path: Path) -> None:
    """Garbage between frames, frames split across reads, 5 % bad checksums: what is
    recorded is exactly the run of good frames sent, none lost and none made up."""
    walk = turning_walk(seconds=3.0)
    faults = Faults(garbage_rate=0.2, split_frames=True, bad_checksum_rate=0.05, seed=3)
    with TfminiPty.from_walk(walk.lidar, faults=faults) as lidar:
        rec = record(devices_config(lidar.path, imu=False), tmp_path / "walk", 2.0)
    # after the emulator has ended: a bad checksum it sent is only then surely counted
    sent, corrupted = lidar.sent, set(lidar.corrupted)
    assert len(corrupted) > 3
    dist, _ = frames_from_walk(walk.lidar)
    code = np.where(walk.lidar.status == RangeStatus.OK, dist, -walk.lidar.status.astype(np.int64))
    good = np.array([code[i] for i in range(sent) if i not in corrupted])
    with AnyReader([tmp_path / "walk"]) as reader:
        conns = reader.topics["/lidar/range"].connections
        ranges = np.array([reader.deserialize(raw, c.msgtype).range for c, _, raw in reader.messages(conns)])
    status = status_from_ranges(ranges)
    got = np.where(
        status == RangeStatus.OK, np.round(np.where(status == 0, ranges, 0) * 100), -status.astype(int)
    )
    starts = [k for k in range(len(good) - len(got) + 1) if np.array_equal(good[k : k + len(got)], got)]
    assert starts, "the recorded frames are not a run of the good frames sent"
    assert rec.counts["lidar"] == len(got) > 150
    assert rec.drops[next(iter(rec.drops))] >= len(corrupted) - starts[0] - 3


# ---------------------------------------------------------------------------- one-line errors


def _cli(tmp_path: Path, devices: str) -> subprocess.CompletedProcess:
    cfg = tmp_path / "helmet.yaml"
    cfg.write_text(f"lidar_profile: tfmini_plus\ndevices: {devices}\n")
    return subprocess.run(
        [*HULIDAR, "record", "--config", str(cfg), "--out", str(tmp_path / "walk"), "--seconds", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize(
    ("devices", "says"),
    [
        (
            "{lidar: {driver: tfmini_plus, url: /dev/ttyNOPE0}}",
            "no such serial port /dev/ttyNOPE0: check the cable",
        ),
        ("{imu: {driver: icm20948, url: 'i2c:97:0x68'}}", "no /dev/i2c-97: check the bus number"),
        (
            "{lidar: {driver: tfmini_plus, url: 'socket://127.0.0.1:9'}}",
            "nothing listens at socket://127.0.0.1:9",
        ),
        ("{}", "no lidar or imu or barometer under `devices:`"),
    ],
)
def test_missing_devices_are_one_line_errors_through_the_cli(tmp_path: Path, devices: str, says: str) -> None:
    run = _cli(tmp_path, devices)
    assert run.returncode == 1
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert run.stderr.startswith("error: ") and says in run.stderr
    assert not (tmp_path / "walk").exists()  # nothing half-made is left behind


def test_a_lidar_sending_no_frames_is_an_error_naming_what_to_check(tmp_path: Path) -> None:
    """A port that opens but carries no frames (wrong baud, swapped wires, I2C mode)."""
    quiet = TfminiPty(np.zeros(0), np.zeros(0), np.zeros(0))
    with quiet:
        run = _cli(tmp_path, f"{{lidar: {{driver: tfmini_plus, url: {quiet.path}}}}}")
    assert run.returncode == 1 and run.stderr.count("\n") == 1
    assert "no TFmini Plus frames within 1.5 s" in run.stderr and "baud rate (115200)" in run.stderr


def _cli_in_process(tmp_path: Path, devices: dict, make: Factories) -> DeviceError:
    import yaml

    cfg = tmp_path / "helmet.yaml"
    cfg.write_text(yaml.safe_dump({"devices": devices}))
    args = ["record", "--config", str(cfg), "--out", str(tmp_path / "walk"), "--seconds", "1"]
    with pytest.raises(DeviceError) as err:
        cli.main(args, standalone_mode=False, obj={"factories": make})
    return err.value


def test_a_wrong_who_am_i_is_one_line_through_the_cli(tmp_path: Path) -> None:
    bus = imu_board(turning_walk(0.5), time.monotonic_ns(), "icm20948", who_am_i=0x73)
    err = _cli_in_process(tmp_path, {"imu": {"driver": "icm20948"}}, Factories(bus=lambda n: bus))
    msg = str(err)
    assert "\n" not in msg
    assert msg.startswith("ICM-20948 at i2c:1:0x68: ID register 0x00 reads 0x73, expected 0xea")
    assert "check the driver named in the config" in msg


def test_permission_errors_suggest_the_groups(tmp_path: Path) -> None:
    def no_bus(bus: int) -> object:
        raise PermissionError(errno.EACCES, "Permission denied", f"/dev/i2c-{bus}")

    err = _cli_in_process(tmp_path, {"imu": {"driver": "icm20948"}}, Factories(bus=no_bus))  # type: ignore[arg-type]
    assert "permission denied on /dev/i2c-1: add your user to the i2c group" in str(err)

    def no_port(url: str, **kwargs: object) -> serial.Serial:
        port = serial.Serial()  # what pyserial raises for a port the user may not open
        port.open = lambda: (_ for _ in ()).throw(  # type: ignore[method-assign]
            serial.SerialException(errno.EACCES, f"could not open port {url}: [Errno 13] Permission denied")
        )
        return port

    err = _cli_in_process(
        tmp_path, {"lidar": {"driver": "tfmini_plus", "url": "/dev/ttyUSB0"}}, Factories(serial=no_port)
    )
    assert "\n" not in str(err)
    assert "permission denied on /dev/ttyUSB0: add your user to the dialout group" in str(err)


def test_a_signal_sets_the_recordings_stop_and_a_second_one_interrupts() -> None:
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    stop = threading.Event()
    with pytest.raises(KeyboardInterrupt), _signals_stop(stop) as caught:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.wait(5.0) and caught == [signal.SIGTERM]
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C again, as for a close that hangs
        time.sleep(5.0)
    assert {sig: signal.getsignal(sig) for sig in handlers} == handlers


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_through_the_cli_closes_the_bag_cleanly(tmp_path: Path, sig: int) -> None:
    """The signal sets the recording's stop, and the bag's metadata.yaml counts every
    message of its database (a KeyboardInterrupt raised between rosbags' insert and its
    count once left them 107 against 108)."""
    # The emulator serves the walk from now on and falls silent at its end, a stall to the
    # recorder: a 6 s walk gives the stall error at 7 s, and under two busy loops the first
    # status line came 2.7-3.7 s after the emulator's start (a 3 s walk: no frames for the
    # probe once in 3). The walk outlasts the test instead.
    walk = turning_walk(seconds=40.0)
    with TfminiPty.from_walk(walk.lidar) as lidar:
        cfg = tmp_path / "helmet.yaml"
        cfg.write_text(
            f"lidar_profile: tfmini_plus\ndevices: {{lidar: {{driver: tfmini_plus, url: {lidar.path}}}}}\n"
        )
        proc = subprocess.Popen(
            [*HULIDAR, "record", "--config", str(cfg), "--out", str(tmp_path / "walk")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stderr is not None
        status = proc.stderr.readline()  # the live status line, once a second
        assert "lidar" in status and "Hz" in status and "dropped: none" in status
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "s recorded" in out and "interrupted" in out
    with AnyReader([tmp_path / "walk"]) as reader:  # metadata.yaml of the clean close
        counted = reader.topics["/lidar/range"].msgcount
        assert counted == sum(1 for _ in reader.messages(reader.topics["/lidar/range"].connections)) > 80


def test_a_lidarlite_and_an_mpu9255_board_record_too(tmp_path: Path) -> None:
    walk = turning_walk(seconds=3.0, imu_hz=500.0)
    start = time.monotonic_ns()
    board = imu_board(walk, start, "mpu9255")
    lite = lidarlite_bus(walk, start)
    config = load_config(
        overrides={
            "imu_profile": "mpu9255",
            "devices": {
                "lidar": {"driver": "lidarlite_v3", "url": "i2c:0:0x62"},
                "imu": {"driver": "mpu9255", "url": "i2c:1:0x68"},
                "barometer": {"driver": "bmp180", "url": "i2c:1:0x77"},
            },
        }
    )
    rec = record(config, tmp_path / "walk", 1.5, Factories(bus=lambda n: board if n == 1 else lite))
    got = read_walk(tmp_path / "walk", config)
    assert 0.9 * 500 * 1.3 < len(got.imu) < 500 * 1.8  # FIFO: every sample
    assert len(got.lidar) > 100 * 1.3  # triggered measurements: as fast as they complete
    assert got.mag is not None and len(got.mag) > 80 and got.pressure is not None and len(got.pressure) > 10
    assert rec.drops == {s: 0 for s in rec.drops}
    model = lite.devices[0x62]
    assert model.repeated_start_reads == 0  # type: ignore[attr-defined]


def test_a_profile_of_another_sensor_is_worth_a_warning() -> None:
    from slam.cli.record import profile_warnings

    config = load_config(overrides={"devices": {"lidar": {"driver": "tfmini_plus", "url": "/dev/ttyUSB0"}}})
    (warning,) = profile_warnings(config)  # the default lidar profile is the LIDAR-Lite's
    assert "devices.lidar is a tfmini_plus but lidar_profile is 'Garmin LIDAR-Lite v3'" in warning
    assert profile_warnings(devices_config("/dev/ttyUSB0")) == []


def test_a_recording_never_overwrites(tmp_path: Path) -> None:
    (tmp_path / "walk").mkdir()
    with pytest.raises(HulidarError, match="exists already: choose a new --out"):
        record(devices_config("/dev/ttyUSB0"), tmp_path / "walk", 1.0)
