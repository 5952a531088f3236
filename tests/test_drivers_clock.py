"""drivers.clock.FrameClock: bursts of samples stamped on the host clock keep their order."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from drivers.clock import FrameClock

PERIOD_NS = 10_000_000  # a TFmini Plus at 100 Hz


def test_a_burst_after_a_restart_starts_after_the_previous_one() -> None:
    """A read held up 110 ms restarted the stamps from its late anchor; the next read,
    on time, holds 3 frames and dates the newest 25 ms before the continuation (a
    restart again): its oldest frame was stamped 5 ms before the previous newest, and
    a bag's readers, which sort by stamp, swapped them (tests/test_record.py's noisy
    line, 2-4 runs in 10 under two busy loops)."""
    clock = FrameClock(PERIOD_NS)
    clock.stamps(1_000_000_000, 1)
    assert clock.stamps(1_110_000_000, 1) == [1_110_000_000]
    got = clock.stamps(1_115_000_000, 3)
    assert got == [1_115_000_000, 1_120_000_000, 1_125_000_000]  # the newest where it was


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
