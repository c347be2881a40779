"""Ride calibration's observations beyond a slipper's peaks (solver/ride/calibrate_observe.py) and its
ride cases: strain energy against a static solve, environment levels against the environment
pipeline and a sine's closed forms, cases against rides of their own, bad input named by field."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from study_support import small_study

from cli.main import main
from solver.environment.psd import WelchSettings
from solver.fe.modal_model import slipper_constraints
from solver.fe.static import solve_static
from solver.ride.calibrate import Calibration, calibrate
from solver.ride.environments import Channel, EnvironmentSettings, ride_environments
from solver.ride.errors import RideInputError
from solver.ride.formulation import prepare_ride, run

VMAX = 0.08
GRID = 21  # a mass point of the bundled deck
STIFFNESS = {"k48": 4.8e5, "k192": 1.92e6}


def bundled_ride(realizations: int = 8) -> dict:
    doc = small_study()["base"] | {"realizations": realizations, "seed": 5}
    doc["profile"] = doc["profile"] | {"vmax": VMAX}
    return doc


def cases() -> list[dict]:
    return [{"name": n, "ride": {"slippers": {"stiffness": k}}} for n, k in STIFFNESS.items()]


def spec(observations, **over) -> dict:
    doc = {
        "ride": bundled_ride(),
        "parameters": [{"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"}],
        "observations": observations,
    }
    return doc | over


def placeholders(quantities=("zdd", "strain_energy")) -> list[dict]:
    return [
        {"quantity": q, "slipper": s, "case": c, "value": 1.0}
        for c in STIFFNESS
        for q in quantities
        for s in ("F1", "A2")
    ]


def test_cases_ride_their_overrides_on_the_same_rails_and_strain_energy_is_a_static_solve():
    """Each case's values are those of the ride spec with its override, ridden alone on the same seed;
    every case rides the same rails; the strain energy is solve_static's for eq. (41)'s loads."""
    cal = Calibration(spec(placeholders(), cases=cases()), ".", threads=1)
    rec = cal.evaluate([VMAX])
    assert [c.name for c in cal.cases_used] == ["k48", "k192"]
    for name, k in STIFFNESS.items():
        doc = bundled_ride() | {"slippers": bundled_ride()["slippers"] | {"stiffness": k}}
        prep, ens = run(doc, ".", history=False, threads=1)
        assert [s.as_dict() for s in prep.profile.seeds] == [s.as_dict() for s in cal.cases[0].prepared.profile.seeds]
        system, modal, model = prep.system, prep.modal, prep.structural_model
        for j, o in enumerate(cal.spec.observations):
            if o.case != name:
                continue
            s = list(ens.slipper_names).index(o.slipper)
            x = rec["samples"][j]
            if o.quantity == "zdd":
                np.testing.assert_array_equal(x, np.abs(ens.peak_acc[:, s, 0]))
                continue
            for r in range(3):
                P = -system.masses * (system.node_matrix @ ens.peak_acc[r, s])
                loads = np.zeros((len(model.grids), 6))
                for g, p in zip(modal.grids, P, strict=True):
                    loads[model.grid_index[g], 2] += p
                st = solve_static(model, loads, constrained=slipper_constraints(prep.slipper_grids))
                assert x[r] == pytest.approx(st.total_strain_energy, rel=1e-9), (name, o.slipper, r)
    # the stiffer slippers give other peaks on the same rails
    assert not np.allclose(rec["samples"][0], rec["samples"][4])


def test_synthetic_recovery_over_cases_with_strain_energy():
    """Medians of the model's own z̈ and strain energy at two stiffnesses, V_max = 0.08, are calibrated
    back to within 10 %, the interval containing the truth; progress reports every evaluation."""
    cal = Calibration(spec(placeholders(), cases=cases()) | {"ride": bundled_ride(16)}, ".", threads=1)
    samples = cal.evaluate([VMAX])["samples"]
    observations = [o | {"value": float(np.median(x))} for o, x in zip(placeholders(), samples, strict=True)]
    seen = []
    doc = spec(observations, cases=cases(), ride=bundled_ride(16), optimizer={"profile_points": 9, "xatol": 0.005})
    r = calibrate(doc, ".", threads=1, progress=seen.append)
    p = r["parameters"][0]
    assert abs(p["estimate"] / VMAX - 1) < 0.10
    assert p["interval"]["low"] < VMAX < p["interval"]["high"]
    assert [c["name"] for c in r["cases"]] == ["k48", "k192"] and r["rides_per_evaluation"] == 32
    assert [o["case"] for o in r["observations"]] == [o["case"] for o in observations]
    assert len(seen) == r["evaluations"] and seen[-1]["evaluations"] == r["evaluations"]
    assert {e["stage"] for e in seen} == {"search", "profile"}
    assert all(math.isfinite(e["log_likelihood"]) for e in seen)


def test_environment_levels_are_the_environment_pipelines():
    """grms in a 1/3-octave band and the SRS at one of its natural frequencies equal what
    ``sledyne environment``'s pipeline gives for the same grid, settings and rides."""
    settings = EnvironmentSettings(WelchSettings(50.0, None, 0.5, "hann"), q=10.0, f_min=100.0, f_max=2000.0)
    env = ride_environments(prepare_ride(bundled_ride(), "."), [Channel(GRID, "z")], settings, threads=1)
    band = env.spectra.bands[4]
    fn = float(env.spectra.srs_frequency[20])
    observations = [
        {"quantity": "grms", "grid": GRID, "band_hz": [band.lo, band.hi], "value": 1.0},
        {"quantity": "srs", "grid": GRID, "frequency_hz": fn, "value": 1.0},
    ]
    doc = spec(observations, environment={"resolution_hz": 50.0, "q": 10.0})
    rec = Calibration(doc, ".", threads=1).evaluate([VMAX])
    np.testing.assert_allclose(rec["samples"][0], env.spectra.band_rms[:, 0, 4], rtol=1e-12)
    np.testing.assert_allclose(rec["samples"][1], env.spectra.srs_maximax[:, 0, 20], rtol=1e-12)
    assert len(rec["samples"][0]) == 8 and np.all(rec["samples"][0] > 0)


