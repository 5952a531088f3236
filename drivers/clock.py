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
    t_read_ns: int, frame_ends: NDArray[np.int64], n_read: int, baud: int, frame_len: int
) -> NDArray[np.int64]:
    """Stamps of frames that ended at byte offsets ``frame_ends`` (exclusive) in a chunk of
    ``n_read`` bytes that had fully arrived at ``t_read_ns``; each frame is dated to its
    first byte on the wire, i.e. just after the sensor emitted it.

    Bytes after a frame's end took ``(n_read - end) * byte_time`` to arrive, and the frame
    itself took ``frame_len * byte_time``; USB adapters add their latency timer on top,
    which cannot be known here (set it to 1 ms: see SENSORS.md section 4)."""
    byte_ns = uart_byte_ns(baud)
    return t_read_ns - np.round((n_read - frame_ends + frame_len) * byte_ns).astype(np.int64)
