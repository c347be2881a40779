"""Ride calibration (solver/ride/calibrate.py, docs/calibration.md): synthetic recovery of a known V_max,
the profile-likelihood interval, the estimators against their definitions, common random numbers,
and bad input named by field (exit 2 from the CLI)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from scipy import stats

from cli.main import main
from solver.ride.calibrate import Calibration, CalibrationSpec, calibrate
from solver.ride.calibrate_stats import CHI2_1_95, dispersion, log_density, percentile_rank, profile_interval
from solver.ride.errors import RideInputError
from solver.ride.formulation import prepare_ride
from solver.ride.synthetic import thesis_like_sled

TRUE_VMAX = 0.08
SLIPPERS = ("F1", "F2", "A1", "A2")


@pytest.fixture(scope="module")
def sled_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("calibrate")
    (d / "sled.json").write_text(thesis_like_sled().model_dump_json())
    return d


def ride(**over):
    doc = {
        "modal_model": "sled.json",
        "slippers": {"stiffness": 9.6e5, "gap": 0.125},
        "velocity": 24000.0,
        "duration": 0.2,
        "profile": {"kind": "montecarlo", "vmax": TRUE_VMAX, "seed": 3},
        "realizations": 32,
    }
    return doc | over


def spec(observations, **over):
    doc = {
        "ride": ride(),
        "parameters": [{"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"}],
        "observations": observations,
    }
    return doc | over


def placeholders():
    return [{"quantity": q, "slipper": s, "value": 1.0} for q in ("peak_force", "zdd") for s in SLIPPERS]


@pytest.fixture(scope="module")
def synthetic_observations(sled_dir):
    """The ensemble's median of each slipper's peak force and |z̈| at V_max = 0.08 (the truth)."""
    cal = Calibration(CalibrationSpec.model_validate(spec(placeholders())), sled_dir, threads=1)
    samples = cal.evaluate([TRUE_VMAX])["samples"]
    return [o | {"value": float(np.median(x))} for o, x in zip(placeholders(), samples, strict=True)]


def test_synthetic_recovery_through_the_cli(sled_dir, synthetic_observations, capsys):
    """Observations made by the model at V_max = 0.08 are calibrated back to it within 5 %, and the
    95 % interval contains it, inside the bounds. At 32 rides the raw profile is rough (its interval
    is not contiguous), so interval: auto makes the headline the Monte Carlo adjusted profile's; the
    raw profile's interval stays in the report and contains the truth too."""
    path = sled_dir / "calibrate.yaml"
    path.write_text(yaml.safe_dump(spec(synthetic_observations)))
    assert main(["calibrate", str(path), "--json", "--threads", "1"]) == 0
    r = json.loads(capsys.readouterr().out)
    p = r["parameters"][0]
    assert p["path"] == "profile.vmax" and p["initial"] == TRUE_VMAX
    assert r["interval_choice"] == "auto"
    assert abs(p["estimate"] / TRUE_VMAX - 1) < 0.05 and abs(p["estimate_profile"] / TRUE_VMAX - 1) < 0.05
    for iv in (p["interval"], p["interval_profile"]):
        assert iv["low"] < TRUE_VMAX < iv["high"]
        assert not iv["low_at_bound"] and not iv["high_at_bound"]
        assert iv["low"] > 0.02 and iv["high"] < 0.3
    if p["mcap"] is not None:  # the rule of interval: auto (docs/calibration.md)
        assert not p["interval_profile"]["contiguous"] or p["interval"]["method"] == "mcap"
        assert p["estimate"] == p["mcap"]["estimate"] and p["interval"]["threshold"] >= CHI2_1_95
    # medians sit near the middle of the calibrated ensemble
    assert all(0.3 <= o["percentile"] <= 0.8 for o in r["observations"])
    assert r["uniformity"]["n"] == 8 and 0 <= r["uniformity"]["p_value"] <= 1
    assert r["rails"]["common"] and r["seed"] == 3 and r["realizations"] == 32
    # the raw interval's ends are where the profile crosses the χ²₁ threshold
    raw = p["interval_profile"]
    prof = r["profiles"][0]
    ll = np.interp(np.log([raw["low"], raw["high"]]), np.log(prof["values"]), prof["log_likelihood"])
    assert np.all(2 * (r["log_likelihood_profile"] - ll) == pytest.approx(CHI2_1_95, abs=0.6))
    assert raw["refined"] == ["low", "high"]
    # medians of the model's own ensemble scatter less than its rides: φ < 1, the dispersed interval is
    # the raw profile's own threshold (linearly interpolated, without the root finder)
    d = p["interval_dispersed"]
    assert d["dispersion"] < 1 and d["scale"] == 1.0
    assert d["low"] == pytest.approx(raw["low"], rel=0.02) and d["high"] == pytest.approx(raw["high"], rel=0.02)


