"""The online map against the batch smoother's on the same walk.

Issue 6 asks for 1.2x. Measured (this walk, pinned to one core): online 0.67 cm against
0.64 cm (1.05x; 1.2x before the gyro factors, the plumb walls of a level sweep and the
found points' information). The bundled sweeps, seed 3, pinned (tools/compare_online.py):
sweep_u 1.00x, sweep_office 1.11x, sweep_t 1.06x, sweep_office_clutter 1.15x, demo 1.03x,
sweep_willow 1.09x.
"""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_walks import ROOM, sweep_walk

from slam import smoother
from slam.config import load_config
from slam.online.session import LiveSession
from slam.online.sources import ReplaySource


@pytest.mark.slow
def test_online_map_error_near_the_batch_smoothers() -> None:
    walk, _ = sweep_walk(duration=20.0, gyro_bias=(0.0, 0.0, 0.00087), gyro_noise=0.002, range_noise=0.01)
    config = load_config()
    session = LiveSession(ReplaySource(walk, None, sample_clock=True), config)
    session.run()
    online = session.result()
    batch = smoother.run(walk, config)
    online_error = ROOM.distance(online.points).mean()
    batch_error = ROOM.distance(batch.points).mean()
    assert len(online.points) >= 0.95 * len(batch.points)
    assert online_error <= 1.2 * batch_error, (online_error, batch_error)
    assert session.online_report()["recoveries"] == 0
    # in sample time (the processing not counted): the map is final 0.48 s after its
    # rays; the pose comes with its IMU sample, not after the reorder buffer's 0.02 s
    report = session.online_report()
    assert report["map_latency_s"]["p95"] < 0.55
    assert report["pose_latency_s"]["max"] == 0.0


def test_a_level_sweep_finds_its_walls_plumb() -> None:
    """A level head sweep draws each wall as a line at eye height, too thin for a plane
    of an area (and the sweep's own plane holds every beam): enough for a plumb wall."""
    walk, _ = sweep_walk(duration=8.0, pitch_amp=0.0, range_noise=0.01)
    session = LiveSession(ReplaySource(walk, None), load_config())
    session.run()
    walls = [tr for tr in session.estimator.planes.tracks if tr.plumb and tr.active]
    assert len(walls) >= 2
    for tr in walls:
        assert abs(tr.model[2]) < 0.01  # plumb
        assert np.min(np.abs(np.abs(tr.model[:2]) - 1.0)) < 0.01  # along the room's axes
    assert ROOM.distance(session.result().points).mean() < 0.02
