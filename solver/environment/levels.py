"""Levels over an ensemble of spectra, and a test spectrum against them in dB.

Spectra are (realizations × frequencies), positive (a PSD in unit²/Hz or an SRS in unit). At each
frequency the levels are taken, as usual for flight and ride environments, on L = log₁₀(value),
assumed normal over the realizations, with the sample mean m and standard deviation s
(n − 1 in the denominator) of the n realizations:

* P50 = 10^m, the normal tolerance limit P50/50 (k = 0): the geometric mean, the median of the
  fitted log-normal (not the sample median);
* P95/50 = 10^(m + k s), the level that at most 5 % of the population exceeds, with 50 %
  confidence: k is the one-sided normal tolerance factor from the noncentral t distribution,
  k = t′⁻¹(0.50; ν = n − 1, δ = z₀.₉₅√n)/√n (``scipy.stats.nct``), with z₀.₉₅ = Φ⁻¹(0.95);
* the maximum envelope, the largest value of any realization.

A test spectrum T against a reference R is compared in decibels of the quantity's power:
10·log₁₀(T/R) for a PSD (already a power) and 20·log₁₀(T/R) for an SRS (an amplitude), so that
both read as the same power ratio; positive means the test exceeds the reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.stats

DB_FACTOR = {"psd": 10.0, "srs": 20.0}


def tolerance_factor(n: int, coverage: float = 0.95, confidence: float = 0.50) -> float:
    """k of the one-sided normal tolerance limit m + k s (n samples, ``coverage``, ``confidence``)."""
    if int(n) != n or n < 2:
        raise ValueError(f"a tolerance limit needs at least 2 realizations, got {n!r}")
    if not (0 < coverage < 1 and 0 < confidence < 1):
        raise ValueError(f"coverage and confidence must lie in (0, 1), got {coverage!r}, {confidence!r}")
    delta = scipy.stats.norm.ppf(coverage) * math.sqrt(n)
    return float(scipy.stats.nct.ppf(confidence, df=n - 1, nc=delta) / math.sqrt(n))


def tolerance_limit(spectra, coverage: float = 0.95, confidence: float = 0.50) -> np.ndarray:
    """10^(m + k s) over axis 0 of positive ``spectra`` (realizations × frequencies)."""
    L = _log_levels(spectra)
    k = tolerance_factor(L.shape[0], coverage, confidence)
    return 10.0 ** (L.mean(axis=0) + k * L.std(axis=0, ddof=1))


@dataclass(frozen=True)
class EnvironmentLevels:
    """P50, P95/50 and the maximum envelope of n realizations, per frequency."""

    frequency: np.ndarray
    p50: np.ndarray
    p95_50: np.ndarray
    maximum: np.ndarray
    realizations: int
    k: float  # the P95/50 tolerance factor used


def environment_levels(frequency, spectra) -> EnvironmentLevels:
    """The levels of positive ``spectra`` (realizations × frequencies) at ``frequency``."""
    L = _log_levels(spectra)
    n = L.shape[0]
    k = tolerance_factor(n)
    m, s = L.mean(axis=0), L.std(axis=0, ddof=1)
    top = np.asarray(spectra, dtype=float).max(axis=0)  # the largest realization itself, not 10^log10 of it
    return EnvironmentLevels(np.asarray(frequency, dtype=float), 10.0**m, 10.0 ** (m + k * s), top, n, k)


@dataclass(frozen=True)
class BandMargin:
    """The dB differences D = c·log₁₀(T/R) at the frequencies inside one band (NaN: none inside)."""

    lo: float
    hi: float
    max_db: float  # the worst point: > 0 means the test exceeds the reference there
    min_db: float
    points: int


def compare_db(frequency, test, reference, bands: Sequence[tuple[float, float]], quantity: str) -> list[BandMargin]:
    """Per band [lo, hi], the largest and smallest dB difference of ``test`` over ``reference``.

    ``quantity`` is "psd" (10·log₁₀ of the ratio) or "srs" (20·log₁₀); both spectra on ``frequency``.
    """
    if quantity not in DB_FACTOR:
        raise ValueError(f"quantity must be 'psd' or 'srs', got {quantity!r}")
    f = np.asarray(frequency, dtype=float)
    ratio = np.asarray(test, dtype=float) / np.asarray(reference, dtype=float)
    if ratio.shape != f.shape or not np.all(ratio > 0):
        raise ValueError("test and reference must be positive spectra on the frequencies given")
    db = DB_FACTOR[quantity] * np.log10(ratio)
    return [_band_margin(f, db, lo, hi) for lo, hi in bands]


def _band_margin(f: np.ndarray, db: np.ndarray, lo: float, hi: float) -> BandMargin:
    inside = db[(f >= lo) & (f <= hi)]
    if inside.size == 0:
        return BandMargin(lo, hi, math.nan, math.nan, 0)
    return BandMargin(lo, hi, float(inside.max()), float(inside.min()), int(inside.size))


def _log_levels(spectra) -> np.ndarray:
    """log₁₀ of (realizations × frequencies) positive values; refuses a value ≤ 0, naming it."""
    v = np.asarray(spectra, dtype=float)
    if v.ndim != 2 or v.shape[0] < 2:
        raise ValueError(f"spectra must be (realizations ≥ 2) × frequencies, got shape {v.shape}")
    bad = np.argwhere(~(v > 0) | ~np.isfinite(v))
    if bad.size:
        r, j = bad[0]
        raise ValueError(f"levels are taken on log10: realization {r}, frequency index {j} is {v[r, j]!r}")
    return np.log10(v)
