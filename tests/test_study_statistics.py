"""Ensemble statistics against closed forms, hand-computed cases, brute-force resampling and scipy.

Tolerances are stated next to each check with the sampling error they allow for; every random sample is
drawn from a fixed seed, so the figures quoted in comments are the ones the assertions see.
"""

import dataclasses
import itertools
import json
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import stats

from solver.study.statistics import (
    PERCENTILES,
    SCALAR_STATISTICS,
    EnsembleStatistics,
    ensemble_statistics,
    percentile_key,
    summarize,
)

EULER_GAMMA = 0.5772156649015329


# --- exact small cases, worked by hand --------------------------------------------------------------


def test_four_values_by_hand():
    s = ensemble_statistics([3.0, 1.0, 4.0, 2.0])
    assert (s.n, s.n_excluded) == (4, 0)
    assert s.mean == 2.5
    assert (s.min, s.max) == (1.0, 4.0)
    # s² = ((1.5)² + (0.5)² + (0.5)² + (1.5)²)/3 = 5/3
    assert s.std == pytest.approx(math.sqrt(5 / 3), rel=1e-15)
    assert s.se_mean == pytest.approx(math.sqrt(5 / 3) / 2, rel=1e-15)
    # Type 7: h = (n − 1)p = 3p on 0-based ranks. p50: 1.5 → 2.5; p90: 2.7 → 3 + 0.7; p95: 2.85; p99: 2.97.
    assert s.p50 == 2.5
    assert s.p90 == pytest.approx(3.7, rel=1e-15)
    assert s.p95 == pytest.approx(3.85, rel=1e-15)
    assert s.p99 == pytest.approx(3.97, rel=1e-15)
    # Weibull plotting position: P(X > x_(i)) = 1 − i/5.
    np.testing.assert_array_equal(s.exceedance_values, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(s.exceedance_probabilities, [0.8, 0.6, 0.4, 0.2], rtol=1e-15)
    # Maritz–Jarrett, p = 0.99: m = ⌊3.96 + 0.5⌋ = 4 (the maximum); a resample's maximum is ≤ x_(i) with
    # probability (i/4)⁴, so W = (1, 15, 65, 175)/256, C1 = 926/256, C2 = 3446/256.
    c1 = Fraction(926, 256)
    var = Fraction(3446, 256) - c1**2
    assert s.se_p99 == pytest.approx(math.sqrt(var), rel=1e-13)


def test_two_values_by_hand():
    s = ensemble_statistics([2.0, 1.0])
    assert s.std == pytest.approx(math.sqrt(0.5), rel=1e-15)
    assert s.se_mean == pytest.approx(0.5, rel=1e-15)
    # The resample maximum is x_(1) with probability 1/4, x_(2) with 3/4: SE = √(1/4 · 3/4) · (x2 − x1).
    assert s.se_p99 == pytest.approx(math.sqrt(3) / 4, rel=1e-14)
    np.testing.assert_allclose(s.exceedance_probabilities, [2 / 3, 1 / 3], rtol=1e-15)


@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("p", PERCENTILES)
def test_percentile_standard_error_is_the_exact_bootstrap_by_enumeration(n, p):
    """Every one of the nⁿ equally likely resamples enumerated: the variance of X*_(m), m = ⌊pn + ½⌋
    clipped to [1, n], for every percentile the statistics report."""
    x = np.array([0.3, 1.7, 2.2, 5.0, 9.1][:n])
    m = min(max(math.floor(p / 100 * n + 0.5), 1), n)
    resamples = np.array(list(itertools.product(x, repeat=n)))
    order_statistic = np.sort(resamples, axis=1)[:, m - 1]
    se = getattr(ensemble_statistics(x), "se_" + percentile_key(p))
    assert se == pytest.approx(order_statistic.std(ddof=0), rel=1e-12, abs=1e-15)


def test_every_percentile_is_numpys_and_every_key_is_in_the_document():
    x = np.random.default_rng(7).gumbel(10.0, 2.0, 997)
    s = ensemble_statistics(x)
    for p in PERCENTILES:
        assert s.percentile(p) == getattr(s, percentile_key(p)) == np.percentile(x, p)
    doc = s.as_dict()
    assert [k for k in doc if k in SCALAR_STATISTICS] == list(SCALAR_STATISTICS)
    assert doc["p99_99"] == np.percentile(x, 99.99) and doc["exceedance_thinned"] is False


def test_percentile_standard_error_matches_a_plain_bootstrap():
    """n = 200 (m = 198, not the maximum): 40 000 seeded resamples. The relative sampling error of a
    standard deviation from B resamples is ≈ 1/√(2B) = 0.35 %; the tolerance is 2 %."""
    rng = np.random.default_rng(20260101)
    x = rng.lognormal(0.0, 0.5, 200)
    m = math.floor(0.99 * 200 + 0.5)
    boot = np.empty(40_000)
    for k in range(0, boot.size, 2000):
        idx = rng.integers(0, x.size, (2000, x.size))
        boot[k : k + 2000] = np.partition(x[idx], m - 1, axis=1)[:, m - 1]
    assert ensemble_statistics(x).se_p99 == pytest.approx(boot.std(ddof=1), rel=0.02)


# --- numpy and scipy as references ------------------------------------------------------------------


def test_percentiles_are_numpys_default_definition():
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 10, 101, 1000):
        x = rng.standard_normal(n)
        s = ensemble_statistics(x)
        expected = np.percentile(x, [50, 90, 95, 99])  # numpy's default: 'linear', Hyndman–Fan type 7
        np.testing.assert_allclose([s.p50, s.p90, s.p95, s.p99], expected, rtol=1e-14, atol=1e-15)


