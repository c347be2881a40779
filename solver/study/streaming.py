"""Exact ensemble statistics of a quantity too large to hold: a few passes over blocks of its values.

``solver.study.statistics.summarize`` sorts each whole column; at 10⁶ realizations of some forty
quantities that is gigabytes. Here a quantity is a *re-iterable source*: a callable returning a fresh
iterator of 1-D float blocks (e.g. one Parquet column read row group by row group). Every statistic
keeps ``summarize``'s definitions (see its module docstring) and is exact, from passes whose memory is
independent of n except for the order statistics actually needed (a window of O(√n) ranks per
percentile, for its standard error):

1. **Moments.** n (finite values), n_excluded (NaN, ±inf), min, max and x̄ = Σx/n (block sums added
   with ``math.fsum``), then s² = Σ(x − x̄)²/(n − 1) in a second pass (two-pass, no cancellation).
2. **Selection of order statistics x_(r).** Every finite float maps to an unsigned 64-bit key k(x)
   that orders as x does (the bit pattern, sign bit flipped for x ≥ 0, all bits flipped for x < 0).
   A pass counts the values in B = 2¹⁶ equal *key* intervals between k(min) and k(max) — in key space,
   not in value, so bins are relative (≈ log-spaced) and a heavy tail cannot pile every value into one
   bin. A bin that holds needed ranks but more than ``CAP`` values it is not needed for is split again
   by the next pass (each pass narrows a bin 2¹⁶-fold; a one-key bin is one float value); then one
   pass collects the values of the needed bins, which are sorted to give x_(r) exactly.
3. **Percentiles**, type 7 exactly as ``np.percentile(x, p)`` computes them (the same virtual index
   (n − 1)·p/100 and the same two-sided interpolation), bit for bit.
4. **Standard errors by Maritz–Jarrett** for every percentile: W_i = I_{i/n}(m, n − m + 1) −
   I_{(i−1)/n}(m, n − m + 1), m = ⌊pn + ½⌋. Beta(m, n − m + 1) puts all but ``MJ_TAIL`` of its mass
   on ranks [n·q_lo, n·q_hi] (its MJ_TAIL/2 and 1 − MJ_TAIL/2 quantiles), so only those order
   statistics are collected; the weights there are the same numbers the full-sample formula uses,
   and the neglected ones change SE² by at most MJ_TAIL·(max − min)².
5. **Exceedance curve, thinned**: the top ``TOP`` order statistics and ``LOGSPACED`` more with
   exceedance probabilities log-spaced below them, each at its Weibull position 1 − i/(n + 1).
6. **Gumbel MLE**: ``summarize``'s Newton iteration on g(β) = β − z̄ + Σ z e^{−z/β}/Σ e^{−z/β} of the
   standardized z (with its bisection bracket), one pass per iteration, then μ in one more pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import lru_cache

import numpy as np
from scipy import special

from solver.study.statistics import (
    DEFAULT_RETURN_PERIODS,
    PERCENTILES,
    EnsembleStatistics,
    GumbelFit,
    _reduced_variate,
    gumbel_newton_step,
    maritz_jarrett_rank,
)

BINS = 1 << 16  # key intervals per selection pass
CAP = 1 << 16  # values a needed bin may hold beyond the needed ones before it is split again
MJ_TAIL = 1e-40  # Beta mass left outside a Maritz–Jarrett window: SE moves by ≤ √MJ_TAIL·(max − min)
TOP = 1000  # exceedance curve: every one of the largest TOP order statistics …
LOGSPACED = 1000  # … and this many below, log-spaced in exceedance probability

Source = Callable[[], Iterable[np.ndarray]]
_SIGN = np.uint64(1 << 63)


def streamed_statistics(
    source: Source, *, return_periods: Sequence[float] = DEFAULT_RETURN_PERIODS
) -> EnsembleStatistics:
    """Exact statistics of the finite values that ``source()`` yields (module docstring)."""
    periods = tuple(float(t) for t in return_periods)
    if any(not t > 1.0 for t in periods):
        raise ValueError(f"return periods must exceed 1 realization, got {periods}")
    n, excluded, lo, hi, total = _moments(source)
    nan = math.nan
    if n == 0:
        pct = {p: nan for p in PERCENTILES}
        empty = np.empty(0)
        return EnsembleStatistics(0, excluded, nan, nan, nan, nan, pct, dict(pct), nan, empty, empty,
                                  GumbelFit(nan, nan, periods, tuple(nan for _ in periods)))  # fmt: skip
    mean = total / n
    constant = n >= 2 and lo == hi
    if constant:
        mean = lo
    ranges = _needed_ranks(n)
    ssq, order = _spread_and_order_statistics(source, n, lo, hi, mean, ranges)
    std = 0.0 if constant else math.sqrt(ssq / (n - 1)) if n >= 2 else nan
    pct = {p: _type7(order, n, p) for p in PERCENTILES}
    se = {p: (0.0 if constant else _maritz_jarrett(order, n, p / 100.0)) if n >= 2 else nan for p in PERCENTILES}
    ranks = _exceedance_ranks(n)
    values = order.take(ranks)
    probabilities = 1.0 - (ranks + 1) / (n + 1)
    if n >= 2:
        location, scale = (lo, 0.0) if constant else _gumbel_mle(source, n, lo, mean, std)
    else:
        location, scale = nan, nan
    levels = tuple(location + scale * _reduced_variate(t) for t in periods)
    return EnsembleStatistics(
        n=n, n_excluded=excluded, mean=mean, std=std, min=lo, max=hi, percentiles=pct, se_percentiles=se,
        se_mean=(0.0 if constant else std / math.sqrt(n)) if n >= 2 else nan,
        exceedance_values=values, exceedance_probabilities=probabilities,
        gumbel=GumbelFit(location, scale, periods, levels),
    )  # fmt: skip


# ---------------------------------------------------------------- passes


def _finite_blocks(source: Source) -> Iterator[np.ndarray]:
    for block in source():
        x = np.asarray(block, dtype=np.float64).reshape(-1)
        # + 0.0 turns −0.0 into +0.0: the two compare equal and must share a key.
        yield x[np.isfinite(x)] + 0.0


def _moments(source: Source) -> tuple[int, int, float, float, float]:
    """(n finite, n excluded, min, max, Σx) in one pass."""
    n = excluded = 0
    lo, hi, sums = math.inf, -math.inf, []
    for block in source():
        x = np.asarray(block, dtype=np.float64).reshape(-1)
        f = x[np.isfinite(x)]
        excluded += x.size - f.size
        if f.size:
            n += f.size
            lo, hi = min(lo, float(f.min())), max(hi, float(f.max()))
            sums.append(float(f.sum()))
    return n, excluded, lo + 0.0, hi + 0.0, math.fsum(sums)


def _keys(x: np.ndarray) -> np.ndarray:
    """Order-preserving unsigned keys of finite floats (x < y ⇔ key(x) < key(y))."""
    bits = x.view(np.uint64)
    return np.where(bits & _SIGN, ~bits, bits | _SIGN)


def _key(x: float) -> int:
    return int(_keys(np.array([x]))[0])


class _Order:
    """Needed order statistics: x_(r) for the sorted 0-based ranks ``ranks``."""

    def __init__(self, ranks: np.ndarray, values: np.ndarray):
        self.ranks, self.values = ranks, values

    def take(self, r) -> np.ndarray:
        i = np.searchsorted(self.ranks, r)
        if np.any(self.ranks[np.minimum(i, self.ranks.size - 1)] != r):
            raise KeyError("an order statistic that was not selected")
        return self.values[i]

    def __getitem__(self, r: int) -> float:
        return float(self.take(np.array([r]))[0])


def _needed_below(t: np.ndarray, r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """How many needed ranks are < t, for disjoint sorted ranges [r0, r1)."""
    length = r1 - r0
    cum = np.concatenate(([0], np.cumsum(length)))
    k = np.searchsorted(r0, t, side="right")
    last = np.maximum(k - 1, 0)
    partial = np.where(k > 0, np.minimum(t - r0[last], length[last]), 0)
    return cum[last] * (k > 0) + partial


def _spread_and_order_statistics(
    source: Source, n: int, lo: float, hi: float, mean: float, ranges: Sequence[tuple[int, int]]
) -> tuple[float, _Order]:
    """Σ(x − x̄)² and the order statistics x_(r) of every 0-based rank r in ``ranges``."""
    r0, r1 = (np.array(v, dtype=np.int64) for v in zip(*ranges, strict=True))
    # Bins as parallel arrays, in key (hence rank) order: [k0, k1) holds ``count`` values, ``below`` smaller.
    k0 = np.array([_key(lo)], dtype=np.uint64)
    k1 = np.array([_key(hi) + 1], dtype=np.uint64)
    below, count = np.array([0]), np.array([n])
    ssq: list[float] = []
    while True:
        needed = _needed_below(below + count, r0, r1) - _needed_below(below, r0, r1)
        keep = needed > 0
        k0, k1, below, count, needed = k0[keep], k1[keep], below[keep], count[keep], needed[keep]
        split = np.flatnonzero((count - needed > CAP) & (k1 - k0 > 1))
        if split.size == 0:
            break
        k0, k1, below, count = _histogram_pass(source, (k0, k1, below, count), split, mean, ssq)
    order = _collect(source, n, (k0, k1, below, count), r0, r1, mean, ssq)  # the spread's pass if no split ran
    return math.fsum(ssq), order


def _histogram_pass(source: Source, bins, split: np.ndarray, mean: float, ssq: list[float]):
    """Each bin of ``split`` cut into up to BINS key intervals whose values one pass counts; the
    other bins kept. Adds Σ(x − x̄)² to ``ssq`` on the first pass over the source."""
    k0, k1, below, count = bins
    lo = [int(k0[i]) for i in split]
    widths = [max(1, -(-(int(k1[i]) - a) // BINS)) for i, a in zip(split, lo, strict=True)]
    counts = [np.zeros(-(-(int(k1[i]) - a) // w), dtype=np.int64) for i, a, w in zip(split, lo, widths, strict=True)]
    first = not ssq
    for x in _finite_blocks(source):
        if first:
            ssq.append(float(((x - mean) ** 2).sum()))
        k = _keys(x)
        for i, a, w, c in zip(split, lo, widths, counts, strict=True):
            inside = k[(k >= k0[i]) & (k < k1[i])]
            if inside.size:
                c += np.bincount(((inside - np.uint64(a)) // np.uint64(w)).astype(np.int64), minlength=c.size)
    keep = np.ones(k0.size, dtype=bool)
    keep[split] = False
    parts = [[k0[keep]], [k1[keep]], [below[keep]], [count[keep]]]
    for i, a, w, c in zip(split, lo, widths, counts, strict=True):
        j = np.flatnonzero(c)
        start = np.uint64(a) + j.astype(np.uint64) * np.uint64(w)
        parts[0].append(start)
        parts[1].append(np.minimum(k1[i], start + np.uint64(w)))
        parts[2].append(below[i] + (np.cumsum(c) - c)[j])
        parts[3].append(c[j])
    k0, k1, below, count = (np.concatenate(p) for p in parts)
    order = np.argsort(k0, kind="stable")
    return k0[order], k1[order], below[order], count[order]


def _collect(source: Source, n: int, bins, r0: np.ndarray, r1: np.ndarray, mean: float, ssq: list[float]) -> _Order:
    """x_(r) for every needed rank r, from one pass collecting the values of the needed bins."""
    k0, k1, below, count = bins
    edges = np.stack([k0, k1], axis=1).reshape(-1)  # non-decreasing: bins are disjoint and sorted
    first = not ssq
    parts, seen = [], 0
    for x in _finite_blocks(source):
        seen += x.size
        if first:
            ssq.append(float(((x - mean) ** 2).sum()))
        slot = np.searchsorted(edges, _keys(x), side="right")
        parts.append(x[slot % 2 == 1])  # odd slot: inside [k0, k1) of a needed bin
    values = np.sort(np.concatenate(parts)) if parts else np.empty(0)
    offsets = np.cumsum(count) - count
    if values.size != count.sum() or seen != n:
        raise RuntimeError("the source yielded different values on different passes")
    ranks = np.concatenate([np.arange(a, b) for a, b in zip(r0, r1, strict=True)])
    b = np.searchsorted(below, ranks, side="right") - 1
    return _Order(ranks, values[offsets[b] + ranks - below[b]])


def _gumbel_mle(source: Source, n: int, lo: float, mean: float, std: float) -> tuple[float, float]:
    """``statistics._gumbel_mle`` for one quantity, each Newton step one pass over the source."""
    zmin = (lo - mean) / std
    a, b = 0.0, -zmin  # bracket of β: g(a) < 0 ≤ g(b)
    beta = min(math.sqrt(6.0) / math.pi, b)
    for _ in range(200):
        sw, swz, swzz = _weighted_sums(source, mean, std, zmin, beta)
        wmean = swz / sw
        wvar = max(swzz / sw - wmean**2, 0.0)
        step = gumbel_newton_step(beta, a, b, wmean, wvar)
        beta, a, b = float(step[0]), float(step[1]), float(step[2])
        if step[3]:
            break
    sw, _, _ = _weighted_sums(source, mean, std, zmin, beta)
    mu = zmin - beta * math.log(sw / n)
    return mean + std * mu, std * beta


def _weighted_sums(source: Source, mean: float, std: float, zmin: float, beta: float) -> tuple[float, float, float]:
    """Σw, Σw z, Σw z² with w = e^{−(z − z_min)/β} ≤ 1, z = (x − x̄)/s."""
    sw, swz, swzz = [], [], []
    for x in _finite_blocks(source):
        z = (x - mean) / std
        w = np.exp(-(z - zmin) / beta)
        sw.append(float(w.sum()))
        swz.append(float((w * z).sum()))
        swzz.append(float((w * z * z).sum()))
    return math.fsum(sw), math.fsum(swz), math.fsum(swzz)


# ---------------------------------------------------------------- ranks and formulas


def _virtual_index(n: int, p: float) -> tuple[int, int, np.float64]:
    """numpy's type 7 neighbours (0-based) and weight: h = (n − 1)·p/100, as ``np.percentile`` has it."""
    h = np.float64(n - 1) * np.true_divide(np.float64(p), 100)
    below = np.floor(h)
    gamma = h - below
    j = int(min(max(below, 0), n - 1))
    return j, min(j + 1, n - 1), np.float64(gamma)


