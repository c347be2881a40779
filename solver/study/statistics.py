"""Ensemble statistics of peak quantities over Monte Carlo realizations.

Single random rides cannot be compared (thesis conclusion 4); their distributions can. For every peak
quantity of an ensemble (a slipper's peak force, its acceleration components, strain energy…) this module
reports what an engineer needs to judge both the load and whether the ensemble is large enough:

* n, mean, standard deviation (ddof = 1), min, max;
* percentiles 50, 90, 95, 99, 99.9, 99.99 by numpy's default definition (``method="linear"``, Hyndman & Fan 1996
  type 7: the p-quantile of sorted x_(1) ≤ … ≤ x_(n) is x_(j) + g·(x_(j+1) − x_(j)) with
  h = (n − 1)·p + 1, j = ⌊h⌋, g = h − j);
* the empirical exceedance curve: the sorted values x_(i) with P(X > x_(i)) = 1 − i/(n + 1)
  (the Weibull plotting position, unbiased for the exceedance probability of the i-th order statistic);
* a Gumbel (type I, maxima) fit by maximum likelihood, with return levels x_T = F⁻¹(1 − 1/T)
  = μ − β·ln(−ln(1 − 1/T)). Peak forces are maxima over a ride, which is why the type I law of maxima is
  the natural first model (an engineer compares its return levels with the empirical tail);
* the standard error of the mean, s/√n;
* the standard error of every percentile by the Maritz–Jarrett estimator (below).

A study's document has the same keys whatever its size: the streamed reduce of a large study
(``solver.study.streaming``) returns this module's ``EnsembleStatistics`` too. A percentile beyond
the ensemble's resolution (P99.99 of 1,000 rides) is still the type 7 value, the largest values
interpolated, and its standard error says how little it is worth.

**Why Maritz–Jarrett for the percentile's standard error.** The asymptotic formula
√(p(1 − p)/n)/f(x_p) needs the density at the 99th percentile, which in a 1000-run ensemble rests on the
≈ 10 largest values; the choice of kernel bandwidth then dominates the answer. A resampling bootstrap
avoids the density but adds Monte Carlo noise (and a seed) to a number that is supposed to measure noise.
Maritz & Jarrett (1978) give the bootstrap's answer without resampling: the sample quantile X_(m),
m = ⌊pn + ½⌋, of a resample of the data is ≤ x_(i) exactly when at least m of the n draws are, so
P(X*_(m) = x_(i)) = I_{i/n}(m, n − m + 1) − I_{(i−1)/n}(m, n − m + 1) (I the regularized incomplete beta
function) and the standard error is √(Σ W_i (x_(i) − Σ W_j x_(j))²). It is the exact (infinitely many
resamples) bootstrap standard error of X_(m): deterministic, distribution-free, a fixed weight vector per
n, so it vectorizes to one matrix product. X_(m) and the type 7 p99 differ by O(1/n) and share their
asymptotic variance. Like any standard error of an extreme percentile it is only as good as the tail
behind it: for normal ensembles of n = 1000 (≈ 10 values beyond p99) the ±1.96·SE interval covers the
true p99 in ≈ 92 % of ensembles, at n = 100 in ≈ 80 % — and that, too, tells the engineer the ensemble is
too small for p99.

**Non-finite values and small samples.** NaN and ±inf (a diverged run) are excluded and counted in
``n_excluded``; every statistic is of the ``n`` finite values. With n = 0 every number is NaN; with n = 1
mean, min, max and the percentiles are that value while std, the standard errors and the Gumbel fit
(two parameters) are NaN. A constant sample (n ≥ 2) has std = 0 and both standard errors 0; its Gumbel fit
is the limit of the fit as the spread vanishes: location = the value, scale = 0, every return level = the
value.

``summarize`` handles many quantities at once: series of equal finite length are stacked and every
statistic, including the likelihood equation of the Gumbel fit, is solved for all rows together.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import special

PERCENTILES = (50.0, 90.0, 95.0, 99.0, 99.9, 99.99)


def percentile_key(p: float) -> str:
    """The document key of a percentile: p50, p99, p99_9, p99_99."""
    return "p" + (str(int(p)) if float(p).is_integer() else repr(float(p)).replace(".", "_"))


PERCENTILE_KEYS = tuple(percentile_key(p) for p in PERCENTILES)
# The scalar statistics of a quantity, in the order tables and CSV columns give them.
SCALAR_STATISTICS = ("n", "n_excluded", "mean", "std", "min", "max", *PERCENTILE_KEYS, "se_mean",
                     *("se_" + k for k in PERCENTILE_KEYS))  # fmt: skip
DEFAULT_RETURN_PERIODS = (10, 100, 1000)


@dataclass(frozen=True)
class GumbelFit:
    """Gumbel (type I, maxima) law F(x) = exp(−exp(−(x − μ)/β)), fitted by maximum likelihood."""

    location: float  # μ
    scale: float  # β
    return_periods: tuple[float, ...]
    return_levels: tuple[float, ...]  # x_T = μ − β ln(−ln(1 − 1/T)), one per return period

    def return_level(self, period: float) -> float:
        """The value exceeded on average once in ``period`` realizations."""
        return self.location + self.scale * _reduced_variate(period)

    def as_dict(self) -> dict:
        return {
            "location": _json_float(self.location),
            "scale": _json_float(self.scale),
            "return_levels": {
                _period_key(t): _json_float(x) for t, x in zip(self.return_periods, self.return_levels, strict=True)
            },
        }


@dataclass(frozen=True)
class EnsembleStatistics:
    """Distribution of one peak quantity over an ensemble of realizations (see the module docstring).
    ``p50`` … ``p99_99`` and ``se_p50`` … ``se_p99_99`` read ``percentiles`` and ``se_percentiles``."""

    n: int  # finite values used
    n_excluded: int  # NaN / ±inf values left out (diverged runs)
    mean: float
    std: float  # ddof = 1
    min: float
    max: float
    percentiles: dict[float, float]  # {p: type 7 value}, p in PERCENTILES
    se_percentiles: dict[float, float]  # {p: Maritz–Jarrett standard error}
    se_mean: float  # s/√n
    exceedance_values: np.ndarray = field(repr=False)  # x_(1) ≤ … ≤ x_(n), or a thinned subset of them
    exceedance_probabilities: np.ndarray = field(repr=False)  # 1 − i/(n + 1), Weibull plotting position
    gumbel: GumbelFit = field(repr=False)

    def __getattr__(self, name: str):  # p50 … p99_99, se_p50 … se_p99_99
        for p, key in zip(PERCENTILES, PERCENTILE_KEYS, strict=True):
            if name == key:
                return self.percentiles[p]
            if name == "se_" + key:
                return self.se_percentiles[p]
        raise AttributeError(name)

    def percentile(self, p: float) -> float:
        return self.percentiles[float(p)]

    def as_dict(self) -> dict:
        """Plain, JSON-safe values: floats and lists, with NaN written as None (JSON has no NaN);
        ``exceedance_thinned`` says whether the curve holds fewer points than n."""
        out: dict = {"n": self.n, "n_excluded": self.n_excluded}
        for name in SCALAR_STATISTICS[2:]:
            out[name] = _json_float(getattr(self, name))
        out["exceedance"] = {
            "values": [float(x) for x in self.exceedance_values],
            "probabilities": [float(q) for q in self.exceedance_probabilities],
        }
        out["exceedance_thinned"] = bool(self.exceedance_values.size < self.n)
        out["gumbel"] = self.gumbel.as_dict()
        return out


def ensemble_statistics(
    values: np.ndarray | Sequence[float], *, return_periods: Sequence[float] = DEFAULT_RETURN_PERIODS
) -> EnsembleStatistics:
    """Statistics of one peak quantity over an ensemble of realizations (shape (n,))."""
    return summarize({"values": values}, return_periods=return_periods)["values"]


def summarize(
    table: Mapping[str, np.ndarray | Sequence[float]], *, return_periods: Sequence[float] = DEFAULT_RETURN_PERIODS
) -> dict[str, EnsembleStatistics]:
    """Statistics of many quantities at once: ``{name: values (n,)}`` → ``{name: EnsembleStatistics}``.

    Quantities with the same number of finite values are computed together as rows of one array.
    """
    periods = tuple(float(t) for t in return_periods)
    if any(not t > 1.0 for t in periods):
        raise ValueError(f"return periods must exceed 1 realization, got {periods}")

    finite: dict[str, np.ndarray] = {}
    excluded: dict[str, int] = {}
    for name, values in table.items():
        x = np.asarray(values, dtype=np.float64)
        if x.ndim != 1:
            raise ValueError(f"{name!r}: expected one value per realization (shape (n,)), got shape {x.shape}")
        keep = np.isfinite(x)
        finite[name] = x[keep]
        excluded[name] = int(x.size - keep.sum())

    by_length: dict[int, list[str]] = {}
    for name, x in finite.items():
        by_length.setdefault(x.size, []).append(name)

    out: dict[str, EnsembleStatistics] = {}
    for n, names in by_length.items():
        rows = np.sort(np.stack([finite[name] for name in names]), axis=1) if n else np.empty((len(names), 0))
        for name, stats in zip(names, _sorted_rows(rows, periods), strict=True):
            out[name] = EnsembleStatistics(n_excluded=excluded[name], **stats)
    return {name: out[name] for name in table}


def _sorted_rows(S: np.ndarray, periods: tuple[float, ...]) -> list[dict]:
    """Statistics of each row of S (r, n), every row sorted ascending and finite."""
    r, n = S.shape

    def nan() -> np.ndarray:
        return np.full(r, np.nan)

    if n == 0:
        mean, lo, hi = nan(), nan(), nan()
        pct = np.full((len(PERCENTILES), r), np.nan)
    else:
        mean = S.mean(axis=1)
        lo, hi = S[:, 0], S[:, -1]
        pct = np.percentile(S, PERCENTILES, axis=1, method="linear")
    if n >= 2:
        std = S.std(axis=1, ddof=1)
        se_mean = std / math.sqrt(n)
        se_pct = np.stack([_maritz_jarrett(S, n, p / 100.0) for p in PERCENTILES])
        location, scale = _gumbel_mle(S, mean, std)
    else:
        std, se_mean, location, scale = nan(), nan(), nan(), nan()
        se_pct = np.full((len(PERCENTILES), r), np.nan)
    if n >= 2:
        # Constant rows: the spread is exactly zero and the mean exactly the value, whatever rounding
        # the sums above made of them.
        constant = S[:, 0] == S[:, -1]
        for a in (std, se_mean):
            a[constant] = 0.0
        se_pct[:, constant] = 0.0
        for a in (mean, location):
            a[constant] = S[constant, 0]

    probabilities = 1.0 - np.arange(1, n + 1) / (n + 1)
    probabilities.flags.writeable = False
    y = np.array([_reduced_variate(t) for t in periods])
    levels = location[:, None] + scale[:, None] * y[None, :]

    rows = []
    for k in range(r):
        values = S[k].copy()
        values.flags.writeable = False
        rows.append(
            dict(
                n=n,
                mean=float(mean[k]),
                std=float(std[k]),
                min=float(lo[k]),
                max=float(hi[k]),
                percentiles={p: float(pct[i, k]) for i, p in enumerate(PERCENTILES)},
                se_percentiles={p: float(se_pct[i, k]) for i, p in enumerate(PERCENTILES)},
                se_mean=float(se_mean[k]),
                exceedance_values=values,
                exceedance_probabilities=probabilities,
                gumbel=GumbelFit(
                    location=float(location[k]),
                    scale=float(scale[k]),
                    return_periods=periods,
                    return_levels=tuple(float(x) for x in levels[k]),
                ),
            )
        )
    return rows


def maritz_jarrett_rank(n: int, p: float) -> int:
    """m = ⌊pn + ½⌋ clipped to [1, n]: the order statistic X_(m) whose bootstrap spread is the SE."""
    return min(max(math.floor(p * n + 0.5), 1), n)


def _maritz_jarrett(S: np.ndarray, n: int, p: float) -> np.ndarray:
    """The Maritz–Jarrett standard error of the p-quantile of each sorted row of S (r, n)."""
    weights = _maritz_jarrett_weights(n, p)
    # Row-wise sums rather than a matrix product: BLAS blocking would make a quantity's last bits
    # depend on which other quantities it was summarized with.
    centre = (S * weights).sum(axis=1)
    return np.sqrt(((S - centre[:, None]) ** 2 * weights).sum(axis=1))


@lru_cache(maxsize=64)  # the same n and p for every quantity of a case, and for every case
def _maritz_jarrett_weights(n: int, p: float) -> np.ndarray:
    """W_i = P(X*_(m) = x_(i)) for a bootstrap resample: Beta(m, n − m + 1) CDF differences at i/n."""
    m = maritz_jarrett_rank(n, p)
    cdf = special.betainc(m, n - m + 1, np.arange(n + 1) / n)
    weights = np.diff(cdf)
    weights.flags.writeable = False
    return weights


def _gumbel_mle(S: np.ndarray, mean: np.ndarray, std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximum-likelihood (μ, β) of a Gumbel law of maxima for each row of S, all rows at once.

    Same estimator as ``scipy.stats.gumbel_r.fit`` (the tests hold the two together), solved for all rows
    together. The likelihood equations reduce to one equation in β,
        g(β) = β − x̄ + Σ x e^{−x/β} / Σ e^{−x/β} = 0,   then μ = −β ln(mean e^{−x/β}).
    g' = 1 + Var_w(x)/β² > 0 (the e^{−x/β}-weighted variance), so the root is unique; it is bracketed by
    (0, x̄ − x_min] since the weighted mean never falls below x_min. Newton's method, falling back to
    bisection whenever a step leaves the bracket. Rows are standardized first, z = (x − x̄)/s (the fit is
    location-scale equivariant), and the exponent is shifted by z_min so that e^{…} ≤ 1 never overflows.
    Constant rows get location = the value, scale = 0 (the limit as the spread vanishes).
    """
    r = S.shape[0]
    location = mean.copy()
    scale = np.zeros(r)
    spread = (S[:, -1] > S[:, 0]) & (std > 0)
    if not spread.any():
        return location, scale
    Z = (S[spread] - mean[spread, None]) / std[spread, None]
    zmin = Z[:, 0]
    D = Z - zmin[:, None]  # ≥ 0
    lo = np.zeros(Z.shape[0])
    hi = -zmin.copy()  # g(hi) ≥ 0
    beta = np.minimum(np.full(Z.shape[0], math.sqrt(6.0) / math.pi), hi)  # the moment estimator
    for _ in range(200):
        w = np.exp(-D / beta[:, None])
        sw = w.sum(axis=1)
        wmean = (w * Z).sum(axis=1) / sw
        wvar = (w * (Z - wmean[:, None]) ** 2).sum(axis=1) / sw
        beta, lo, hi, converged = gumbel_newton_step(beta, lo, hi, wmean, wvar)
        if converged.all():
            break
    mu = zmin - beta * np.log(np.exp(-D / beta[:, None]).mean(axis=1))
    location[spread] = mean[spread] + std[spread] * mu
    scale[spread] = std[spread] * beta
    return location, scale


def gumbel_newton_step(beta, lo, hi, wmean, wvar):
    """One safeguarded Newton step on g(β) = β + Σ w z / Σ w of standardized z (z̄ = 0), for arrays of
    rows or one scalar quantity (``streaming``): the new β, the bracket (lo, hi) it narrowed, and
    whether β moved by at most 10⁻¹³ of itself. ``wvar`` is the weighted variance, so g' = 1 + wvar/β²;
    a step that leaves the bracket is replaced by bisection."""
    g = beta + wmean
    lo = np.where(g < 0, beta, lo)
    hi = np.where(g > 0, beta, hi)
    proposal = beta - g / (1.0 + wvar / beta**2)
    proposal = np.where((proposal <= lo) | (proposal >= hi), 0.5 * (lo + hi), proposal)
    return proposal, lo, hi, np.abs(proposal - beta) <= 1e-13 * beta


def _reduced_variate(period: float) -> float:
    """y_T = −ln(−ln(1 − 1/T)): the Gumbel return level in units of β above μ."""
    return -math.log(-math.log1p(-1.0 / period))


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _period_key(t: float) -> str:
    return str(int(t)) if float(t).is_integer() else repr(float(t))