SAMPLES = {
    "two": lambda rng: np.array([1.0, 2.0]),
    "tied": lambda rng: np.array([0.0, 0.0, 1.0]),
    "gumbel": lambda rng: rng.gumbel(3.0, 0.5, 300),
    "offset": lambda rng: 1.0e6 + rng.gumbel(0.0, 1.0e-3, 500),  # tiny spread far from zero
    "normal": lambda rng: rng.normal(5.0, 2.0, 1000),
    "skewed-left": lambda rng: -rng.exponential(1.0, 400),
}


def _gumbel_log_likelihood(x, loc, scale):
    c = np.median(x)  # centred first: the offset sample sits at 1e6 with a spread of 1e-3
    z = ((x - c) - (loc - c)) / scale
    return -x.size * math.log(scale) - np.sum(z + np.exp(-z))


@pytest.mark.parametrize("sample", list(SAMPLES))
def test_gumbel_fit_is_scipys_maximum_likelihood(sample):
    """Same (μ, β) as scipy.stats.gumbel_r.fit to 1e-7 relative (scipy's own root-finding tolerance shows
    at that level on the offset sample), and a log-likelihood at least as high as scipy's (to 1e-13)."""
    x = SAMPLES[sample](np.random.default_rng(11))
    fit = ensemble_statistics(x).gumbel
    loc, scale = stats.gumbel_r.fit(x)
    assert fit.scale == pytest.approx(scale, rel=1e-7)
    assert fit.location == pytest.approx(loc, rel=1e-12, abs=1e-7 * scale)
    ours, theirs = _gumbel_log_likelihood(x, fit.location, fit.scale), _gumbel_log_likelihood(x, loc, scale)
    assert ours >= theirs - 1e-13 * abs(theirs)


def test_return_levels_are_the_fitted_quantiles():
    rng = np.random.default_rng(5)
    s = ensemble_statistics(rng.gumbel(100.0, 8.0, 800), return_periods=(2, 10, 50.5, 1000))
    g = s.gumbel
    assert g.return_periods == (2.0, 10.0, 50.5, 1000.0)
    expected = stats.gumbel_r.ppf([1 - 1 / t for t in g.return_periods], g.location, g.scale)
    np.testing.assert_allclose(g.return_levels, expected, rtol=1e-13)
    assert g.return_level(10) == pytest.approx(g.return_levels[1], rel=1e-15)
    # T = 2 is the median: μ − β ln ln 2.
    assert g.return_levels[0] == pytest.approx(g.location - g.scale * math.log(math.log(2)), rel=1e-14)


# --- closed forms over seeded samples ---------------------------------------------------------------


def _gumbel_mle_standard_errors(beta, n):
    """Inverse Fisher information of the Gumbel law: Var μ̂ = β²(1 + 6(1−γ)²/π²)/n, Var β̂ = 6β²/(π² n)."""
    se_mu = beta * math.sqrt((1 + 6 * (1 - EULER_GAMMA) ** 2 / math.pi**2) / n)
    se_beta = beta * math.sqrt(6 / math.pi**2 / n)
    return se_mu, se_beta


