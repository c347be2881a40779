"""The CLI contract other tools rely on: ``sledyne modes|static MODEL --json`` and ``schema model``."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from solver.fe.generate import rectangular_plate
from solver.fe.modal import solve_modes
from solver.fe.model import StructuralModel
from solver.fe.participation import direction_fractions

PEERS = Path(__file__).resolve().parent / "data" / "nastran95"


def sledyne(*args):
    return subprocess.run([sys.executable, "-m", "cli", *map(str, args)], capture_output=True, text=True)


def test_modes_json_of_a_deck_uses_its_own_spc_and_method():
    proc = sledyne("modes", PEERS / "d03011a.inp", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)  # the whole of stdout is one JSON object
    assert set(out) == {"frequencies_hz", "generalized_mass", "vertical_participation"}
    np.testing.assert_allclose(out["frequencies_hz"], [0.9055634, 2.263364, 4.532870], rtol=1e-5)
    # NASTRAN's MAX normalization of the (1,1) mode of the half plate: M = ¼ (ρt + NSM)·area.
    assert out["generalized_mass"][0] == pytest.approx(0.25 * (200.0 * 1.0 + 6.04393) * 10 * 20, rel=1e-6)
    assert out["vertical_participation"] == pytest.approx([1.0, 1.0, 1.0])


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_native_model_files_give_the_same_modes_as_the_library(tmp_path, suffix):
    model = rectangular_plate(6, 4, 3.0, 2.0, 0.05, E=70e9, nu=0.33, rho=2700, clamped_edges="x0", in_plane_fixed=False)
    data = model.model_dump(mode="json", exclude_defaults=True)
    path = tmp_path / f"plate{suffix}"
    path.write_text(yaml.safe_dump(data) if suffix == ".yaml" else json.dumps(data))
    out = json.loads(sledyne("modes", path, "--modes", 5, "--json").stdout)
    expected = solve_modes(model, 5)
    np.testing.assert_allclose(out["frequencies_hz"], expected.frequencies_hz, rtol=1e-12)
    np.testing.assert_allclose(out["vertical_participation"], direction_fractions(expected)[:, 2], rtol=1e-12)


def test_static_json_of_the_delta_wing():
    out = json.loads(sledyne("static", PEERS / "d01011a.inp", "--json").stdout)
    assert set(out) == {"displacements", "strain_energy"}
    assert out["displacements"]["16"][2] == pytest.approx(-4.237940e-01, rel=1e-5)
    assert out["strain_energy"] == pytest.approx(0.5 * 500 * 4.237940e-01, rel=1e-5)
    assert len(out["displacements"]) == 48
    assert all(len(v) == 6 for v in out["displacements"].values())


def test_schema_model_is_the_json_schema_of_the_native_format():
    schema = json.loads(sledyne("schema", "model").stdout)
    assert schema == StructuralModel.model_json_schema()


def test_invalid_native_model_names_the_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        yaml.safe_dump({"grids": [{"id": 1, "xyz": [0, 0, 0]}], "rods": [{"id": 1, "pid": 1, "grids": [1, "x"]}]})
    )
    proc = sledyne("modes", path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "rods.0.grids.1" in proc.stderr
