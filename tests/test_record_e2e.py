"""End to end: a simulated walk served by emulated devices (ICM-20948 board on an I2C
bus, TFmini Plus on a pseudo-terminal) in real time, recorded with `record`, equals its
source sample by sample and maps as accurately as the simulated bag itself."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from drivers.devices import Factories
from drivers.emulated.board import imu_board
from drivers.emulated.tfmini_pty import TfminiPty
from slam.cli.record import record
from slam.config import Devices, ImuDevice, LidarDevice
from slam.evaluate import load_truth, map_errors
from slam.io import load_walk
from slam.methods import DEFAULT_METHOD, METHODS
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.sim.writer import write_sim
from slam.walk import RangeStatus, Walk

SCENARIO = """\
description: a short head sweep of the U-shaped space, TFmini Plus at 500 Hz
plan: u_shape
seed: 7
config:
  imu_profile: icm20948
  lidar_profile: {base: tfmini_plus, rate_hz: 500.0, sigma: 0.02}
imu:
  gyro_bias_initial_dps: 0.5
motion:
  still_s: 2.0  # the recorder starts a few 100 ms into it: the methods want a still start
  phases:
    - kind: sweep
      duration_s: 6
      axis: mixed
"""


def _match(walk_t, rec_t, walk_v, rec_v, tol, window_s=0.010, delay_s=0.0):
    """For each recorded sample, the walk sample of equal values (to ``tol``) nearest its
    time less ``delay_s``, within ``window_s``: (index or -1, recorded minus walk time)."""
    target = rec_t - delay_s
    span = int(np.ceil(window_s / np.median(np.diff(walk_t)))) + 1
    cands = np.clip(np.searchsorted(walk_t, target)[:, None] + np.arange(-span, span + 1), 0, len(walk_t) - 1)
    dist = np.abs(walk_t[cands] - target[:, None])
    same = (np.abs(walk_v[cands] - rec_v[:, None, :]) <= tol).all(axis=2)
    dist = np.where(same & (dist <= window_s), dist, np.inf)
    pick = dist.argmin(axis=1)
    best = np.where(np.isfinite(dist.min(axis=1)), cands[np.arange(len(cands)), pick], -1)
    return best, rec_t - walk_t[np.maximum(best, 0)]


def _host_times(walk: Walk, offset_ns: int, start_ns: int, t: np.ndarray) -> np.ndarray:
    """Recorded relative times as times of the source walk (its t = 0 was at start_ns)."""
    return (walk.t0_ns - offset_ns - start_ns + np.round(t * 1e9)) / 1e9


@pytest.mark.slow
def test_a_recorded_simulated_walk_equals_its_source_and_maps_as_well(tmp_path: Path) -> None:
    (tmp_path / "short.yaml").write_text(SCENARIO)
    sim = simulate(load_scenario(tmp_path / "short.yaml"))
    write_sim(sim, tmp_path / "sim")
    source, config = sim.walk, sim.config
    start = time.monotonic_ns() + 500_000_000
    bus = imu_board(source, start, "icm20948")
    with TfminiPty.from_walk(source.lidar, start_ns=start) as lidar:
        devices = Devices(
            lidar=LidarDevice(driver="tfmini_plus", url=lidar.path, rate_hz=500),
            imu=ImuDevice(driver="icm20948", magnetometer=False),
        )
        rec = record(
            config.model_copy(update={"devices": devices}),
            tmp_path / "recorded",
            source.duration_s + 0.3,  # the emulators fall silent at the end: a stall after 1 s
            Factories(bus=lambda n: bus),
        )
        assert lidar.received.startswith(bytes.fromhex("5A 06 03 F4 01 58"))  # 500 Hz asked for
    recorded = load_walk(tmp_path / "recorded", config)

    # IMU: every recorded sample is a source sample to one LSB, stamped within 2 ms of it
    t = _host_times(recorded, rec.offset_ns, start, recorded.imu.t)
    ref = np.hstack([source.imu.gyro, source.imu.accel])
    got = np.hstack([recorded.imu.gyro, recorded.imu.accel])
    lsb = np.array([config.imu_profile.gyro_lsb] * 3 + [config.imu_profile.accel_lsb] * 3) * 0.51
    idx, lag = _match(source.imu.t, t, ref, got, lsb)
    assert np.all(idx >= 0)
    # (the source starts before the recorder is up: count from its first sample)
    assert len(np.unique(idx)) == len(idx) > 0.97 * (idx[-1] - idx[0] + 1)  # under 3 % dropped
    # up within the walk's 2 s still start with 1 s of it left, twice what the methods
    # need (stationary_min_s): the start-up's own speed is no matter here (under two busy
    # loops the first sample recorded was the source's at 0.59 s)
    assert idx[0] < 1.0 * 375 and idx[-1] > len(source.imu) - 0.2 * 375
    assert np.mean(np.abs(lag) < 0.002) > 0.97

    # lidar: the source's ranges (in cm, as the TFmini sends them) and statuses, in order;
    # each recorded frame is the source frame nearest its stamp (frames are 2 ms apart)
    t = _host_times(recorded, rec.offset_ns, start, recorded.lidar.t)
    code = np.where(source.lidar.status == RangeStatus.OK, np.round(source.lidar.range * 100), -1.0)
    code[source.lidar.status == RangeStatus.INVALID] = -3
    code[source.lidar.status == RangeStatus.TOO_CLOSE] = -2
    code[(source.lidar.status == RangeStatus.OK) & (code < 10)] = -2  # blind zone
    status = recorded.lidar.status.astype(int)
    got_code = np.where(recorded.lidar.ok, np.round(recorded.lidar.range * 100), -status)
    rec_v, src_v, exact = got_code[:, None].astype(float), code[:, None], np.array([0.0])
    _, lag = _match(source.lidar.t, t, src_v, rec_v, exact)
    delay = float(np.median(lag))  # the emulator, a process of its own, sends a little late
    idx, lag = _match(source.lidar.t, t, src_v, rec_v, exact, window_s=0.003, delay_s=delay)
    assert np.mean(idx >= 0) > 0.98 and np.mean(np.diff(idx[idx >= 0]) > 0) > 0.98
    idx, lag = idx[idx >= 0], lag[idx >= 0]
    # under 1 % dropped: the frames recorded between the first and last matched, against
    # the source's (a frame the starved emulator sent late is stamped late, not lost)
    span = (t - delay >= source.lidar.t[idx[0]] - 0.001) & (t - delay <= source.lidar.t[idx[-1]] + 0.001)
    assert np.count_nonzero(span) > 0.99 * (idx[-1] - idx[0] + 1)
    assert idx[0] < 1.0 * 500 and idx[-1] > len(source.lidar) - 0.2 * 500
    # a batched read dates its newest frame half a period (1 ms) old, as it is on
    # average: the median a little early at most (-0.1 to -0.3 ms under four busy loops)
    assert -0.0005 <= delay < 0.003 and np.mean(np.abs(lag - delay) < 0.001) > 0.95  # jitter under 1 ms

    # the same map accuracy from the recording as from the simulated bag
    truth = load_truth(tmp_path / "sim")
    method = METHODS[DEFAULT_METHOD]
    direct, _ = map_errors(*_map(method(load_walk(tmp_path / "sim" / "walk", config), config)), truth)
    again, _ = map_errors(*_map(method(recorded, config)), truth)
    for key in ("mean_cm", "median_cm", "p95_cm"):
        assert again["all"][key] == pytest.approx(direct["all"][key], abs=0.3), key


def _map(result):
    return result.points, result.labels