def test_gumbel_sample_of_known_parameters_one_seed():
    """μ = 10, β = 2, n = 2000: μ̂, β̂ within 3 asymptotic standard errors (99.7 % intervals).
    This seed gives μ̂ − μ = +0.048 (+1.0 SE) and β̂ − β = +0.018 (+0.5 SE)."""
    mu, beta, n = 10.0, 2.0, 2000
    x = np.random.default_rng(1980).gumbel(mu, beta, n)
    g = ensemble_statistics(x).gumbel
    se_mu, se_beta = _gumbel_mle_standard_errors(beta, n)
    assert abs(g.location - mu) < 3 * se_mu
    assert abs(g.scale - beta) < 3 * se_beta


def test_gumbel_fit_is_unbiased_and_its_intervals_cover():
    """400 seeded samples of n = 500: the ±1.96 SE interval (asymptotic Fisher standard errors) covers
    μ and β in 95 % of samples up to the binomial sampling error √(0.95·0.05/400) = 1.1 %: allowed
    90.5 … 98.5 % (4 σ); seen 94.5 % and 95.3 %. The mean of μ̂ over the 400 fits is within 4 SE/√400 of μ
    (seen 1.4)."""
    mu, beta, n, reps = -3.0, 0.7, 500, 400
    rng = np.random.default_rng(4242)
    table = {f"r{k}": rng.gumbel(mu, beta, n) for k in range(reps)}
    fits = [s.gumbel for s in summarize(table).values()]
    loc = np.array([f.location for f in fits])
    scale = np.array([f.scale for f in fits])
    se_mu, se_beta = _gumbel_mle_standard_errors(beta, n)
    assert 0.905 <= np.mean(np.abs(loc - mu) < 1.96 * se_mu) <= 0.985
    assert 0.905 <= np.mean(np.abs(scale - beta) < 1.96 * se_beta) <= 0.985
    assert abs(loc.mean() - mu) < 4 * se_mu / math.sqrt(reps)
    # β̂'s own scatter matches the Fisher standard error; χ-sampling error 1/√(2·400) = 3.5 %, seen −6 %.
    assert scale.std(ddof=1) == pytest.approx(se_beta, rel=0.15)


def test_standard_error_of_the_mean_is_sigma_over_root_n():
    """Normal σ = 3, n = 50, 4000 seeded ensembles.

    * The reported s/√n averages to σ/√n·c4 (c4 = 0.99495 for n = 50: E s = c4 σ); its mean over 4000
      ensembles carries 0.1/√4000 = 0.16 % sampling error: tolerance 1 % around c4·σ/√n (seen +0.1 %).
    * The actual scatter of the ensemble means is σ/√n within the χ-sampling error of a standard deviation
      from 4000 values (1/√8000 = 1.1 %): tolerance 4 % (seen −0.3 %).
    """
    sigma, n, reps = 3.0, 50, 4000
    rng = np.random.default_rng(31)
    table = {f"r{k}": rng.normal(12.0, sigma, n) for k in range(reps)}
    out = summarize(table)
    se = np.array([s.se_mean for s in out.values()])
    means = np.array([s.mean for s in out.values()])
    c4 = math.sqrt(2 / (n - 1)) * math.exp(math.lgamma(n / 2) - math.lgamma((n - 1) / 2))
    assert se.mean() == pytest.approx(c4 * sigma / math.sqrt(n), rel=0.01)
    assert means.std(ddof=1) == pytest.approx(sigma / math.sqrt(n), rel=0.04)


def test_percentile_standard_error_matches_the_asymptotic_closed_form_and_covers():
    """Normal samples, n = 1000, 1000 seeded ensembles; the true p99 is z = Φ⁻¹(0.99) = 2.326.

    * Asymptotically SE(p99) = √(p(1−p)/n)/φ(z) = 0.1181 (φ the normal density, known here).
      The mean of the Maritz–Jarrett estimates is within 5 % of it (seen +1.9 %).
    * The actual scatter of p99 over the ensembles is that figure within 8 % (χ-sampling error 2.2 %,
      plus the O(1/√(n(1−p))) skew of a tail quantile; seen −1.5 %).
    * The ±1.96 SE interval covers z in 91.8 % of ensembles (binomial error 0.7 %; the shortfall from 95 %
      is the skew of a quantile resting on ≈ 10 tail values); allowed 90 … 97.5 %.
    """
    n, reps, p = 1000, 1000, 0.99
    rng = np.random.default_rng(99)
    table = {f"r{k}": rng.standard_normal(n) for k in range(reps)}
    out = summarize(table)
    p99 = np.array([s.p99 for s in out.values()])
    se = np.array([s.se_p99 for s in out.values()])
    z = stats.norm.ppf(p)
    asymptotic = math.sqrt(p * (1 - p) / n) / stats.norm.pdf(z)
    assert se.mean() == pytest.approx(asymptotic, rel=0.05)
    assert p99.std(ddof=1) == pytest.approx(asymptotic, rel=0.08)
    assert 0.90 <= np.mean(np.abs(p99 - z) < 1.96 * se) <= 0.975