def _type7(order: _Order, n: int, p: float) -> float:
    """``np.percentile(x, p)`` from x_(j), x_(j+1): a + (b − a)·g, or b − (b − a)·(1 − g) when g ≥ ½."""
    j, k, g = _virtual_index(n, p)
    a, b = np.float64(order[j]), np.float64(order[k])
    d = b - a
    return float(b - d * (1 - g)) if g >= 0.5 else float(a + d * g)


def _mj_window(n: int, q: float) -> tuple[int, int]:
    """1-based ranks [i0, i1] outside which Beta(m, n − m + 1) has mass < MJ_TAIL."""
    m = maritz_jarrett_rank(n, q)
    a, b = m, n - m + 1
    lo = special.betaincinv(a, b, MJ_TAIL / 2)
    hi = 1.0 - special.betaincinv(b, a, MJ_TAIL / 2)  # I_x(a, b) = 1 − I_{1−x}(b, a)
    return max(1, math.floor(lo * n) - 1), min(n, math.ceil(hi * n) + 1)


def _maritz_jarrett(order: _Order, n: int, q: float) -> float:
    m = maritz_jarrett_rank(n, q)
    i0, i1 = _mj_window(n, q)
    weights = np.diff(special.betainc(m, n - m + 1, np.arange(i0 - 1, i1 + 1) / n))
    x = order.take(np.arange(i0 - 1, i1))
    centre = (x * weights).sum()
    return float(np.sqrt(((x - centre) ** 2 * weights).sum()))


