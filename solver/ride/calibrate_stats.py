"""The statistics of ride calibration (docs/calibration.md): the likelihood of one observed value under
an ensemble's values of the same quantity, percentile ranks, the profile-likelihood interval.

Two estimators of the density of a positive quantity X from its ensemble sample x_1 … x_n:

* ``lognormal``: log X ~ N(μ, σ²) with μ = mean(log x_i) and σ = std(log x_i, ddof = 1), so
  log f(y) = −log y − log σ − ½ log 2π − (log y − μ)² / (2σ²).
* ``lognormal_robust``: the same family with μ = median(log x_i) and σ = IQR(log x_i) / (2 Φ⁻¹(0.75))
  (the interquartile range of a normal is 1.349 σ), consistent for a log-normal sample and moved little
  by a few extreme rides (a peak's |θ̈| near 0 puts one log far out and the sample's σ with it);
* ``kde``: a Gaussian kernel density estimate of log X with Silverman's bandwidth
  h = 0.9 · min(s, IQR/1.34) · n^(−1/5) (s the sample's standard deviation, ddof = 1), carried back to X:
  log f(y) = −log y + log( (1/n) Σ φ((log y − log x_i)/h) / h ).

Both work on log X (peaks are positive and right-skewed, and the log makes the estimate scale-free);
the −log y is the Jacobian.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

ESTIMATORS = ("lognormal", "lognormal_robust", "kde")
IQR_PER_SIGMA = 2.0 * 0.6744897501960817  # 2 Φ⁻¹(0.75): a normal's interquartile range in σ
CHI2_1_95 = 3.841458820694124  # χ²₁ 0.95 quantile: the profile-likelihood interval's threshold on 2·Δlog L


def positive_sample(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x) & (x > 0)]


def silverman_bandwidth(logs: np.ndarray) -> float:
    n = len(logs)
    s = float(np.std(logs, ddof=1))
    q75, q25 = np.percentile(logs, [75, 25])
    spread = min(s, (q75 - q25) / 1.34) if q75 > q25 else s
    return 0.9 * spread * n ** (-0.2)


def log_density(y: float, sample: np.ndarray, estimator: str = "lognormal") -> float:
    """log f(y) of the ensemble's distribution of the quantity (see the module's docstring)."""
    x = positive_sample(sample)
    if len(x) < 3:
        raise ValueError(f"{len(x)} positive ensemble values: too few to estimate a density")
    if not y > 0:
        raise ValueError(f"observed value {y} is not positive")
    ly = math.log(y)
    logs = np.log(x)
    if estimator in ("lognormal", "lognormal_robust"):
        if estimator == "lognormal":
            mu, sigma = float(logs.mean()), float(logs.std(ddof=1))
        else:
            q25, mu, q75 = (float(v) for v in np.percentile(logs, [25, 50, 75]))
            sigma = (q75 - q25) / IQR_PER_SIGMA
        if sigma <= 0:
            return -math.inf
        return -ly - math.log(sigma) - 0.5 * math.log(2 * math.pi) - (ly - mu) ** 2 / (2 * sigma**2)
    if estimator == "kde":
        h = silverman_bandwidth(logs)
        if h <= 0:
            return -math.inf
        z = (ly - logs) / h
        return float(-ly + special.logsumexp(-0.5 * z * z) - math.log(len(logs) * h * math.sqrt(2 * math.pi)))
    raise ValueError(f"unknown estimator {estimator!r} (one of {ESTIMATORS})")


def percentile_rank(y: float, sample: np.ndarray) -> float:
    """The mid-rank empirical CDF at y: (#{x < y} + ½ #{x = y}) / n, in [0, 1]."""
    x = np.asarray(sample, dtype=float)
    x = x[np.isfinite(x)]
    return float(((x < y).sum() + 0.5 * (x == y).sum()) / len(x))


def profile_interval(values: np.ndarray, loglik: np.ndarray, best: float, best_loglik: float,
                     threshold: float = CHI2_1_95) -> dict:  # fmt: skip
    """The range of the points where 2·(log L_max − log L) ≤ threshold (their hull: on a rough
    profile the points inside need not be contiguous, ``contiguous`` says whether they are), on a
    grid of (value, profile log L) pairs and ``best``, each end interpolated linearly between the outermost point inside
    and the first outside (that pair is the end's ``*_bracket``, for a root finder to refine); an end
    that reaches the grid's edge is reported open (the bound)."""
    order = np.argsort(values)
    v = np.asarray(values, float)[order]
    dev = 2.0 * (best_loglik - np.asarray(loglik, float)[order])
    dev = np.where(np.isfinite(dev), dev, np.inf)
    i0 = int(np.searchsorted(v, best))
    v = np.insert(v, i0, best)
    dev = np.insert(dev, i0, 0.0)
    inside = np.flatnonzero(dev <= threshold)  # the best is one of them
    first, last = int(inside[0]), int(inside[-1])
    contiguous = len(inside) == last - first + 1
    ends = []
    for i, step in ((first, -1), (last, 1)):
        j = i + step
        if not 0 <= j < len(v):
            ends.append((float(v[i]), True, None))
            continue
        d0, d1 = dev[i], dev[j]
        frac = 1.0 if not np.isfinite(d1) else (threshold - d0) / (d1 - d0)
        ends.append((float(v[i] + frac * (v[j] - v[i])), False, (float(v[i]), float(v[j]))))
    (lo, lo_open, lo_br), (hi, hi_open, hi_br) = ends
    return {"low": lo, "high": hi, "low_at_bound": lo_open, "high_at_bound": hi_open, "threshold": threshold,
            "contiguous": contiguous, "low_bracket": lo_br, "high_bracket": hi_br}  # fmt: skip


def dispersion(observed, samples) -> float:
    """φ = mean over the observations of z², z = (log y − μ)/σ with μ, σ the mean and standard deviation
    (ddof 1) of the log of its ensemble's values: 1 on average where the model's distribution is the
    observations' (E z² = 1), larger where they scatter more widely than it or lie together in a tail."""
    z2 = []
    for y, x in zip(observed, samples, strict=True):
        logs = np.log(positive_sample(x))
        z2.append(((math.log(y) - logs.mean()) / logs.std(ddof=1)) ** 2)
    return float(np.mean(z2))
