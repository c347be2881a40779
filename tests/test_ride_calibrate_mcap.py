"""The Monte Carlo adjusted profile (solver/ride/calibrate_mcap.py, docs/calibration.md): pomp's ``mcap``
against the closed forms of its fits, its coverage on noisy quadratic profiles against the raw profile
interval's, and a short ride calibration whose report carries it."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from scipy import stats

from cli.calibrate import _print
from solver.ride.calibrate import calibrate
from solver.ride.calibrate_mcap import loess_quadratic, mcap, tricube
from solver.ride.calibrate_stats import CHI2_1_95, profile_interval
from solver.ride.synthetic import thesis_like_sled

A_TRUE, THETA_TRUE = 50.0, 0.3  # log L = −a(θ − θ̂)²: SE_stat = 1/√(2a) = 0.1
GRID = np.linspace(-0.5, 1.1, 25)  # not centred on the truth


def noisy_profile(rng, sigma: float, center: float = THETA_TRUE) -> np.ndarray:
    return -A_TRUE * (GRID - center) ** 2 + rng.normal(0.0, sigma, GRID.size)


def test_an_exact_quadratic_gives_the_closed_form():
    """No noise: the maximizer is θ̂, SE_mc = 0, δ = χ²/2, the interval θ̂ ± √(χ²/(2a)) (10⁻¹⁰)."""
    m = mcap(-A_TRUE * (GRID - THETA_TRUE) ** 2 + 7.0, GRID)
    half = math.sqrt(CHI2_1_95 / (2 * A_TRUE))
    assert m["mle"] == pytest.approx(THETA_TRUE, abs=1e-10)
    assert m["quadratic_max"] == pytest.approx(THETA_TRUE, abs=1e-10)
    assert m["a"] == pytest.approx(A_TRUE, rel=1e-10) and m["b"] == pytest.approx(2 * A_TRUE * THETA_TRUE, rel=1e-10)
    assert m["se_mc"] < 1e-6 and m["delta"] == pytest.approx(CHI2_1_95 / 2, rel=1e-10)
    assert m["se_stat"] == pytest.approx(1 / math.sqrt(2 * A_TRUE), rel=1e-10)
    assert m["low"] == pytest.approx(THETA_TRUE - half, abs=1e-10)
    assert m["high"] == pytest.approx(THETA_TRUE + half, abs=1e-10)
    assert m["smoothed_max"] == pytest.approx(7.0, abs=1e-10)


def test_pomps_quadratic_and_cutoff_on_noisy_points():
    """pomp's mcap on a fixed noisy set: the weights (tricube over the points nearer than the
    trunc(0.75·n)-th distance from the grid maximizer), then the weighted quadratic fit by numpy's
    polyfit in θ (not the module's centred normal equations), its covariance scaled by the residual
    variance on the positive-weight points' df, and SE_mc, δ, b/(2a) from it (10⁻¹⁰)."""
    rng = np.random.default_rng(2017)
    ll = noisy_profile(rng, 2.0)
    m = mcap(ll, GRID)
    dist = np.abs(GRID - m["grid_mle"])
    included = dist < np.sort(dist)[int(0.75 * GRID.size) - 1]
    w = np.zeros_like(GRID)
    w[included] = (1 - (dist[included] / dist[included].max()) ** 3) ** 3
    keep = w > 0
    coef, cov = np.polyfit(GRID[keep], ll[keep], 2, w=np.sqrt(w[keep]), cov=True)
    a, b = -coef[0], coef[1]
    var_a, var_b, cov_ab = cov[0, 0], cov[1, 1], -cov[0, 1]
    se_mc2 = (var_b - 2 * (b / a) * cov_ab + (b / a) ** 2 * var_a) / (4 * a * a)
    assert m["quadratic_points"] == keep.sum()
    assert m["a"] == pytest.approx(a, rel=1e-10) and m["b"] == pytest.approx(b, rel=1e-10)
    assert m["quadratic_max"] == pytest.approx(b / (2 * a), rel=1e-10)
    assert m["se_mc"] ** 2 == pytest.approx(se_mc2, rel=1e-10)
    assert m["se_stat"] ** 2 == pytest.approx(1 / (2 * a), rel=1e-10)
    assert m["delta"] == pytest.approx(stats.chi2.ppf(0.95, 1) * (a * se_mc2 + 0.5), rel=1e-10)
    # the interval is where the smoothed curve is within δ of its maximum; pomp's grid answer brackets it
    assert m["grid_ci"][0] - 1.7 / 999 <= m["low"] <= m["grid_ci"][0]
    assert m["grid_ci"][1] <= m["high"] <= m["grid_ci"][1] + 1.7 / 999
    smooth = loess_quadratic(GRID, ll, [m["low"], m["mle"], m["high"]])
    assert smooth[1] - smooth[0] == pytest.approx(m["delta"], abs=1e-9)
    assert smooth[1] - smooth[2] == pytest.approx(m["delta"], abs=1e-9)


def test_loess_is_a_local_weighted_quadratic():
    """R's loess (degree 2, span 0.75) at a point: polyfit on the 18 nearest points, tricube weights."""
    rng = np.random.default_rng(5)
    ll = noisy_profile(rng, 2.0)
    for t in (-0.33, 0.3, 0.91):
        d = np.abs(GRID - t)
        h = np.sort(d)[int(0.75 * GRID.size) - 1]
        w = tricube(d, h)
        keep = w > 0
        expected = np.polyval(np.polyfit(GRID[keep] - t, ll[keep], 2, w=np.sqrt(w[keep])), 0.0)
        assert loess_quadratic(GRID, ll, [t])[0] == pytest.approx(expected, abs=1e-10)


DRAWS = 200
SIGMA_MC = 2.0  # Monte Carlo noise of each profile point's log L: larger than the threshold's 1.92


def coverage(seed: int = 11):
    """Noisy profiles of data sets drawn at a known θ: each data set's maximizer θ̂ ~ N(θ, 1/(2a))
    (the statistical error), each point's log L = −a(θ_i − θ̂)² + N(0, σ²) (the Monte Carlo error).
    Returns (MCAP covers θ, raw profile interval covers θ) over the draws."""
    rng = np.random.default_rng(seed)
    mc, raw = [], []
    for _ in range(DRAWS):
        center = rng.normal(THETA_TRUE, 1 / math.sqrt(2 * A_TRUE))
        ll = noisy_profile(rng, SIGMA_MC, center)
        m = mcap(ll, GRID, ngrid=200)
        mc.append(m["low"] <= THETA_TRUE <= m["high"])
        k = int(np.argmax(ll))
        iv = profile_interval(GRID, ll, GRID[k], ll[k])
        raw.append(iv["low"] <= THETA_TRUE <= iv["high"])
    return np.array(mc), np.array(raw)


def test_mcap_covers_about_95_percent_and_the_raw_interval_does_not():
    """200 draws: the MCAP's count is one a 95 % coverage gives with probability ≥ 0.1 % on either
    side (binomial); the raw profile interval, its threshold under the noise, covers far less."""
    mc, raw = coverage()
    k = int(mc.sum())
    assert stats.binom.cdf(k, DRAWS, 0.95) >= 1e-3 and stats.binom.sf(k - 1, DRAWS, 0.95) >= 1e-3, k
    assert raw.mean() < 0.75, raw.mean()
    assert raw.mean() < mc.mean() - 0.2


@pytest.fixture(scope="module")
def ride_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("mcap")
    (d / "sled.json").write_text(thesis_like_sled().model_dump_json())
    ride = {"modal_model": "sled.json", "slippers": {"stiffness": 9.6e5, "gap": 0.125}, "velocity": 24000.0,
            "duration": 0.1, "profile": {"kind": "montecarlo", "vmax": 0.08, "seed": 3}, "realizations": 8}  # fmt: skip
    obs = [{"quantity": "peak_force", "slipper": s, "value": 3.0e4} for s in ("F1", "F2", "A1", "A2")]
    spec = {"ride": ride, "parameters": [{"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"}],
            "observations": obs, "interval": "mcap",
            "optimizer": {"profile_points": 5, "xatol": 0.05, "mcap_points": 9}}  # fmt: skip
    return calibrate(spec, d, threads=1)


def test_a_ride_calibrations_report_carries_the_mcap(ride_report):
    r = ride_report
    p = r["parameters"][0]
    m = p["mcap"]
    assert r["interval_choice"] == "mcap" and r["interval_method"].startswith("Monte Carlo adjusted profile")
    assert p["estimate"] == m["estimate"] and p["interval"]["method"] == "mcap"
    assert p["interval"]["low"] <= p["estimate"] <= p["interval"]["high"]
    assert p["interval"]["threshold"] == pytest.approx(2 * m["delta"])
    assert m["delta"] >= CHI2_1_95 / 2 and m["se"] ** 2 == pytest.approx(m["se_stat"] ** 2 + m["se_mc"] ** 2)
    assert 0.02 <= m["window"][0] < m["window"][1] <= 0.3 and m["points"] >= 9
    # the raw profile's estimate and interval stay in the report, for comparison
    assert "low" in p["interval_profile"] and p["estimate_profile"] > 0
    # on the log scale: the MCAP's interval is the smoothed maximizer ± about z·SE in log V_max
    z = math.sqrt(stats.chi2.ppf(0.95, 1))
    width = math.log(p["interval"]["high"] / p["interval"]["low"])
    assert width == pytest.approx(2 * z * m["se"], rel=0.5)
    # the observations are ranked on the ensemble at the MCAP's estimate
    assert r["log_likelihood"] == pytest.approx(sum(o["log_density"] for o in r["observations"]), rel=1e-12)
    out = io.StringIO()
    import sys

    saved, sys.stdout = sys.stdout, out
    try:
        _print(r)
    finally:
        sys.stdout = saved
    text = out.getvalue()
    assert "MCAP on" in text and "raw profile: estimate" in text and "SE_mc" in text
