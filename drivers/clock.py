"""Sample stamping on the host's monotonic clock, with the transport's latency removed.

``time.monotonic_ns`` cannot go backwards and NTP does not step it (PEP 418), so every
sample is stamped on it; the recorder maps it to wall time once, at the start, with a
constant offset, so stamps stay monotonic in the bag.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

# A clock is any function returning nanoseconds; tests pass a scripted one.
Clock = Callable[[], int]

monotonic_ns: Clock = time.monotonic_ns

UART_BITS_PER_BYTE = 10  # 8N1: start + 8 data + stop


def uart_byte_ns(baud: int) -> float:
    """Time one byte takes on the wire (a 9-byte frame at 115200 is 0.78 ms)."""
    return UART_BITS_PER_BYTE * 1e9 / baud


def serial_frame_stamps(
    t_read_ns: int, frame_ends: NDArray[np.int64], n_read: int, baud: int, frame_len: int, period_ns: int
) -> NDArray[np.int64]:
    """Stamps of frames that ended at byte offsets ``frame_ends`` (exclusive) in a chunk of
    ``n_read`` bytes that had fully arrived at ``t_read_ns``.

    The newest frame is dated to its first byte on the wire: the bytes after it took
    ``(n_read - end) * byte_time`` to arrive and the frame itself ``frame_len * byte_time``.
    Older frames of the chunk waited in a buffer, so their arrival says nothing: like FIFO
    samples they are dated back from the newest by the sensor's frame period,
    ``t_newest - (N-1-i) * period``. USB adapters add their latency timer on top, which
    cannot be known here (set it to 1 ms: SENSORS.md section 4)."""
    byte_ns = uart_byte_ns(baud)
    n = len(frame_ends)
    if not n:
        return np.zeros(0, dtype=np.int64)
    newest = t_read_ns - round((n_read - int(frame_ends[-1]) + frame_len) * byte_ns)
    spacing = max(period_ns, round(frame_len * byte_ns))
    return newest - (n - 1 - np.arange(n, dtype=np.int64)) * spacing
