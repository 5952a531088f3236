"""Latencies summarised as they come, in memory that does not grow with the session (one
a sample at IMU rate is 1.5-2 kB per second of walk kept as a list): exact count, mean
and max, the percentiles from a histogram on log-spaced bins 2.3 % wide."""

from __future__ import annotations

import math

import numpy as np

LOWEST_S = 1e-6  # at or below: the first bin (reported as 0)
DECADES = 9
BINS_PER_DECADE = 100


class LatencySummary:
    def __init__(self) -> None:
        self.counts = np.zeros(DECADES * BINS_PER_DECADE + 2, dtype=np.int64)
        self.n = 0
        self.total = 0.0
        self.max = -math.inf

    def add(self, value: float) -> None:
        self.n += 1
        self.total += value
        self.max = max(self.max, value)
        if value <= LOWEST_S:
            i = 0
        else:
            i = min(int(math.log10(value / LOWEST_S) * BINS_PER_DECADE) + 1, len(self.counts) - 1)
        self.counts[i] += 1

    def percentile(self, q: float) -> float:
        i = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.n))
        if i == 0:
            return 0.0
        return min(LOWEST_S * 10 ** ((i - 0.5) / BINS_PER_DECADE), self.max)

    def stats(self) -> dict[str, float]:
        """As slam.online.session reports its other times: mean, p50, p95, max."""
        if not self.n:
            return {"mean": float("nan"), "p50": float("nan"), "p95": float("nan"), "max": float("nan")}
        return {
            "mean": self.total / self.n,
            "p50": self.percentile(50),
            "p95": self.percentile(95),
            "max": self.max,
        }