def test_a_test_records_levels_are_a_sines_closed_forms(tmp_path):
    """A 3 g sine at 200 Hz: its rms in [100, 400] Hz is 3/√2 g (Hann leakage stays inside the band;
    1 %), its SRS at 200 Hz with Q = 10 is the resonant gain √(1 + (2ζ)²)/(2ζ) · 3 g (steady state
    after 2 s, ζω = 63/s; sampled at 50 f_n the peak is low by < 0.2 %; 1 %)."""
    fs, f0, amplitude = 10_000.0, 200.0, 3.0
    t = np.arange(int(2.0 * fs)) / fs
    (tmp_path / "test.csv").write_text("t,acc\n" + "\n".join(f"{a:.9f},{b:.9f}" for a, b in zip(t, amplitude * np.sin(2 * np.pi * f0 * t), strict=True)))  # fmt: skip
    record = {"file": "test.csv", "column": "acc", "unit": "g"}
    observations = [
        {"quantity": "grms", "grid": GRID, "band_hz": [100.0, 400.0], "record": record},
        {"quantity": "srs", "grid": GRID, "frequency_hz": f0, "record": record},
    ]
    cal = Calibration(spec(observations), tmp_path, threads=1)
    (grms, source), (srs, _) = cal.observed
    assert grms == pytest.approx(amplitude / math.sqrt(2), rel=0.01)
    zeta = 1 / 20
    assert srs == pytest.approx(amplitude * math.sqrt(1 + (2 * zeta) ** 2) / (2 * zeta), rel=0.01)
    assert source["sample_rate_hz"] == pytest.approx(fs) and source["column"] == "acc"


