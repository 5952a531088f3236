"""The reorder buffer, and the online estimator fed samples out of order and late."""

from __future__ import annotations

import numpy as np
from synthetic_walks import ROOM, sweep_walk

from slam.config import load_config
from slam.online.reorder import ReorderBuffer, in_order
from slam.online.session import LiveSession
from slam.online.sources import IMU, LIDAR, ReplaySource, Sample


def _samples(times: list[float]) -> list[Sample]:
    return [Sample(t, IMU, (0.0,) * 6) for t in times]


def test_shuffled_within_the_delay_come_out_sorted_and_late_ones_are_counted() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 2.0, 0.0025)
    arrival = t + rng.uniform(0.0, 0.015, len(t))  # transport jitter below the 20 ms delay
    stream = [Sample(float(x), IMU, (0.0,) * 6) for x in t[np.argsort(arrival)]]
    stream.insert(600, Sample(0.3, LIDAR, (1.0, 0.0)))  # 1.2 s late: dropped
    stream.insert(651, stream[650])  # a duplicate, straight after the original
    buf = ReorderBuffer(0.02)
    out = [s.t for s in in_order(stream, buf)]
    assert out == sorted(out)
    assert len(out) == len(t)
    assert buf.stats.dropped_late == 1
    assert buf.stats.dropped_duplicate == 1
    assert buf.stats.reordered > 100
    assert len(buf) == 0


def test_release_waits_for_the_delay() -> None:
    buf = ReorderBuffer(0.05)
    assert list(buf.push(_samples([1.0])[0])) == []
    assert list(buf.push(_samples([1.04])[0])) == []
    assert [s.t for s in buf.push(_samples([1.06])[0])] == [1.0]


class _Jittered:
    """A walk's samples as a device would deliver them: lidar frames up to 15 ms late
    (serial transport), and every 500th sample 0.4 s late (a stalled reader)."""

    reorder_delay_s = 0.02

    def __init__(self, source: ReplaySource) -> None:
        self.source = source
        self.calibration = source.calibration
        self.t0_ns = source.t0_ns
        self.name = "jittered"

    def clock(self) -> float:
        return self.source.clock()

    def __iter__(self):  # type: ignore[no-untyped-def]
        samples = list(self.source)
        rng = np.random.default_rng(1)
        delay = np.where([s.kind == LIDAR for s in samples], rng.uniform(0, 0.015, len(samples)), 0.0)
        delay[::500] = 0.4
        order = np.argsort([s.t for s in samples] + delay, kind="stable")
        self.late = int(np.count_nonzero(delay == 0.4))
        return iter([samples[i] for i in order])


def test_estimator_out_of_order_matches_in_order() -> None:
    walk, truth = sweep_walk(duration=10.0, gyro_bias=(0.0, 0.0, 0.00087), gyro_noise=0.002, range_noise=0.01)
    config = load_config()
    ordered = LiveSession(ReplaySource(walk, None), config)
    ordered.run()
    jittered_source = _Jittered(ReplaySource(walk, None))
    jittered = LiveSession(jittered_source, config)  # type: ignore[arg-type]
    jittered.run()
    stats = jittered.reorder.stats
    assert stats.reordered > 1000
    assert stats.dropped_late == jittered_source.late  # every stalled sample, and nothing else
    a, b = ordered.result(), jittered.result()
    assert abs(len(b.trajectory) - len(a.trajectory)) <= 1
    errors = [
        np.linalg.norm(r.trajectory.position - truth.at(r.trajectory.t)[1], axis=1).mean() for r in (a, b)
    ]
    assert errors[1] < max(1.5 * errors[0], 0.02)
    # the dropped samples change the map a little, not its quality
    assert ROOM.distance(b.points).mean() < max(1.3 * ROOM.distance(a.points).mean(), 0.02)
