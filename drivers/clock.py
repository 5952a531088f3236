"""Sample stamping on the host's monotonic clock, with the transport's latency removed.

``time.monotonic_ns`` cannot go backwards and NTP does not step it (PEP 418), so every
sample is stamped on it; the recorder maps it to wall time once, at the start, with a
constant offset, so stamps stay monotonic in the bag.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

# A clock is any function returning nanoseconds; tests pass a scripted one.
Clock = Callable[[], int]

monotonic_ns: Clock = time.monotonic_ns

UART_BITS_PER_BYTE = 10  # 8N1: start + 8 data + stop


def uart_byte_ns(baud: int) -> float:
    """Time one byte takes on the wire (a 9-byte frame at 115200 is 0.78 ms)."""
    return UART_BITS_PER_BYTE * 1e9 / baud


class FrameClock:
    """Stamps for samples that arrive in bursts from a sensor with a steady output rate
    (a FIFO read, a serial buffer read after a wait).

    A burst's newest sample is dated by an ``anchor`` the caller derives from its read
    time; sample i of N is ``newest - (N-1-i) * period`` (SENSORS.md section 4). Read
    times jitter by a period or more, so while bursts follow each other the newest is
    the previous burst's newest plus N (+ ``missed``) periods, pulled only ``GAIN`` of the
    way toward the anchor (the mean of the anchors over the first bursts): the sensor's
    own clock, tracked without the host's jitter.
    An anchor further off than the host's read jitter can explain (``SLACK_NS``, or 1.5
    periods if longer: samples lost unseen, a restart) starts again from it; one that is
    late only once does not: a thread held from the interpreter after its read returned
    (the estimator's work, a loaded machine) takes the read time 30-170 ms late, and a
    restart from it mis-dated that burst and, through the averaging after a restart, the
    next 0.5 s by 5-60 ms (the emulated-device test's map 0.65 -> 1.3-4.4 cm under load).
    Lost samples leave every later anchor late, so the next burst confirms them.
    Either way the newest comes at least N half periods after the previous burst's, and
    a sample that would come less than half a period after the one before it is moved
    to that: stamps keep the order the samples came in (a bag's readers sort by stamp),
    and only those that would break it move."""

    GAIN = 0.1
    SLACK_NS = 25_000_000

    def __init__(self, period_ns: float) -> None:
        self.period_ns = period_ns
        self.restart()

    def restart(self) -> None:
        """The next burst follows none (a FIFO reset, input discarded): dated by its anchor."""
        self.last_ns: int | None = None
        self._bursts = 0  # since the last (re)start: the first anchors are averaged
        self._late = False  # the last burst's anchor was late beyond the slack

    def stamps(self, anchor_ns: float, n: int, missed: int = 0, trust: bool = True) -> list[int]:
        """``trust=False``: the anchor is unreliable (the read was held up): only continue."""
        period = self.period_ns
        newest = anchor_ns
        last = -math.inf if self.last_ns is None else self.last_ns
        if self.last_ns is not None:
            continued = last + (n + missed) * period
            off = anchor_ns - continued
            fits = abs(off) < max(1.5 * period, self.SLACK_NS)
            held = trust and not fits and off > 0 and not self._late
            if not trust or fits or held:
                trusted = trust and fits
                self._bursts += trusted
                gain = max(self.GAIN, 1.0 / (self._bursts + 1))
                newest = continued + (gain * off if trusted else 0.0)
            else:  # start again from the anchor
                self._bursts = 0
            self._late = held
            newest = max(newest, last + n * period / 2)
        out = [round(max(newest - (n - 1 - i) * period, last + (i + 1) * period / 2)) for i in range(n)]
        self.last_ns = out[-1]
        return out
