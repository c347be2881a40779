"""The Monte Carlo profile (thesis §IV, Table 1): inverse-transform sampling of the histogram.

Each station's height is an independent draw from Table 1's distribution times V_max: the value
VAL_j with probability PMF_j = FREQ_j / 430 — exactly, not the thesis's two-decimal PMF column.
The inverse transform is done on the integer scale: U' is uniform on {0, 1, …, 429} (U = U'/430)
and the drawn interval is the first j with U' < Σ_{i≤j} FREQ_i, so P(j) = FREQ_j / 430 with no
rounding at all.

Draw of U'. From the realization's PCG64 stream, each 64-bit output gives four 16-bit chunks,
least significant first; a chunk x gives m = 430·x, is rejected when (m mod 2¹⁶) < 2¹⁶ mod 430
(= 176; probability 0.27 %) and otherwise yields U' = ⌊m / 2¹⁶⌋ — Lemire's unbiased bounded
integer, the same numbers as ``Generator.integers(0, 430, size=(tracks, stations),
dtype=np.uint16)`` (checked by the tests). Stations are filled track by track.

Correlation (docs/design.md §6):

* ``slipper`` — the thesis: one independent profile per slipper, tracks (F1, F2, A1, A2);
* ``rail`` — one profile per rail, tracks (right, left): the aft slipper meets at X̄ exactly what
  the forward slipper met ℓ earlier, as on a physical rail.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.rail.parallel import run_slices
from solver.rail.streams import next64
from solver.rail.table1 import Histogram

TRACKS = {"slipper": ("F1", "F2", "A1", "A2"), "rail": ("right", "left")}


def lookup_table(hist: Histogram, vmax: float) -> np.ndarray:
    """Height for each U' = 0 … total−1: VAL_j·V_max for the interval j that U' falls in."""
    return vmax * np.repeat(hist.val, hist.freq)


@numba.njit(cache=True, nogil=True)
def _fill(states, lut, out):
    n_real, n_tracks, n_st = out.shape
    total = np.uint64(lut.shape[0])
    threshold = np.uint64(65536 % lut.shape[0])
    mask16 = np.uint64(0xFFFF)
    for r in range(n_real):
        st = states[r].copy()
        word = np.uint64(0)
        left = 0  # 16-bit chunks left in ``word``
        for t in range(n_tracks):
            for i in range(n_st):
                while True:
                    if left == 0:
                        word = next64(st)
                        left = 4
                    m = (word & mask16) * total
                    word >>= np.uint64(16)
                    left -= 1
                    if (m & mask16) >= threshold:
                        break
                out[r, t, i] = lut[m >> np.uint64(16)]


def montecarlo_heights(
    hist: Histogram, vmax: float, n_tracks: int, n_stations: int, states: np.ndarray, *, out: np.ndarray | None = None
) -> np.ndarray:
    """Heights (realizations, n_tracks, n_stations) for PCG64 ``states`` (one row per realization)."""
    if not 2 <= hist.total <= 65535:
        raise ValueError(f"histogram total must be between 2 and 65535 counts, got {hist.total}")
    lut = lookup_table(hist, float(vmax))
    if out is None:
        out = np.empty((states.shape[0], n_tracks, n_stations))
    run_slices(states.shape[0], lambda a, b: _fill(states[a:b], lut, out[a:b]))
    return out


def montecarlo_reference(
    hist: Histogram, vmax: float, n_tracks: int, n_stations: int, rng: np.random.Generator
) -> np.ndarray:
    """The same profile from NumPy's own bounded integers and a CDF search (the reference)."""
    u = rng.integers(0, hist.total, size=(n_tracks, n_stations), dtype=np.uint16)
    j = np.searchsorted(np.cumsum(hist.freq), u, side="right")
    return vmax * hist.val[j]


def montecarlo_naive(hist: Histogram, vmax: float, n_tracks: int, n_stations: int, rng: np.random.Generator):
    """A naive per-station loop (the thesis's description, U uniform on [0, 1)): bench baseline."""
    cdf = list(np.cumsum(hist.freq) / hist.total)
    val = list(hist.val)
    out = np.empty((n_tracks, n_stations))
    for t in range(n_tracks):
        for i in range(n_stations):
            u = rng.random()
            j = 0
            while u >= cdf[j] and j < len(cdf) - 1:
                j += 1
            out[t, i] = vmax * val[j]
    return out