def test_text_report(sled_dir, synthetic_observations, capsys):
    path = sled_dir / "calibrate_text.yaml"
    doc = spec(synthetic_observations[:4], optimizer={"profile_points": 5, "xatol": 0.01})
    path.write_text(yaml.safe_dump(doc))
    assert main(["calibrate", str(path), "--threads", "1"]) == 0
    out = capsys.readouterr().out
    assert "profile.vmax" in out and "Kolmogorov-Smirnov" in out and "peak_force F1" in out


def test_lognormal_estimator_is_its_definition():
    rng = np.random.default_rng(7)
    x = rng.lognormal(mean=1.0, sigma=0.3, size=4000)
    mu, s = np.log(x).mean(), np.log(x).std(ddof=1)
    for y in (1.5, math.e, 4.0, 9.0):
        expected = stats.lognorm.logpdf(y, s=s, scale=math.exp(mu))
        assert log_density(y, x, "lognormal") == pytest.approx(expected, rel=1e-12, abs=1e-12)
        if y < 5:  # in the bulk, near the true density the sample came from
            assert log_density(y, x, "lognormal") == pytest.approx(
                stats.lognorm.logpdf(y, s=0.3, scale=math.e), abs=0.05
            )


def test_robust_lognormal_is_its_definition_and_ignores_an_outlier():
    rng = np.random.default_rng(9)
    x = rng.lognormal(mean=1.0, sigma=0.3, size=20001)
    logs = np.log(x)
    q25, med, q75 = np.percentile(logs, [25, 50, 75])
    s = (q75 - q25) / (stats.norm.ppf(0.75) - stats.norm.ppf(0.25))
    for y in (1.5, math.e, 4.0):
        expected = stats.norm.logpdf(math.log(y), med, s) - math.log(y)
        assert log_density(y, x, "lognormal_robust") == pytest.approx(expected, rel=1e-12)
        if y < 3:  # in the bulk, near the true density (the IQR's σ has about 2.7× the variance of the std's)
            assert log_density(y, x, "lognormal_robust") == pytest.approx(
                stats.lognorm.logpdf(y, s=0.3, scale=math.e), abs=0.05
            )
    ride = x[:100]  # an ensemble of the thesis example's size
    bad = ride.copy()
    bad[0] = 1e-6  # one ride's |θ̈| near zero at its peak
    assert abs(log_density(4.0, bad, "lognormal_robust") - log_density(4.0, ride, "lognormal_robust")) < 0.05
    assert abs(log_density(4.0, bad, "lognormal") - log_density(4.0, ride, "lognormal")) > 0.5


def test_dispersion_is_the_mean_squared_z():
    """Observations at μ ± σ of the log of their ensembles give φ = 1; at μ ± 3σ, 9."""
    rng = np.random.default_rng(10)
    samples = [rng.lognormal(0.5, 0.4, 300), rng.lognormal(2.0, 0.2, 300)]
    mu = [np.log(x).mean() for x in samples]
    sd = [np.log(x).std(ddof=1) for x in samples]
    for k in (1.0, 3.0):
        ys = [math.exp(mu[0] + k * sd[0]), math.exp(mu[1] - k * sd[1])]
        assert dispersion(ys, samples) == pytest.approx(k * k, rel=1e-12)


def test_kde_estimator_is_its_definition():
    rng = np.random.default_rng(8)
    x = rng.lognormal(mean=0.0, sigma=0.5, size=500)
    logs = np.log(x)
    s = logs.std(ddof=1)
    iqr = np.subtract(*np.percentile(logs, [75, 25]))
    h = 0.9 * min(s, iqr / 1.34) * len(x) ** -0.2
    kde = stats.gaussian_kde(logs, bw_method=h / s)  # scipy's factor multiplies the sample's std (ddof 1)
    for y in (0.7, 1.0, 1.4):
        assert log_density(y, x, "kde") == pytest.approx(kde.logpdf(math.log(y))[0] - math.log(y), rel=1e-10)
        assert log_density(y, x, "kde") == pytest.approx(stats.lognorm.logpdf(y, s=0.5), abs=0.15)


def test_percentile_rank_is_the_mid_rank():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    assert percentile_rank(2.5, x) == 0.5
    assert percentile_rank(2.0, x) == 0.375
    assert percentile_rank(0.0, x) == 0.0 and percentile_rank(9.0, x) == 1.0


