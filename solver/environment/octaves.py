"""1/n-octave frequency grids (SRS natural frequencies) and bands (band rms, band comparisons).

Bands are base-two (IEC 61260-1 with G = 2, reference 1000 Hz): a band's centre is
f_c = 1000·2^(x/n) for odd n and 1000·2^((2x+1)/(2n)) for even n, its edges f_c·2^(∓1/(2n)), so
that consecutive bands share an edge and n bands make one octave.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

REFERENCE_HZ = 1000.0
# A frequency computed as f_lo·2^(k/n) lands a few ulps off an end the caller meant exactly.
_SLACK = 1e-9


class Band(NamedTuple):
    """A frequency band [lo, hi] in Hz; unpacks as the pair (lo, hi)."""

    lo: float
    hi: float

    @property
    def centre(self) -> float:
        """The geometric centre √(lo·hi)."""
        return math.sqrt(self.lo * self.hi)


def octave_frequencies(f_lo: float, f_hi: float, n: int = 12) -> np.ndarray:
    """f_k = f_lo·2^(k/n), k = 0, 1, …, for every f_k ≤ f_hi: the usual SRS grid (n = 12 or 6)."""
    _check_range(f_lo, f_hi, n)
    count = math.floor(n * math.log2(f_hi / f_lo) + _SLACK) + 1
    return f_lo * 2.0 ** (np.arange(count) / n)


def octave_bands(f_lo: float, f_hi: float, n: int = 3) -> list[Band]:
    """The base-two 1/n-octave bands whose centre f_c lies in [f_lo, f_hi]."""
    _check_range(f_lo, f_hi, n)
    offset = 0.0 if n % 2 else 0.5  # even n: centres between the odd-n ones (IEC 61260-1)
    x_lo = math.ceil(n * math.log2(f_lo / REFERENCE_HZ) - offset - _SLACK)
    x_hi = math.floor(n * math.log2(f_hi / REFERENCE_HZ) - offset + _SLACK)
    half = 2.0 ** (1.0 / (2 * n))
    centres = [REFERENCE_HZ * 2.0 ** ((x + offset) / n) for x in range(x_lo, x_hi + 1)]
    return [Band(c / half, c * half) for c in centres]


def _check_range(f_lo: float, f_hi: float, n: int) -> None:
    if not (0 < f_lo <= f_hi < math.inf):
        raise ValueError(f"need 0 < f_lo ≤ f_hi < ∞, got f_lo = {f_lo!r}, f_hi = {f_hi!r}")
    if int(n) != n or n < 1:
        raise ValueError(f"1/n octave: n must be a positive integer, got {n!r}")
