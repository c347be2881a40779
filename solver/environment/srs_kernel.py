"""Compiled core of the SRS: Smallwood's recursion at every natural frequency, keeping only the peaks.

Layout. The sample loop is outside and the natural frequencies are the inner loop: the recursions
of one history at different f_n are independent, so at each sample the inner loop is one
straight-line body over ``LANES`` natural frequencies, which LLVM vectorizes (3 vectors of 4
doubles with AVX2) and keeps in registers across samples. Each recursion is still sequential in
time, but its latency is hidden behind the other lanes' work, where ``lfilter`` waits on it sample
after sample. The frequencies are taken ``LANES`` at a time (a block), each block over the whole
history; the caller pads the coefficients to whole blocks with zeros (a lane with b = a = 0 stays
at ÿ = 0 and is not read back). ``LANES`` is a compile-time constant and every per-lane quantity is
a row of ``LANES`` doubles in one flat work array (``row * LANES + lane``), as in the ride's
kernels, so LLVM sees that the rows do not overlap. 12 lanes was the fastest on the AMD EPYC
(Zen 3, AVX2) this was measured on: 4 and 8 were not vectorized, 16 and more spilled registers
(1.1 ms a history at 60 f_n against 3.2 ms at 16 lanes).

Arithmetic. The operations and their order are ``lfilter``'s (scipy's direct form II transposed,
a₀ = 1): ÿ = z₀ + b₀ẍ, z₀ ← (z₁ + ẍb₁) − ÿa₁, z₁ ← ẍb₂ − ÿa₂, with no fast-math and no contraction
to fused multiply-adds, so every response value is the one ``lfilter`` computes where scipy is
built without FMA contraction (as its x86-64 wheels are). Nothing is materialized but the peaks:
each ÿ is compared with the running max and min. The residual tail is the same recursion with
ẍ = 0, without appending zeros to the input.

Caching and threads. ``cache=True``: the first call compiles (about a second) and writes the
machine code beside this file in ``__pycache__``; later processes load it. numba keys that cache
by this file's modification time and size, which is sound here because the kernel calls nothing
from another file (``solver/jit_cache.py`` exists for the ride's kernels, which inline helpers
from other modules). ``nogil=True``: threads run blocks of histories side by side (``srs.py``).
``_nrt=False``: nothing here allocates; the caller passes the work array.
"""

from __future__ import annotations

import math

from numba import njit

LANES = 12  # natural frequencies a block
# rows of the work array (WORK_ROWS · LANES): the coefficients, the state, the running peaks
W_B0, W_B1, W_B2, W_A1, W_A2, W_Z0, W_Z1, W_HI, W_LO = range(9)
WORK_ROWS = 9

_jit = njit(cache=True, nogil=True, _nrt=False)


@_jit
def srs_peaks(stack, tail, coef, work, positive, negative, first, last):
    """max ÿ and −min ÿ of histories ``first`` … ``last − 1`` of ``stack`` (h, n), the input followed
    by ``tail`` zeros, into those rows of ``positive`` and ``negative`` (h, m).

    ``coef`` (5, m′), m′ ≥ m a whole number of blocks: b₀, b₁, b₂, a₁, a₂ per natural frequency
    (zeros past m); ``work`` (WORK_ROWS · LANES,): scratch of this call's own.
    """
    n = stack.shape[1]
    m = positive.shape[1]
    L = LANES
    for h in range(first, last):
        for block in range(0, coef.shape[1], L):
            for k in range(L):
                work[W_B0 * L + k] = coef[0, block + k]
                work[W_B1 * L + k] = coef[1, block + k]
                work[W_B2 * L + k] = coef[2, block + k]
                work[W_A1 * L + k] = coef[3, block + k]
                work[W_A2 * L + k] = coef[4, block + k]
                work[W_Z0 * L + k] = 0.0
                work[W_Z1 * L + k] = 0.0
                work[W_HI * L + k] = -math.inf
                work[W_LO * L + k] = math.inf
            for i in range(n + tail):
                x = stack[h, i] if i < n else 0.0
                for k in range(L):
                    y = work[W_Z0 * L + k] + work[W_B0 * L + k] * x
                    work[W_Z0 * L + k] = work[W_Z1 * L + k] + x * work[W_B1 * L + k] - y * work[W_A1 * L + k]
                    work[W_Z1 * L + k] = x * work[W_B2 * L + k] - y * work[W_A2 * L + k]
                    hi = work[W_HI * L + k]
                    lo = work[W_LO * L + k]
                    work[W_HI * L + k] = y if y > hi else hi
                    work[W_LO * L + k] = y if y < lo else lo
            for k in range(min(L, m - block)):
                positive[h, block + k] = work[W_HI * L + k]
                negative[h, block + k] = -work[W_LO * L + k]