def test_weibull_plotting_position_is_the_expected_probability_of_each_order_statistic():
    """For uniform U, E[U_(i)] = i/(n+1) exactly, so the exceedance probability assigned to x_(i) is the
    mean of 1 − U_(i). 20 000 seeded ensembles of n = 9: standard error of each mean ≤ 0.29/√20000 = 0.002;
    tolerance 0.008."""
    rng = np.random.default_rng(3)
    u = np.sort(rng.random((20_000, 9)), axis=1)
    s = ensemble_statistics(u[0])
    np.testing.assert_allclose(s.exceedance_probabilities, 1 - u.mean(axis=0), atol=0.008)


# --- edge cases --------------------------------------------------------------------------------------


def test_no_values():
    for values in ([], [np.nan, np.nan]):
        s = ensemble_statistics(values)
        assert s.n == 0
        assert s.n_excluded == len(values)
        for name in SCALAR_STATISTICS[2:]:
            assert math.isnan(getattr(s, name))
        assert s.exceedance_values.size == 0
        assert s.exceedance_probabilities.size == 0
        assert math.isnan(s.gumbel.location)
        assert all(math.isnan(x) for x in s.gumbel.return_levels)


def test_one_value():
    s = ensemble_statistics([7.5])
    assert (s.n, s.mean, s.min, s.max, s.p50, s.p99) == (1, 7.5, 7.5, 7.5, 7.5, 7.5)
    assert math.isnan(s.std)
    assert math.isnan(s.se_mean)
    assert math.isnan(s.se_p99)
    assert math.isnan(s.gumbel.scale)
    assert s.exceedance_probabilities.tolist() == [0.5]


def test_constant_sample():
    s = ensemble_statistics([0.1] * 7)
    assert s.mean == 0.1
    assert s.std == 0.0
    assert s.se_mean == 0.0
    assert all(v == 0.0 for v in s.se_percentiles.values())
    assert s.p50 == s.p99 == s.p99_99 == s.min == s.max == 0.1
    assert (s.gumbel.location, s.gumbel.scale) == (0.1, 0.0)
    assert s.gumbel.return_levels == (0.1, 0.1, 0.1)


def test_non_finite_values_are_excluded_and_counted():
    x = [1.0, np.nan, 3.0, np.inf, 2.0, -np.inf, 4.0]
    s = ensemble_statistics(x)
    clean = ensemble_statistics([1.0, 2.0, 3.0, 4.0])
    assert (s.n, s.n_excluded) == (4, 3)
    assert dataclasses.replace(s, n_excluded=0).as_dict() == clean.as_dict()


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="shape"):
        ensemble_statistics(np.ones((3, 4)))
    with pytest.raises(ValueError, match="return periods"):
        ensemble_statistics([1.0, 2.0], return_periods=(1,))


def test_results_are_immutable_and_json_safe():
    s = ensemble_statistics([1.0, np.nan])
    assert isinstance(s, EnsembleStatistics)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.mean = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        s.exceedance_values[0] = 0.0
    d = s.as_dict()
    json.dumps(d, allow_nan=False)  # NaN is written as None
    assert d["std"] is None
    assert d["mean"] == 1.0
    assert set(d["gumbel"]["return_levels"]) == {"10", "100", "1000"}


# --- many quantities at once -------------------------------------------------------------------------


def test_summarize_equals_one_quantity_at_a_time_and_keeps_the_order():
    rng = np.random.default_rng(8)
    table = {
        "F1.peak": rng.gumbel(5e4, 3e3, 300),
        "A2.peak": np.where(rng.random(300) < 0.05, np.nan, rng.gumbel(4e4, 2e3, 300)),  # diverged runs
        "strain_energy": rng.lognormal(2.0, 0.3, 300),
        "single": [1.0],
        "constant": np.full(300, 2.0),
    }
    out = summarize(table)
    assert list(out) == list(table)
    for name, values in table.items():
        assert out[name].as_dict() == ensemble_statistics(values).as_dict()


def test_summarize_a_study_sized_table():
    """6 cases × 50 peak quantities × 1000 realizations in one call (its speed: bench/study.py)."""
    rng = np.random.default_rng(0)
    table = {f"case{c}/q{q}": rng.gumbel(1.0, 0.2, 1000) for c in range(6) for q in range(50)}
    out = summarize(table)
    assert len(out) == 300
