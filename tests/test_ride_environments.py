"""Payload environments of a ride: recovery at full rate, one realization alone and in an ensemble,
a test record compared band by band, refusals naming the field.

- Planar: the recovered mass-point acceleration's largest |a| is the ride observer's own largest
  mass-point acceleration (tracked at every step in the compiled kernel) to 1e-12.
- 3-D: a grid's recovered acceleration T η̈, integrated over the full-rate history by the
  trapezoid rule, against its velocity T η̇ from the integrator's own η̇ (tolerance stated below).
- An ensemble's spectra of realization r are those of r ridden alone (the ride and the SRS bit
  for bit, the PSD to 1e-13: a stack's FFTs round differently): chunks and lanes change nothing.
- A test record made of realization 0's own channel, compared with the ensemble's P95/50: each
  band's dB margin is 20·log10 of the two spectra's ratio, computed here from the arrays.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli.main import main
from solver.environment.psd import WelchSettings
from solver.ride.environments import Channel, EnvironmentSettings, recover, ride_environments, spectra
from solver.ride.errors import RideInputError
from solver.ride.formulation import prepare_ride

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = EnvironmentSettings(WelchSettings(resolution=50.0), f_min=50.0)


def _thesis(realizations: int = 3, duration: float = 0.3) -> dict:
    spec = yaml.safe_load((ROOT / "examples" / "thesis_baseline_ride.yaml").read_text())
    return spec | {"model": str(ROOT / "examples" / spec["model"]), "realizations": realizations,
                   "duration": duration}  # fmt: skip


SPATIAL = {
    "model": str(ROOT / "examples" / "mx_forebody_a.bdf"),
    "formulation": "complete",
    "modes": 8,
    "slippers": {
        "grids": {"F1": 61, "F2": 63, "A1": 11, "A2": 13},
        "stiffness": 9.6e5,
        "gap": 0.125,
        "lateral": {"stiffness": 4.8e5, "gap": 0.125, "damping": 40.0},
    },
    "velocity": 24000.0,
    "duration": 0.1,
    "seed": 1980,
    "profile": {"kind": "montecarlo", "vmax": 0.1, "correlation": "slipper"},
}  # fmt: skip  (tests/test_study_spatial.py's sled: its compiled kernel serves both)


@pytest.fixture(scope="module")
def thesis():
    return prepare_ride(_thesis())


def test_a_mass_points_recovered_peak_is_the_rides_own(thesis):
    from solver.ride.driver import ride

    result = ride(thesis.system, thesis.profile, history_every=1, **thesis.ride_kwargs())
    node = result.node_max
    grid = thesis.modal.grids[int(node["node"])]
    a = recover(thesis, result.history, [Channel(grid, "z")])[:, 0]
    assert abs(np.abs(a).max() - node["value"]) <= 1e-12 * node["value"]


def test_an_ensembles_spectra_are_each_realizations_alone(thesis):
    from solver.ride.driver import ride

    channels = [Channel(thesis.modal.grids[0]), Channel(thesis.modal.grids[-1])]
    env = ride_environments(thesis, channels, SETTINGS)
    assert env.realizations == [0, 1, 2]
    g = thesis.system.units.gravity
    for r in env.realizations:
        alone = ride(thesis.system, thesis.profile, realization=r, history_every=1, **thesis.ride_kwargs())
        s = spectra(recover(thesis, alone.history, channels).T / g, env.sample_rate, SETTINGS)
        np.testing.assert_array_equal(s.srs_positive, env.spectra.srs_positive[r])
        # the FFTs of a stack are not taken in the order of one record's: round-off only
        np.testing.assert_allclose(s.psd, env.spectra.psd[r], rtol=1e-13, atol=0)
        np.testing.assert_array_equal(s.peak, env.spectra.peak[r])
    assert env.sample_rate == 1.0 / alone.integration.step
    levels = env.levels("srs")[channels[0].name]
    assert np.all(levels.p50 <= levels.maximum) and np.all(levels.p95_50 >= levels.p50)


def test_a_3d_grids_acceleration_integrates_to_its_velocity():
    from scipy.integrate import cumulative_trapezoid

    from solver.ride.spatial.ride import ride

    prep = prepare_ride(SPATIAL)
    _, hist = ride(prep.system, prep.profile, history_every=1, **prep.ride_kwargs())
    for grid in (61, 95):  # a slipper's grid and one on the payload deck
        rows = [6 * list(prep.system.grids).index(grid) + d for d in range(3)]
        v = hist.eta_dot @ prep.system.basis[rows].T  # T η̇, from the integrator's own η̇
        a = recover(prep, hist, [Channel(grid, d) for d in "xyz"])
        integrated = v[0] + cumulative_trapezoid(a, hist.t, axis=0, initial=0)
        # The acceleration jumps where a contact's damper engages, so the trapezoid rule errs by
        # O(h) at each jump and these add up: 0.3–2.0 % of the largest |v| at 10 steps a station,
        # 0.03–0.4 % at 40 (measured). A wrong row or unit would be off by O(1).
        err = np.abs(integrated - v).max(axis=0) / np.abs(v).max(axis=0)
        assert np.all(err < 0.025), (grid, err)


def test_channels_the_ride_cannot_recover_are_refused_naming_the_field(thesis):
    with pytest.raises(RideInputError) as exc:
        ride_environments(thesis, [Channel(thesis.modal.grids[0], "y")], SETTINGS)
    assert exc.value.field == "environment.directions"
    with pytest.raises(RideInputError) as exc:
        ride_environments(thesis, [Channel(999999, "z")], SETTINGS)
    assert exc.value.field == "environment.grids"
    assert "mass points" in str(exc.value)


def test_the_cli_compares_a_test_record_band_by_band(tmp_path, capsys, thesis):
    spec = tmp_path / "ride.yaml"
    spec.write_text(yaml.safe_dump(_thesis()))
    grid = thesis.modal.grids[0]
    env = ride_environments(thesis, [Channel(grid)], SETTINGS)
    # The test record: realization 0's own channel, written as an accelerometer CSV in g.
    from solver.ride.driver import ride

    alone = ride(thesis.system, thesis.profile, history_every=1, **thesis.ride_kwargs())
    a = recover(thesis, alone.history, [Channel(grid)])[:, 0] / thesis.system.units.gravity
    record = tmp_path / "test.csv"
    np.savetxt(record, np.column_stack([alone.history.t, a]), delimiter=",", header="t,acc", comments="", fmt="%.17g")
    args = ["environment", str(spec), "--grids", str(grid), "--resolution", "50", "--fmin", "50", "--json",
            "--test", str(record), "--column", "acc", "--out", str(tmp_path / "levels")]  # fmt: skip
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    ch = out["channels"][f"{grid}.z"]
    assert out["realizations"] == [0, 1, 2] and ch["grms"]["median"] > 0
    np.testing.assert_allclose(ch["srs"]["p95_50"], env.levels("srs")[f"{grid}.z"].p95_50, rtol=1e-12)
    test = out["test"]
    np.testing.assert_allclose(test["srs_maximax"], env.spectra.srs_maximax[0, 0], rtol=1e-9)
    f = np.asarray(ch["srs"]["frequency_hz"])
    db = 20 * np.log10(env.spectra.srs_maximax[0, 0] / np.asarray(ch["srs"]["p95_50"]))
    for band in test["srs_margin"]:
        inside = (f >= band["lo_hz"]) & (f <= band["hi_hz"])
        if inside.any():
            assert band["max_db"] == pytest.approx(db[inside].max(), abs=1e-6)
    assert (tmp_path / "levels" / f"{grid}.z_srs.csv").exists()


def test_the_cli_refuses_a_direction_the_planar_ride_has_not(tmp_path, capsys, thesis):
    spec = tmp_path / "ride.yaml"
    spec.write_text(yaml.safe_dump(_thesis(realizations=1)))
    assert main(["environment", str(spec), "--grids", str(thesis.modal.grids[0]), "--directions", "y"]) == 2
    assert "environment.directions" in capsys.readouterr().err