@pytest.mark.parametrize(
    ("observation", "field", "words"),
    [
        ({"quantity": "zdd", "value": 1.0}, "observations[0].slipper", "needs the slipper"),
        ({"quantity": "zdd", "slipper": "B7", "value": 1.0}, "observations[0].slipper", "B7"),
        ({"quantity": "grms", "band_hz": [10, 100], "value": 1.0}, "observations[0].grid", "needs the grid"),
        ({"quantity": "srs", "grid": 999999, "frequency_hz": 100, "value": 1.0}, "observations[0].grid", "999999"),
        ({"quantity": "srs", "grid": GRID, "value": 1.0}, "observations[0].frequency_hz", "natural frequency"),
        (
            {"quantity": "srs", "grid": GRID, "frequency_hz": 2e4, "value": 1.0},
            "observations[0].frequency_hz",
            "Nyquist",
        ),
        ({"quantity": "grms", "grid": GRID, "value": 1.0}, "observations[0].band_hz", "band"),
        ({"quantity": "grms", "grid": GRID, "band_hz": [10, 100]}, "observations[0].value", "value or a test record"),
        ({"quantity": "zdd", "slipper": "F1", "grid": GRID, "value": 1.0}, "observations[0].grid", "takes no grid"),
        (
            {"quantity": "srs", "slipper": "F1", "grid": GRID, "frequency_hz": 1e2, "value": 1},
            "observations[0].slipper",
            "at a grid",
        ),
        ({"quantity": "zdd", "slipper": "F1", "case": "k48", "value": 1.0}, "observations[0].case", "no cases"),
        ({"quantity": "zddd", "slipper": "F1", "value": 1.0}, "observations[0].quantity", "zdd"),
        (
            {"quantity": "grms", "grid": GRID, "band_hz": [1, 9], "record": {"file": "none.csv", "column": "a"}},
            "observations[0].record",
            "none.csv",
        ),
    ],
)
def test_bad_observations_name_the_field(observation, field, words):
    with pytest.raises(RideInputError) as err:
        Calibration(spec([observation]), ".")
    assert err.value.field == field and words in str(err.value)


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"parameters": [{"path": "profile.vmax", "bounds": [0.2, 0.3]}]}, "parameters[0].bounds", "exclude the start"),
        (
            {"parameters": [{"path": "profile.vmax", "bounds": [0.01, 0.05], "start": 0.06}]},
            "parameters[0].start",
            "outside",
        ),
        ({"cases": [{"name": "a", "ride": {"profile": {"vmax": 0.1}}}]}, "cases[0].ride.profile.vmax", "varies"),
        ({"cases": [{"name": "a", "ride": {"seed": 3}}]}, "cases[0].ride.seed", "rails"),
        (
            {"cases": [{"name": "a", "ride": {"slippers": {"stifness": 3.0}}}]},
            "cases[0].ride.slippers.stifness",
            "Extra",
        ),
        ({"cases": [{"name": "a"}, {"name": "a"}]}, "cases[1].name", "two cases"),
        ({"cases": [{"name": "a"}]}, "observations[0].case", "None"),
        ({"parameters": [{"path": "profile.vmax", "bounds": [0.2, 0.1]}]}, "parameters[0]", "low < high"),
    ],
)
def test_bad_cases_and_bounds_name_the_field(change, field, words):
    with pytest.raises(RideInputError) as err:
        Calibration(spec([{"quantity": "zdd", "slipper": "F1", "value": 1.0}]) | change, ".")
    assert err.value.field == field and words in str(err.value)


def test_strain_energy_needs_the_fe_model(tmp_path):
    from solver.ride.synthetic import thesis_like_sled

    (tmp_path / "sled.json").write_text(thesis_like_sled().model_dump_json())
    ride = {"modal_model": "sled.json", "slippers": {"stiffness": 9.6e5, "gap": 0.125}, "velocity": 24000.0,
            "duration": 0.05, "profile": {"kind": "montecarlo", "vmax": VMAX, "seed": 3}, "realizations": 8}  # fmt: skip
    with pytest.raises(RideInputError) as err:
        Calibration(spec([{"quantity": "strain_energy", "slipper": "F1", "value": 1.0}], ride=ride), tmp_path)
    assert err.value.field == "observations[0].quantity" and "FE model" in str(err.value)


def test_cli_refuses_an_unknown_quantity_with_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(spec([{"quantity": "jerk", "slipper": "F1", "value": 1.0}])))
    assert main(["calibrate", str(path), "--json"]) == 2
    err = capsys.readouterr().err
    assert "observations.0.quantity" in err and "Traceback" not in err
    path.write_text(yaml.safe_dump(spec([{"quantity": "srs", "grid": 424242, "frequency_hz": 100, "value": 1.0}])))
    assert main(["calibrate", str(path), "--json"]) == 2
    assert "observations[0].grid" in capsys.readouterr().err
