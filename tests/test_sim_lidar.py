"""The simulated lidar: noise, quantisation, dropouts and outliers as the profile says."""

import numpy as np
import pytest

from slam.config import load_config
from slam.floorplan import Hit
from slam.sim.lidar import read_lidar
from slam.sim.run import simulate
from slam.sim.scenario import load_scenario
from slam.walk import RangeStatus


def test_noise_grows_with_range_and_is_quantised():
    lp = load_config().lidar_profile
    rng = np.random.default_rng(0)
    for r_true in (1.0, 20.0):
        out = read_lidar(np.full(200_000, r_true), np.zeros(200_000), lp, rng)
        ok = (out.status == RangeStatus.OK) & ~out.outlier
        err = out.range[ok] - r_true
        sigma = np.hypot(lp.sigma + lp.sigma_per_m * r_true, lp.resolution / np.sqrt(12))
        assert np.std(err) == pytest.approx(sigma, rel=0.03)
        assert abs(np.mean(err)) < 3 * sigma / np.sqrt(ok.sum())
        np.testing.assert_allclose(
            out.range[ok] / lp.resolution, np.round(out.range[ok] / lp.resolution), atol=1e-6
        )
        assert np.mean(out.status == RangeStatus.NO_RETURN) == pytest.approx(lp.dropout_rate, rel=0.15)
        assert out.outlier.mean() == pytest.approx(lp.outlier_rate, rel=0.2)


def test_geometry_limits_hold_even_when_ideal():
    lp = load_config().lidar_profile
    true = np.array([0.02, 1.0, 1.0, 39.0, 41.0, np.inf])
    incidence = np.array([0.0, 10.0, 85.0, 0.0, 0.0, 0.0])
    out = read_lidar(true, incidence, lp, np.random.default_rng(0), ideal=True)
    assert out.status.tolist() == [
        RangeStatus.TOO_CLOSE,
        RangeStatus.OK,
        RangeStatus.NO_RETURN,  # grazing: beyond max_incidence_deg
        RangeStatus.OK,
        RangeStatus.NO_RETURN,
        RangeStatus.NO_RETURN,
    ]
    assert out.range[1] == 1.0 and out.range[3] == 39.0 and not out.outlier.any()


def test_ideal_ranges_are_the_true_ranges():
    r = simulate(load_scenario("demo"), ideal=True)
    truth = r.lidar_truth
    ok = r.walk.lidar.ok
    np.testing.assert_array_equal(r.walk.lidar.range[ok], truth["true_range"][ok])
    np.testing.assert_array_equal(r.walk.lidar.t, truth["t"])  # no clock offset


def test_clutter_outliers_and_clock_offset_are_recorded():
    scenario = load_scenario("sweep_office_clutter")
    scenario = scenario.model_copy(
        update={"lidar": scenario.lidar.model_copy(update={"clock_offset_s": 0.004})}
    )
    r = simulate(scenario)
    info, truth = r.info, r.lidar_truth
    assert 0.03 < info["lidar_clutter_fraction"] < 0.08
    assert np.array_equal(np.flatnonzero(truth["kind"] == Hit.OBJECT), info["lidar_clutter_indices"])
    assert info["lidar_outlier_fraction"] == pytest.approx(0.01, rel=0.2)
    np.testing.assert_allclose(r.walk.lidar.t - truth["t"], 0.004)
    # outliers are where the measured range is far from the truth; the rest are close
    ok = r.walk.lidar.ok & np.isfinite(truth["true_range"])
    err = np.abs(r.walk.lidar.range - truth["true_range"])
    assert np.median(err[ok & truth["outlier"]]) > 1.0
    assert np.percentile(err[ok & ~truth["outlier"]], 99) < 0.1
