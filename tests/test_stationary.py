"""Still stretches of an IMU: found with their edges, whatever the gyro bias."""

from __future__ import annotations

import numpy as np
import pytest

from slam.stationary import stationary_intervals, stationary_mask
from slam.walk import ImuSamples

RATE = 375.0
G = np.array([0.0, 0.0, 9.81])


def _imu(
    segments: list[tuple[float, str]], bias: tuple[float, float, float] = (0.08, -0.05, 0.03)
) -> ImuSamples:
    """Segments of (duration s, "still" | "walk" | "turn"), with noise like an ICM-20948's
    (gyro 3.5 mrad/s, accel 0.03 m/s² per sample) and a constant gyro turn-on bias."""
    rng = np.random.default_rng(11)
    n = round(sum(d for d, _ in segments) * RATE)
    t = np.arange(n) / RATE
    gyro = rng.normal(0, 0.0035, (n, 3)) + np.array(bias)
    accel = rng.normal(0, 0.03, (n, 3)) + G
    start = 0.0
    for duration, kind in segments:
        m = (t >= start - 1e-9) & (t < start + duration - 1e-9)
        tau = t[m] - start
        if kind == "walk":  # head nods and bounces from the first sample on
            gyro[m, 1] += 0.6 * np.cos(2 * np.pi * 1.7 * tau)
            accel[m, 2] += 2.0 * np.cos(2 * np.pi * 1.9 * tau)
            accel[m, 0] += 0.8 * np.cos(2 * np.pi * 0.9 * tau)
        elif kind == "turn":  # a steady turn about the vertical: no spread at all
            gyro[m, 2] += 0.5
        start += duration
    return ImuSamples(t, gyro, accel)


def test_still_stretches_are_found_with_their_edges() -> None:
    imu = _imu([(3.0, "still"), (3.0, "walk"), (1.5, "still"), (0.5, "walk"), (0.3, "still"), (1.7, "walk")])
    periods = stationary_intervals(imu)
    assert len(periods) == 2  # the 0.3 s pause is shorter than stationary_min_s = 0.5 s
    (a0, b0), (a1, b1) = periods
    edge = 2.5 / RATE  # within two or three samples
    assert a0 == 0.0 and abs(b0 - 3.0) < edge
    assert abs(a1 - 6.0) < edge and abs(b1 - 7.5) < edge
    mask = stationary_mask(imu)
    assert mask.dtype == bool and mask.shape == imu.t.shape
    assert mask.sum() == pytest.approx(4.5 * RATE, abs=6)


def test_shorter_minimum_finds_the_short_pause() -> None:
    imu = _imu([(3.0, "still"), (3.0, "walk"), (1.5, "still"), (0.5, "walk"), (0.3, "still"), (1.7, "walk")])
    periods = stationary_intervals(imu, min_duration_s=0.2)
    assert len(periods) == 3
    assert abs(periods[2][0] - 8.0) < 2.5 / RATE and abs(periods[2][1] - 8.3) < 2.5 / RATE


@pytest.mark.parametrize("bias", [(0.0, 0.0, 0.0), (0.087, -0.087, 0.087), (-0.15, 0.0, 0.1)])
def test_a_gyro_bias_does_not_hide_a_still_start(bias: tuple[float, float, float]) -> None:
    periods = stationary_intervals(_imu([(2.0, "still"), (2.0, "walk")], bias=bias))
    assert len(periods) == 1 and periods[0][0] == 0.0 and abs(periods[0][1] - 2.0) < 2.5 / RATE


def test_a_steady_turn_is_not_standing_still() -> None:
    imu = _imu([(1.0, "still"), (2.0, "turn"), (1.0, "still")], bias=(0.0, 0.0, 0.0))
    periods = stationary_intervals(imu)
    assert len(periods) == 2
    assert abs(periods[0][1] - 1.0) < 0.01 and abs(periods[1][0] - 3.0) < 0.01


def test_too_short_a_recording_has_no_still_stretch() -> None:
    imu = _imu([(0.3, "still")])
    assert not stationary_mask(imu).any() and stationary_intervals(imu) == []


def test_a_still_stretch_does_not_span_a_gap() -> None:
    imu = _imu([(4.0, "still")])
    keep = (imu.t < 1.5) | (imu.t >= 2.5)  # one second of data lost
    cut = ImuSamples(imu.t[keep], imu.gyro[keep], imu.accel[keep])
    (a0, b0), (a1, b1) = stationary_intervals(cut)
    assert a0 == 0.0 and b0 < 1.5 and a1 >= 2.5 and b1 == cut.t[-1]