def test_profile_interval_of_a_gaussian_likelihood():
    """log L = −(v − 1)²/(2·0.1²): the interval is 1 ± 1.96·0.1 (linear interpolation on the grid)."""
    v = np.linspace(0.0, 2.0, 201)
    ll = -((v - 1.0) ** 2) / (2 * 0.1**2)
    iv = profile_interval(v, ll, 1.0, 0.0)
    half = math.sqrt(CHI2_1_95) * 0.1
    assert iv["low"] == pytest.approx(1 - half, abs=1e-3) and iv["high"] == pytest.approx(1 + half, abs=1e-3)
    assert not iv["low_at_bound"] and not iv["high_at_bound"]
    assert iv["contiguous"]
    rough = ll.copy()
    rough[(v > 1.05) & (v < 1.1)] -= 50.0  # a spike outside the threshold inside the region
    hull = profile_interval(v, rough, 1.0, 0.0)
    assert not hull["contiguous"] and hull["high"] == pytest.approx(1 + half, abs=1e-3)
    open_iv = profile_interval(v[v <= 1.1], ll[v <= 1.1], 1.0, 0.0)
    assert open_iv["high_at_bound"] and open_iv["high"] == pytest.approx(1.1)


def test_common_random_numbers(sled_dir):
    """Two candidates ride the same rail realizations: the same seeds, heights in proportion to V_max."""
    cal = Calibration(CalibrationSpec.model_validate(spec(placeholders())), sled_dir, threads=1)
    a, b = (prepare_ride(cal.document([v]), sled_dir).profile for v in (0.05, 0.1))
    assert [s.as_dict() for s in a.seeds] == [s.as_dict() for s in b.seeds]
    assert len(a.seeds) == 32 and len({tuple(s.spawn_key) for s in a.seeds}) == 32
    np.testing.assert_allclose(b.heights, 2.0 * a.heights, rtol=1e-12, atol=0)
    cal.evaluate([0.05])
    cal.evaluate([0.1])  # raises if its ensemble's seeds differ from the first candidate's
    assert cal.reference_seeds[0] == (3, (0,))


def test_the_calibration_seed_overrides_the_rides(sled_dir):
    cal = Calibration(CalibrationSpec.model_validate(spec(placeholders(), seed=11)), sled_dir, threads=1)
    assert cal.seed == 11 and prepare_ride(cal.document([0.05]), sled_dir).profile.seeds[0].entropy == 11


def test_a_path_left_to_its_default_keeps_its_model(sled_dir):
    doc = spec(placeholders(), parameters=[{"path": "slippers.damping.bounce_ratio", "bounds": [0.01, 0.1]}])
    cal = Calibration(CalibrationSpec.model_validate(doc), sled_dir, threads=1)
    assert cal.initial == [0.03]
    d = cal.document([0.05])["slippers"]["damping"]
    assert d["kind"] == "appendix_a" and d["bounce_ratio"] == 0.05


def test_two_parameters_by_differential_evolution(sled_dir, synthetic_observations):
    doc = spec(
        synthetic_observations,
        parameters=[
            {"path": "profile.vmax", "bounds": [0.04, 0.16], "scale": "log"},
            {"path": "modal_damping", "bounds": [0.01, 0.05]},
        ],
        optimizer={"popsize": 2, "maxiter": 2, "profile_points": 3, "xatol": 0.05},
    )
    doc["ride"]["realizations"] = 8
    r = calibrate(doc, sled_dir, threads=1)
    for p in r["parameters"]:
        lo, hi = p["bounds"]
        assert lo <= p["interval"]["low"] <= p["estimate"] <= p["interval"]["high"] <= hi
    assert "re-optimized" in r["interval_method"]


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"parameters": [{"path": "profile.vmaxx", "bounds": [0.01, 0.2]}]}, "parameters[0].path", "profile.vmaxx"),
        ({"parameters": [{"path": "slippers.grids", "bounds": [0.01, 0.2]}]}, "parameters[0].path", "not a number"),
        ({"parameters": [{"path": "profile.vmax", "bounds": [-0.1, 0.2]}]}, "parameters[0].bounds", "refuses"),
        ({"observations": [{"quantity": "zdd", "slipper": "B7", "value": 1.0}]}, "observations[0].slipper", "B7"),
    ],
)
def test_bad_input_names_the_field(sled_dir, change, field, words):
    with pytest.raises(RideInputError) as err:
        Calibration(CalibrationSpec.model_validate(spec(placeholders()) | change), sled_dir)
    assert err.value.field == field and words in str(err.value)


def test_cli_bad_path_exits_2_naming_it(sled_dir, capsys):
    path = sled_dir / "bad.yaml"
    doc = spec(placeholders(), parameters=[{"path": "slippers.stifness", "bounds": [1e5, 1e6]}])
    path.write_text(yaml.safe_dump(doc))
    assert main(["calibrate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "parameters[0].path" in err and "slippers.stifness" in err and "Traceback" not in err
    path.write_text(yaml.safe_dump(spec(placeholders(), parameters=[{"path": "profile.vmax", "bounds": [0.2, 0.1]}])))
    assert main(["calibrate", str(path)]) == 2
    assert "parameters.0" in capsys.readouterr().err
    doc = spec(placeholders())
    doc["ride"]["realizations"] = 2
    path.write_text(yaml.safe_dump(doc))
    assert main(["calibrate", str(path)]) == 2
    assert "ride.realizations" in capsys.readouterr().err
