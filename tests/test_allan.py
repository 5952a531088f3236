"""The Allan deviation reads the density of white noise and the walk of a random walk."""

import numpy as np
import pytest

from slam.allan import (
    allan_deviation,
    drift_random_walk,
    log_taus,
    random_walk_bound,
    still_segments,
    white_noise_density,
)


def test_white_noise_and_a_rate_random_walk_are_read_back():
    rng = np.random.default_rng(4)
    rate, n_density, k_walk = 200.0, 2.0e-3, 4.0e-4
    dt = 1.0 / rate
    n = int(3000 * rate)
    x = rng.normal(0.0, n_density / np.sqrt(dt), (n, 2)) + np.cumsum(
        rng.normal(0.0, k_walk * np.sqrt(dt), (n, 2)), axis=0
    )
    taus = log_taus(dt, n * dt)
    adev = allan_deviation([x], dt, taus)
    np.testing.assert_allclose(white_noise_density(taus, adev), n_density, rtol=0.05)
    long = (taus > 300) & (taus < 900)
    np.testing.assert_allclose(
        np.median(adev[long] / np.sqrt(taus[long] / 3)[:, None], axis=0), k_walk, rtol=0.3
    )
    bound = random_walk_bound(taus, adev)
    # a bound up to the scatter of the longest taus' few independent averages
    assert np.all(bound >= 0.5 * k_walk) and np.all(bound < 2.0 * k_walk)


def test_pooling_segments_equals_one_long_segment_of_white_noise():
    rng = np.random.default_rng(5)
    x = rng.normal(0.0, 1.0, (40000, 1))
    taus = np.array([0.01, 0.1, 1.0])
    whole = allan_deviation([x], 0.001, taus)
    parts = allan_deviation([x[:20000], x[20000:]], 0.001, taus)
    np.testing.assert_allclose(parts, whole, rtol=0.03)
    assert np.isnan(allan_deviation([x[:100]], 0.001, taus)[-1]).all()  # too short for 1 s


def test_the_drift_between_still_stretches_gives_the_walk():
    t = np.arange(0.0, 200.0, 0.01)
    x = np.where(t[:, None] < 100.0, 0.0, 0.03) * np.ones((1, 3))  # a 0.03 step between stretches
    intervals = [(0.0, 20.0), (180.0, 200.0)]
    assert drift_random_walk(t, x, intervals) == pytest.approx(0.03 / np.sqrt(180.0))
    assert [len(s) for s in still_segments(t, x, intervals)] == [
        1951,
        1951,
    ]  # 0.25 s off each end, ends included
    assert np.isnan(drift_random_walk(t, x, intervals[:1]))
