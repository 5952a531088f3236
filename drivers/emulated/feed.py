"""Simulated samples served at their times on a clock: what a fed emulator reports now."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers.clock import Clock, monotonic_ns


class Timeline:
    """Sample times (s, relative to the walk's origin) laid onto a clock, the origin at
    ``start_ns``; ``index()`` is the
    newest sample already taken (-1 before the first)."""

    def __init__(self, t_s: NDArray[np.float64], start_ns: int, clock: Clock = monotonic_ns) -> None:
        t = np.asarray(t_s, dtype=np.float64)
        self.t_ns = start_ns + np.round(t * 1e9).astype(np.int64)
        self.clock = clock

    def __len__(self) -> int:
        return len(self.t_ns)

    def index(self, now_ns: int | None = None) -> int:
        now = self.clock() if now_ns is None else now_ns
        return int(np.searchsorted(self.t_ns, now, side="right")) - 1

    def finished(self, now_ns: int | None = None) -> bool:
        now = self.clock() if now_ns is None else now_ns
        return not len(self.t_ns) or now > self.t_ns[-1]
