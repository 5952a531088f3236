"""Samples put back in time order within a bounded delay.

A sample is held until every sample up to ``delay_s`` after it has had the chance to
arrive (judged by the newest sample time seen), then released in time order. One that
arrives after a later sample has already been released is too late to place: it is
dropped and counted. The buffer holds at most ``delay_s`` worth of samples, and each
one costs a heap push and pop.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from slam.online.sources import Sample


@dataclass
class ReorderStats:
    received: int = 0
    reordered: int = 0  # arrived before a sample older than itself
    dropped_late: int = 0
    dropped_duplicate: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class ReorderBuffer:
    delay_s: float = 0.05
    stats: ReorderStats = field(default_factory=ReorderStats)
    _heap: list[tuple[float, int, int, Sample]] = field(default_factory=list)
    _seq: int = 0
    _newest: float = float("-inf")
    _released: float = float("-inf")
    _last_key: tuple[float, int] = (float("-inf"), -1)

    def push(self, sample: Sample) -> Iterator[Sample]:
        """Take one sample; yield every sample that is now due, in time order."""
        stats = self.stats
        stats.received += 1
        t = sample.t
        if t < self._released:
            stats.dropped_late += 1
            return
        if t < self._newest:
            stats.reordered += 1
        else:
            self._newest = t
        self._seq += 1
        heapq.heappush(self._heap, (t, sample.kind, self._seq, sample))
        horizon = self._newest - self.delay_s
        heap = self._heap
        while heap and heap[0][0] <= horizon:
            yield from self._release(heapq.heappop(heap))

    def flush(self) -> Iterator[Sample]:
        """Everything still held, in time order (at the end of a stream)."""
        while self._heap:
            yield from self._release(heapq.heappop(self._heap))

    def _release(self, item: tuple[float, int, int, Sample]) -> Iterator[Sample]:
        t, kind, _, sample = item
        if (t, kind) == self._last_key:
            self.stats.dropped_duplicate += 1
            return
        self._last_key = (t, kind)
        self._released = t
        yield sample

    def __len__(self) -> int:
        return len(self._heap)


def in_order(samples: Iterable[Sample], buffer: ReorderBuffer) -> Iterator[Sample]:
    """The samples of a stream through ``buffer``, flushed at its end."""
    for sample in samples:
        yield from buffer.push(sample)
    yield from buffer.flush()
