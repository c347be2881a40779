"""Levels over an ensemble (solver/environment/levels.py) against the definitions.

* P95/50 by Monte Carlo: 20,000 trials of n log-normal realizations (fixed seed); the computed limit
  must exceed the true 95th percentile in 50 % of the trials, within 3.5 binomial standard
  deviations (±1.24 %); the same at 90 % confidence. The naive m + 1.645 s, which ignores the
  uncertainty of m and s, fails the same check (so the check can fail).
* The tolerance factor against tabulated one-sided normal tolerance factors (NIST/SEMATECH
  e-Handbook of Statistical Methods §7.2.6.3; Natrella, Experimental Statistics, Table A-7),
  printed to 3 decimals: within 5e-4; for large n, k → z₀.₉₅ = 1.6449.
* P50 the geometric mean, the maximum envelope, the dB convention (10·log₁₀ for PSD, 20·log₁₀ for
  SRS ratios), all exact.
"""

import math

import numpy as np
import pytest
import scipy.stats

from solver.environment.levels import compare_db, environment_levels, tolerance_factor, tolerance_limit

TRIALS = 20_000


def lognormal_trials(n, mu=-2.0, sigma=0.3, seed=11):
    """n realizations (rows) of each of TRIALS trials (columns: the trials ride the frequency axis),
    and the population's true 95th percentile."""
    L = mu + sigma * np.random.default_rng(seed).standard_normal((n, TRIALS))
    return 10.0**L, 10.0 ** (mu + scipy.stats.norm.ppf(0.95) * sigma)


def within_binomial(fraction, p):
    return abs(fraction - p) <= 3.5 * math.sqrt(p * (1 - p) / TRIALS)


@pytest.mark.parametrize("n", [3, 10])
def test_p95_50_exceeds_the_true_95th_percentile_half_the_time(n):
    values, true_p95 = lognormal_trials(n)
    assert within_binomial(np.mean(tolerance_limit(values) >= true_p95), 0.50)
    assert within_binomial(np.mean(tolerance_limit(values, confidence=0.90) >= true_p95), 0.90)
    L = np.log10(values)
    naive = 10 ** (L.mean(axis=0) + scipy.stats.norm.ppf(0.95) * L.std(axis=0, ddof=1))
    assert not within_binomial(np.mean(naive >= true_p95), 0.50)


@pytest.mark.parametrize(
    ("n", "coverage", "confidence", "table"),
    [(5, 0.95, 0.95, 4.203), (10, 0.95, 0.95, 2.911), (20, 0.95, 0.95, 2.396), (10, 0.99, 0.95, 3.981)],
)
def test_tolerance_factor_against_the_tables(n, coverage, confidence, table):
    assert tolerance_factor(n, coverage, confidence) == pytest.approx(table, abs=5e-4)


def test_tolerance_factor_limits():
    assert tolerance_factor(100_000) == pytest.approx(scipy.stats.norm.ppf(0.95), abs=1e-3)
    assert tolerance_factor(10) > tolerance_factor(100) > scipy.stats.norm.ppf(0.95)
    with pytest.raises(ValueError, match="at least 2"):
        tolerance_factor(1)


def test_levels_of_a_small_ensemble():
    spectra = np.array([[1.0, 10.0], [4.0, 1000.0], [16.0, 100.0]])
    lv = environment_levels([10.0, 20.0], spectra)
    np.testing.assert_allclose(lv.p50, [4.0, 100.0], rtol=1e-14)  # the geometric mean, not the sample median
    np.testing.assert_array_equal(lv.maximum, [16.0, 1000.0])
    s = np.log10(spectra).std(axis=0, ddof=1)
    np.testing.assert_allclose(lv.p95_50, 10 ** (np.log10(lv.p50) + tolerance_factor(3) * s), rtol=1e-14)
    assert lv.realizations == 3 and lv.k == tolerance_factor(3)
    with pytest.raises(ValueError, match="realization 1, frequency index 0"):
        environment_levels([10.0, 20.0], [[1.0, 1.0], [0.0, 1.0]])


def test_compare_db_conventions():
    f = np.array([10.0, 20.0, 40.0, 80.0])
    ref = np.array([1.0, 1.0, 1.0, 1.0])
    test = np.array([2.0, 0.5, 1.0, 10.0])
    psd = compare_db(f, test, ref, [(5.0, 25.0), (30.0, 100.0), (200.0, 400.0)], "psd")
    assert psd[0].max_db == pytest.approx(10 * math.log10(2)) and psd[0].min_db == pytest.approx(-10 * math.log10(2))
    assert psd[0].points == 2 and psd[1].max_db == pytest.approx(10.0) and psd[1].min_db == 0.0
    assert psd[2].points == 0 and math.isnan(psd[2].max_db)
    srs = compare_db(f, test, ref, [(30.0, 100.0)], "srs")
    assert srs[0].max_db == pytest.approx(20.0)  # an amplitude ratio of 10 is 20 dB
    with pytest.raises(ValueError, match="'psd' or 'srs'"):
        compare_db(f, test, ref, [(5.0, 25.0)], "rms")
