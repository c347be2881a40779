"""``sledyne ride``: the spec, the JSON summary, the history CSV, and clear errors for bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cli.main import main
from solver.ride.spec import RideSpec, prepare
from solver.ride.synthetic import thesis_like_sled

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def spec_dir(tmp_path):
    (tmp_path / "sled.json").write_text(thesis_like_sled().model_dump_json())
    return tmp_path


def base_spec(**over):
    spec = {
        "modal_model": "sled.json",
        "slippers": {"stiffness": 9.6e5, "gap": 0.125},
        "velocity": 24000.0,
        "duration": 0.2,
        "profile": {"kind": "montecarlo", "vmax": 0.1, "seed": 3},
    }
    spec.update(over)
    return spec


def write(spec_dir, spec, name="ride.yaml"):
    p = spec_dir / name
    p.write_text(yaml.safe_dump(spec))
    return p


def test_json_summary_and_history_csv(spec_dir, capsys):
    path = write(spec_dir, base_spec())
    hist = spec_dir / "h.csv"
    assert main(["ride", str(path), "--json", "--history", str(hist)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    names = [s["slipper"] for s in summary["slippers"]]
    assert names == ["F1", "F2", "A1", "A2"]
    for s in summary["slippers"]:
        assert s["peak_force"] > 0
        assert 0 <= s["time"] <= 0.2
        assert set(s["accelerations"]) == {"z", "theta", "q1", "q2", "q3", "q4", "q5", "q6"}
    row = summary["table2"][0]
    assert row["unit"] == "in/s^2/1e5"
    first = summary["slippers"][0]
    assert row["z"] == pytest.approx(first["accelerations"]["z"] * 1e-5)
    assert summary["max_node_acceleration"]["unit"] == "in/s^2"
    assert summary["inertial"]
    assert "strain_energy" not in summary["inertial"][0]  # no FE model here
    with open(hist) as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[:4] == ["t [s]", "X [in]", "z [in]", "theta [rad]"]
    assert "z_ddot [in/s^2]" in header
    assert "F1_force [lbf]" in header
    assert "A2_rail [in]" in header
    assert any(h.startswith("F1_state [") for h in header)
    assert len(rows) - 1 == summary["history"]["rows"]
    assert all(len(r) == len(header) for r in rows[1:])


def test_text_report_names_table_2_and_the_notes(spec_dir, capsys):
    assert main(["ride", str(write(spec_dir, base_spec()))]) == 0
    out = capsys.readouterr().out
    assert "Table 2: accelerations at each slipper's peak, in/s^2/1e5" in out
    assert "largest mass-point acceleration" in out
    assert " g at t = " in out
    assert "note: slipper damping gives the rigid sled ζ =" in out


def test_ensemble_statistics(spec_dir, capsys):
    assert main(["ride", str(write(spec_dir, base_spec(realizations=3, duration=0.1))), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["realizations"] == 3
    assert len(summary["peak_forces"]) == 3
    assert len({tuple(r) for r in summary["peak_forces"]}) == 3  # independent rails
    assert [s["spawn_key"] for s in summary["seeds"]] == [[0], [1], [2]]


def test_the_bundled_example_spec_is_valid():
    spec = RideSpec.model_validate(yaml.safe_load((ROOT / "examples" / "thesis_baseline_ride.yaml").read_text()))
    assert spec.slippers.stiffness == 9.6e5
    assert spec.slippers.gap == 0.125
    assert spec.velocity == 24000.0


def test_schema_ride_is_json_schema():
    out = subprocess.run([sys.executable, "-m", "cli", "schema", "ride"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0
    schema = json.loads(out.stdout)
    assert {"slippers", "velocity", "duration", "profile"} <= set(schema["required"])
    methods = schema["properties"]["integrator"]["discriminator"]["mapping"]
    assert set(methods) == {"sledyne", "converged"}


def test_integrator_documents_old_and_new():
    """The integrator field is a union on ``method`` (SLEDYNE's when absent); the converged options
    that documents written before it carried under ``sledyne`` are accepted and dropped."""
    base = yaml.safe_load((ROOT / "examples" / "thesis_baseline_ride.yaml").read_text())
    base.pop("integrator")

    def integrator(doc=None):
        return RideSpec.model_validate(base if doc is None else dict(base, integrator=doc)).integrator

    assert integrator().model_dump() == {"method": "sledyne", "steps_per_station": 10.0}
    assert integrator({"steps_per_station": 20}).model_dump() == {"method": "sledyne", "steps_per_station": 20.0}
    stored = {"method": "sledyne", "steps_per_station": 10.0, "tolerance": 0.005, "max_refinements": 5}
    assert integrator(stored).model_dump() == {"method": "sledyne", "steps_per_station": 10.0}
    converged = integrator({"method": "converged", "tolerance": 0.01})
    assert (converged.tolerance, converged.max_refinements, converged.min_refinements) == (0.01, 5, 1)
    for bad in (
        {"method": "euler"},
        {"method": "sledyne", "min_refinements": 2},
        {"method": "converged", "tolerance": 0},
    ):
        with pytest.raises(ValueError, match="integrator"):
            integrator(bad)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"slippers": {"stiffness": 0.0, "gap": 0.125}}, "slippers.stiffness: Input should be greater than 0"),
        ({"slippers": {"stiffness": 9.6e5, "gap": -0.1}}, "slippers.gap: Input should be greater than or equal to 0"),
        (
            {"slippers": {"stiffness": 9.6e5, "gap": 0.1, "overrides": {"F1": {"stiffness": -5}}}},
            "slippers.overrides.F1.stiffness",
        ),
        ({"velocity": -1.0}, "velocity"),
        ({"duration": 0}, "duration: Input should be greater than 0"),
        ({"model": "deck.bdf"}, "give exactly one of `model`"),
    ],
)
def test_bad_specs_name_the_field(spec_dir, capsys, change, message):
    assert main(["ride", str(write(spec_dir, base_spec(**change)))]) == 2
    assert message in capsys.readouterr().err


def test_slipper_outside_the_model(spec_dir, capsys):
    sled = json.loads((spec_dir / "sled.json").read_text())
    sled["slippers"][0]["x"] = 500.0
    (spec_dir / "sled.json").write_text(json.dumps(sled))
    assert main(["ride", str(write(spec_dir, base_spec()))]) == 2
    assert "slippers.F1: station x = 500 lies outside the model's mass points [0, 130]" in capsys.readouterr().err


def test_mismatched_modal_model_arrays(spec_dir, capsys):
    sled = json.loads((spec_dir / "sled.json").read_text())
    sled["generalized_mass"] = sled["generalized_mass"][:5]
    (spec_dir / "sled.json").write_text(json.dumps(sled))
    assert main(["ride", str(write(spec_dir, base_spec()))]) == 2
    assert "generalized_mass has 5 entries but there are 6 modes" in capsys.readouterr().err


def test_non_positive_mass(spec_dir, capsys):
    sled = json.loads((spec_dir / "sled.json").read_text())
    sled["masses"][3] = 0.0
    (spec_dir / "sled.json").write_text(json.dumps(sled))
    assert main(["ride", str(write(spec_dir, base_spec()))]) == 2
    assert "masses.3" in capsys.readouterr().err


def test_inconsistent_generalized_mass(spec_dir, capsys):
    sled = json.loads((spec_dir / "sled.json").read_text())
    sled["generalized_mass"][0] = 1e-6
    (spec_dir / "sled.json").write_text(json.dumps(sled))
    assert main(["ride", str(write(spec_dir, base_spec()))]) == 2
    assert "generalized_mass: the mass matrix of eq. (10) is not positive definite: mode 1" in capsys.readouterr().err


def test_step_too_coarse_for_the_highest_mode(spec_dir, capsys):
    spec = base_spec(integrator={"steps_per_station": 0.5})
    assert main(["ride", str(write(spec_dir, spec))]) == 2
    err = capsys.readouterr().err
    assert "integrator.steps_per_station: the step h = " in err
    assert "stable for h·|λ| ≤ 0.89" in err


def test_profile_shorter_than_the_run(spec_dir):
    from solver.rail.profile import RailProfile
    from solver.ride.driver import simulate
    from solver.ride.errors import RideInputError

    prep = prepare(base_spec(), spec_dir)
    short = RailProfile("short", prep.profile.spacing, prep.profile.heights[:, :, :200], prep.profile.tracks)
    covered = f"{199 * prep.profile.spacing:g}"
    with pytest.raises(
        RideInputError, match=rf"^profile: the profile covers {covered} in of track but the run needs 4896 in"
    ):
        simulate(prep.system, short, velocity=prep.velocity, duration=0.2)


def test_unknown_override_slipper(spec_dir, capsys):
    sled = json.loads((spec_dir / "sled.json").read_text())
    sled["slippers"] = [s for s in sled["slippers"] if s["name"] != "A2"]
    (spec_dir / "sled.json").write_text(json.dumps(sled))
    spec = base_spec(slippers={"stiffness": 9.6e5, "gap": 0.1, "overrides": {"A2": {"gap": 0.2}}})
    assert main(["ride", str(write(spec_dir, spec))]) == 2
    assert "slippers.overrides.A2: the model has no slipper A2" in capsys.readouterr().err