def _exceedance_ranks(n: int) -> np.ndarray:
    """0-based ranks of the thinned curve: the TOP largest and LOGSPACED with (n − i)/(n + 1)
    log-spaced below them (i 0-based), ascending."""
    top = np.arange(max(0, n - TOP), n)
    if n <= TOP:
        return top
    # n − i for i below the top: from n (i = 0) down to TOP + 1
    above = np.unique(np.rint(np.geomspace(TOP + 1, n, LOGSPACED)).astype(np.int64))
    return np.unique(np.concatenate([n - above, top]))


@lru_cache(maxsize=16)  # every quantity of a case has the same n (0.2 s of Python a call)
def _needed_ranks(n: int) -> tuple[tuple[int, int], ...]:
    """0-based half-open rank ranges whose order statistics the statistics need."""
    ranges = [(0, 1), (n - 1, n)]
    for p in PERCENTILES:
        j, k, _ = _virtual_index(n, p)
        ranges.append((j, k + 1))
        if n >= 2:
            i0, i1 = _mj_window(n, p / 100.0)
            ranges.append((i0 - 1, i1))
    ranges += [(int(r), int(r) + 1) for r in _exceedance_ranks(n)]
    return tuple(_merge(ranges))


def _merge(ranges: list[tuple[int, int]]) -> list[tuple[int, int]]:
    out: list[list[int]] = []
    for r0, r1 in sorted(ranges):
        if out and r0 <= out[-1][1]:
            out[-1][1] = max(out[-1][1], r1)
        else:
            out.append([r0, r1])
    return [(a, b) for a, b in out]
