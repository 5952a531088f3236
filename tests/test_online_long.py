"""A long live session holds a bounded state: what the smoother, the estimator and the
session keep does not grow with the length of the walk (the map goes to disk)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from synthetic_walks import ROOM, sweep_walk

from slam.config import load_config
from slam.online.latency import LatencySummary
from slam.online.session import LiveSession, Status
from slam.online.sources import ReplaySource
from slam.online.spool import RowSpool


def held(session: LiveSession) -> dict[str, int]:
    """Counts of everything the live loop keeps between samples."""
    est = session.estimator
    smoother = est._smoother
    assert smoother is not None
    return {
        "factor slots": smoother.getFactors().size(),
        "variables": smoother.getLinearizationPoint().size(),
        "timestamps": len(smoother.timestamps()),
        "landmarks": sum(tr.active for tr in est.planes.tracks),
        "plane tracks": len(est.planes.tracks),
        "keyframes pending": len(est._pending) + len(est._intervals),
        "lidar queued": len(est._lidar),
        "imu queued": len(est._imu),
        "predictor samples": len(session.predictor._recent),
        "step watch samples": len(session.watch._imu) + len(session.watch._lidar) + len(session.watch._poses),
        "reorder held": len(session.reorder),
    }


@pytest.mark.slow
def test_state_stays_bounded_over_a_long_sweep() -> None:
    duration, early = 100.0, (20.0, 40.0)
    walk, _ = sweep_walk(duration=duration, gyro_noise=0.002, range_noise=0.01)
    session = LiveSession(ReplaySource(walk, None), load_config())
    samples: list[tuple[float, dict[str, int]]] = []

    def status(st: Status) -> None:
        if session.estimator._smoother is not None:  # not during start-up or a reset
            samples.append((st.t, held(session)))

    session.status, session.status_every_s = status, 0.05
    session.run()
    first = [c for t, c in samples if early[0] <= t < early[1]]
    last = [c for t, c in samples if t >= duration - 30.0]
    assert len(first) > 20 and len(last) > 20
    grown = {}
    for name in first[0]:
        early_max, late_max = max(c[name] for c in first), max(c[name] for c in last)
        print(
            f"{name:20s} max {early_max:6d} from {early[0]:.0f} to {early[1]:.0f} s, {late_max:6d} at the end"
        )
        if late_max > 1.2 * early_max + 10:
            grown[name] = (early_max, late_max)
    assert not grown
    assert session.map.n_points > 0.8 * len(walk.lidar)  # spooled to disk as it was made
    result = session.result()  # and read back whole
    assert len(result.points) > 0.8 * len(walk.lidar)
    assert result.trajectory.t[-1] > duration - 1.0
    assert np.median(ROOM.distance(result.points)) < 0.02


def test_latency_summary_matches_the_samples_in_fixed_memory() -> None:
    values = np.random.default_rng(0).lognormal(-5.0, 1.0, 20000)  # ~7 ms, a tail to 0.35 s
    summary = LatencySummary()
    size = summary.counts.nbytes
    for v in values:
        summary.add(float(v))
    stats = summary.stats()
    assert summary.counts.nbytes == size
    assert stats["mean"] == pytest.approx(values.mean(), rel=1e-9)
    assert stats["max"] == values.max()
    for q in (50, 95):
        assert stats[f"p{q}"] == pytest.approx(np.percentile(values, q), rel=0.025)


def test_row_spool_reads_back_every_row_and_goes_on_after_a_read(tmp_path: Path) -> None:
    spool = RowSpool(3, tmp_path)
    spool.add_row(1.0, float("inf"), -2.5)
    spool.add(np.arange(6.0).reshape(2, 3))
    first = spool.read()
    spool.add_row(7.0, 8.0, 9.0)
    assert np.array_equal(first, [[1.0, np.inf, -2.5], [0, 1, 2], [3, 4, 5]])
    assert np.array_equal(spool.read()[-1], [7.0, 8.0, 9.0]) and spool.rows == 4
    assert not any(tmp_path.iterdir())  # unlinked: nothing left behind
