"""drivers.clock.FrameClock: bursts of samples stamped on the host clock keep their order."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from drivers.clock import FrameClock

PERIOD_NS = 10_000_000  # a TFmini Plus at 100 Hz


def test_a_burst_after_a_restart_starts_after_the_previous_one() -> None:
    """Frames lost unseen restarted the stamps from a late anchor; the next read, on
    time, holds 3 frames and dates the newest 25 ms before the continuation (a restart
    again): its oldest frame was stamped 5 ms before the previous newest, and a bag's
    readers, which sort by stamp, swapped them (tests/test_record.py's noisy line, 2-4
    runs in 10 under two busy loops)."""
    clock = FrameClock(PERIOD_NS)
    clock.stamps(1_000_000_000, 1)
    clock.stamps(1_110_000_000, 1)  # late once: continued
    assert clock.stamps(1_120_000_000, 1) == [1_120_000_000]  # late again: restarted
    got = clock.stamps(1_125_000_000, 3)
    assert got == [1_125_000_000, 1_130_000_000, 1_135_000_000]  # the newest where it was


def test_a_read_dated_late_once_keeps_the_sensors_clock() -> None:
    """A reader thread held from the interpreter after its read returned (the
    estimator's work, a loaded machine) dates the read 30-170 ms late: one such anchor
    restarted the stamps and mis-dated its burst by all of it. Frames lost unseen leave
    every later anchor late: the burst after them is mis-dated, the next one restarts."""
    truth = [1_000_000_000 + i * PERIOD_NS for i in range(40)]
    clock = FrameClock(PERIOD_NS)
    got = [clock.stamps(t + (100_000_000 if i == 20 else 0), 1)[0] for i, t in enumerate(truth)]
    assert np.abs(np.subtract(got, truth)).max() == 0
    clock, lost = FrameClock(PERIOD_NS), truth[:20] + truth[25:]
    got = [clock.stamps(t, 1)[0] for t in lost]
    err = np.abs(np.subtract(got, lost))
    assert err[20] == 5 * PERIOD_NS and err[21:].max() == 0 and err[:20].max() == 0


def test_the_first_bursts_after_a_restart_do_not_step_back() -> None:
    """The first anchors pull the stamps half-way toward them: 24 ms early, that was
    2 ms before the previous newest."""
    clock = FrameClock(PERIOD_NS)
    clock.stamps(1_000_000_000, 1)
    (stamp,) = clock.stamps(1_010_000_000 - 24_000_000, 1)
    assert stamp == 1_005_000_000


@given(
    st.lists(
        st.tuples(st.integers(1, 12), st.integers(0, 2), st.integers(-60, 60), st.booleans()),
        min_size=2,
        max_size=60,
    )
)
def test_stamps_rise_by_half_a_period_at_least_whatever_the_reads(
    reads: list[tuple[int, int, int, bool]],
) -> None:
    """Bursts of 1-12 samples (0-2 more lost), read up to 60 ms early or late, trusted
    or not: every stamp at least half a period after the one before."""
    clock = FrameClock(PERIOD_NS)
    t, stamps = 1_000_000_000, []
    for n, missed, jitter_ms, trust in reads:
        t += (n + missed) * PERIOD_NS
        stamps += clock.stamps(t + jitter_ms * 1_000_000, n, missed, trust)
    assert np.diff(stamps).min() >= PERIOD_NS // 2
