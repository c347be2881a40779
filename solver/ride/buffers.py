"""Work arrays for the compiled ride loops that no other thread's arrays share a cache line with.

The ensemble runs lane batches in threads of one process. NumPy places small arrays next to each
other, so two threads' per-step scratch (the 8 shared time values, the segment indices, the
observer's rows …) can sit on one cache line, and every step's write by one core then evicts the
line from the other: false sharing (what it cost: docs/ride.md). Each array here is a view into
a buffer with ``PAD_BYTES`` of zeros on both sides (two 64-byte lines: adjacent-line prefetchers
fetch in pairs), starting on a line boundary.
"""

from __future__ import annotations

import math

import numpy as np

PAD_BYTES = 128


def private_zeros(shape, dtype=float) -> np.ndarray:
    """``np.zeros(shape, dtype)`` as a C-contiguous view that shares no cache line with other arrays."""
    dtype = np.dtype(dtype)
    shape = (shape,) if isinstance(shape, int | np.integer) else tuple(shape)
    nbytes = math.prod(shape) * dtype.itemsize
    if nbytes == 0:
        return np.zeros(shape, dtype)  # nothing to share a line with
    raw = np.zeros(nbytes + 3 * PAD_BYTES, dtype=np.uint8)
    start = PAD_BYTES + (-raw.ctypes.data) % PAD_BYTES  # line-aligned, at least PAD_BYTES in
    return raw[start : start + nbytes].view(dtype).reshape(shape)
