"""Model updating (issue 16, docs/model-updating.md): sensitivities against central finite differences of
the FE eigenvalues, recovery of known factors, bounds, pairing, the deck written and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fe_models import E_AL, G_AL, RHO_AL

from cli.main import main
from solver.fe.bdf import read_bdf
from solver.fe.errors import ModelError
from solver.fe.io import load_model
from solver.fe.modal import solve_modes
from solver.fe.model import (
    Bar,
    BarProperty,
    CaseControl,
    ConcentratedMass,
    Grid,
    Material,
    Shell,
    ShellProperty,
    SpcEntry,
    StructuralModel,
)
from solver.fe.sensitivity import (
    Parameter,
    apply_factors,
    eigenvalue_sensitivities,
    mac,
    mac_gradient,
    matrix_derivatives,
    shape_sensitivities,
)
from solver.fe.update import UpdateSpec, update_model

ROOT = Path(__file__).resolve().parents[1]
SLED = ROOT / "examples" / "mx_forebody_a.bdf"
FD_STEP = 1e-4  # central difference of the eigenvalues: O(h²) ≈ 1e-8 relative


def two_material_beam(n: int = 8, length: float = 40.0) -> StructuralModel:
    """A cantilever of CBARs along x, the root half MAT1 1, the tip half MAT1 2, a CONM2 at the tip;
    I1 ≠ I2 so no two bending modes coincide."""
    grids = [Grid(id=i + 1, xyz=(length * i / n, 0.0, 0.0)) for i in range(n + 1)]
    bars = [Bar(id=i + 1, pid=1 if i < n // 2 else 2, grids=(i + 1, i + 2), v=(0.0, 1.0, 0.0)) for i in range(n)]
    return StructuralModel(
        grids=grids,
        materials=[Material(id=1, E=E_AL, G=G_AL, rho=RHO_AL), Material(id=2, E=E_AL, G=G_AL, rho=RHO_AL)],
        bar_properties=[
            BarProperty(id=1, mid=1, A=1.0, I1=0.083, I2=0.21, J=0.1),
            BarProperty(id=2, mid=2, A=1.0, I1=0.083, I2=0.21, J=0.1),
        ],
        bars=bars,
        masses=[ConcentratedMass(id=1, grid=n + 1, mass=2.0e-3)],
        spc_sets={1: [SpcEntry(grid=1, components="123456")]},
        case=CaseControl(spc=1),
    )


def cantilever_plate(nx: int = 4, ny: int = 2) -> StructuralModel:
    """CQUAD4 plate 8 × 2 in clamped at x = 0: the root half MITC4 (MID3 given), the tip half DKQ
    (shear-rigid), a CONM2 at a tip corner."""
    gid = {}
    grids = []
    for j in range(ny + 1):
        for i in range(nx + 1):
            gid[i, j] = len(grids) + 1
            grids.append(Grid(id=gid[i, j], xyz=(8.0 * i / nx, 2.0 * j / ny, 0.0), ps="6"))
    shells = [
        Shell(
            id=len(grids) + 10 * j + i + 1,
            pid=1 if i < nx // 2 else 2,
            kind="quad4",
            grids=(gid[i, j], gid[i + 1, j], gid[i + 1, j + 1], gid[i, j + 1]),
        )
        for j in range(ny)
        for i in range(nx)
    ]
    return StructuralModel(
        grids=grids,
        materials=[Material(id=1, E=1.0e7, nu=0.3, rho=2.5e-4)],
        shell_properties=[
            ShellProperty(id=1, mid1=1, t=0.1, mid2=1, mid3=1, nsm=1e-5),
            ShellProperty(id=2, mid1=1, t=0.08, mid2=1),
        ],
        shells=shells,
        masses=[ConcentratedMass(id=1, grid=gid[nx, 0], mass=1.0e-4)],
        spc_sets={1: [SpcEntry(grid=gid[0, j], components="123456") for j in range(ny + 1)]},
        case=CaseControl(spc=1),
    )


def sled_with_mass() -> StructuralModel:
    sled = load_model(SLED)
    return sled.model_copy(update={"masses": [ConcentratedMass(id=9, grid=45, mass=0.05)]})


def _fd_eigenvalues(model, params, modes, n_modes):
    cols = []
    for i in range(len(params)):
        x = np.ones(len(params))
        x[i] += FD_STEP
        up = solve_modes(apply_factors(model, params, x), n_modes).eigenvalues[modes]
        x[i] -= 2 * FD_STEP
        down = solve_modes(apply_factors(model, params, x), n_modes).eigenvalues[modes]
        cols.append((up - down) / (2 * FD_STEP))
    return np.column_stack(cols)


SLED_PARAMETERS = [
    Parameter("MAT1", 1, "E"),
    Parameter("MAT1", 2, "G"),  # the core: QDPLT's transverse shear (not polynomial)
    Parameter("MAT1", 1, "RHO"),
    Parameter("PQUAD1", 1, "T"),
    Parameter("PQUAD1", 2, "FACES"),
    Parameter("PQUAD1", 1, "I"),
    Parameter("PQUAD1", 2, "NSM"),
    Parameter("PSHEAR", 3, "T"),
    Parameter("PROD", 5, "A"),
    Parameter("PROD", 6, "A"),
    Parameter("PQUAD2", 7, "T"),
    Parameter("CONM2", 9, "M"),
]
PLATE_PARAMETERS = [
    Parameter("PSHELL", 1, "T"),  # MITC4: membrane and shear ∝ t, bending ∝ t³
    Parameter("PSHELL", 2, "T"),  # DKQ: bending ∝ t³
    Parameter("PSHELL", 1, "NSM"),
    Parameter("MAT1", 1, "E"),
    Parameter("CONM2", 1, "M"),
]
BEAM_PARAMETERS = [Parameter("MAT1", 1, "E"), Parameter("PBAR", 2, "I2"), Parameter("PBAR", 1, "I1")]


@pytest.mark.parametrize(
    ("build", "params", "n_modes"),
    [
        (sled_with_mass, SLED_PARAMETERS, 6),
        (cantilever_plate, PLATE_PARAMETERS, 6),
        (two_material_beam, BEAM_PARAMETERS, 6),
    ],
    ids=["sled", "plate", "beam"],
)
def test_eigenvalue_sensitivities_match_central_differences(build, params, n_modes):
    model = build()
    modes = list(range(n_modes))
    result = solve_modes(model, n_modes, normalization="mass")
    analytic = eigenvalue_sensitivities(result, matrix_derivatives(model, params, np.ones(len(params))), modes)
    fd = _fd_eigenvalues(model, params, modes, n_modes)
    for i, p in enumerate(params):
        scale = np.abs(fd[:, i]).max()
        assert scale > 0, p.label
        err = np.abs(analytic[:, i] - fd[:, i]).max() / scale
        assert err < 1e-5, f"{p.label}: {err:.2e}"


def test_shape_and_mac_sensitivities_match_central_differences():
    """Nelson's dφ/dx of the mass-normalized shapes against central differences (signs aligned), and
    the MAC gradient against central differences of MAC."""
    model = cantilever_plate()
    params = PLATE_PARAMETERS[:2] + PLATE_PARAMETERS[3:]
    modes = [0, 1, 2]
    result = solve_modes(model, 4, normalization="mass")
    dphi = shape_sensitivities(result, matrix_derivatives(model, params, np.ones(len(params))), modes)
    dofs = np.arange(2, model.n_dof, 6)  # every grid's T3
    target = result.shapes[dofs, 1] + 0.3 * result.shapes[dofs, 0]  # not a mode: MAC < 1, gradient ≠ 0
    grad = mac_gradient(target, result.shapes[dofs, 1], dphi[dofs, 1, :])
    for i, p in enumerate(params):
        x = np.ones(len(params))
        shapes = []
        for sign in (1, -1):
            x[i] = 1 + sign * FD_STEP
            phi = solve_modes(apply_factors(model, params, x), 4, normalization="mass").shapes[:, modes]
            shapes.append(phi * np.sign(np.einsum("ij,ij->j", phi, result.shapes[:, modes])))
        fd = (shapes[0] - shapes[1]) / (2 * FD_STEP)
        assert np.abs(dphi[:, :, i] - fd).max() <= 1e-5 * np.abs(fd).max(), p.label
        fd_mac = (mac(target, shapes[0][dofs, 1]) - mac(target, shapes[1][dofs, 1])) / (2 * FD_STEP)
        assert grad[i] == pytest.approx(fd_mac, rel=1e-4), p.label


def _targets_from(model, params, truth, n):
    result = solve_modes(apply_factors(model, params, truth), n)
    return result, [{"frequency_hz": float(f)} for f in result.frequencies_hz]


def test_update_recovers_known_factors():
    model = two_material_beam()
    params = [Parameter("MAT1", 1, "E"), Parameter("MAT1", 2, "E"), Parameter("CONM2", 1, "M")]
    truth = np.array([1.3, 0.8, 1.25])
    _, modes = _targets_from(model, params, truth, 5)
    spec = UpdateSpec(
        modes=modes,
        parameters=[{"card": p.card, "id": p.id, "field": p.field, "bounds": [0.5, 2.0]} for p in params],
    )
    result = update_model(model, spec)
    assert result.converged
    np.testing.assert_allclose(result.factors, truth, rtol=1e-6)
    assert result.cost_final < 1e-20 < result.cost_initial
    for m, p, x in zip(result.parameters, params, truth, strict=True):
        assert (m["card"], m["id"], m["field"]) == (p.card, p.id, p.field)
        assert m["initial"] == E_AL if p.field == "E" else m["initial"] == 2.0e-3
        assert m["estimate"] == pytest.approx(m["initial"] * x, rel=1e-6)
    for m in result.modes:
        assert m["final_hz"] == pytest.approx(m["target_hz"], rel=1e-9)


def test_update_with_shapes_pairs_by_mac_and_recovers_factors():
    """Targets given out of frequency order, each with a shape: MAC pairs them (MAC → 1)."""
    model = cantilever_plate()
    params = [Parameter("PSHELL", 1, "T"), Parameter("PSHELL", 2, "T"), Parameter("CONM2", 1, "M")]
    truth = np.array([1.1, 0.9, 1.4])
    perturbed = solve_modes(apply_factors(model, params, truth), 4)
    order = [2, 0, 3, 1]
    modes = []
    for j in order:
        shape = perturbed.grid_shape(j)
        modes.append(
            {
                "frequency_hz": float(perturbed.frequencies_hz[j]),
                "shape": {g.id: {"3": float(shape[k, 2])} for k, g in enumerate(model.grids) if k % 2 == 0},
            }
        )
    spec = UpdateSpec(modes=modes, parameters=[{"card": p.card, "id": p.id, "field": p.field} for p in params])
    result = update_model(model, spec)
    assert [m["mode"] for m in result.modes] == [j + 1 for j in order]
    np.testing.assert_allclose(result.factors, truth, rtol=1e-6)
    assert all(m["mac_final"] > 1 - 1e-10 for m in result.modes)


def test_bundled_sled_six_modes_four_parameters_with_crossing_modes():
    """The issue's case on the bundled deck (bench/update.py times it): face sheets, floor NSM and the
    posts' area scaled by known factors; its first six modes as a survey gives them (frequencies, and
    T1-T3 at 12 grids) are fitted back to 1e-6. Modes 5 and 6 lie 0.6 Hz apart in the truth and trade
    places on the way: paired by frequency alone the fit stops 0.5-2 % off (asserted, so this case
    keeps exercising the pairing), paired by MAC it reaches the truth."""
    model = load_model(SLED)
    names = [("PQUAD1", 1, "FACES"), ("PQUAD1", 2, "FACES"), ("PQUAD1", 1, "NSM"), ("PROD", 5, "A")]
    params = [Parameter(c, i, f, (0.5, 2.0)) for c, i, f in names]
    truth = np.array([1.2, 0.85, 1.1, 0.9])
    true_modes = solve_modes(apply_factors(model, params, truth), 12)
    grids = sorted(model.grid_index)[::4][:12]

    def spec(with_shapes: bool) -> UpdateSpec:
        modes = []
        for j in range(6):
            phi = true_modes.shapes[:, j]
            shape = {
                g: {c: float(phi[6 * model.grid_index[g] + i]) for i, c in enumerate(("T1", "T2", "T3"))} for g in grids
            }
            modes.append(
                {"frequency_hz": float(true_modes.frequencies_hz[j])} | ({"shape": shape} if with_shapes else {})
            )
        return UpdateSpec(
            modes=modes, parameters=[{"card": c, "id": i, "field": f, "bounds": [0.5, 2.0]} for c, i, f in names]
        )

    assert true_modes.frequencies_hz[5] - true_modes.frequencies_hz[4] < 1.0
    by_mac = update_model(model, spec(True))
    np.testing.assert_allclose(by_mac.factors, truth, rtol=1e-6)
    assert all(m["mac_final"] > 1 - 1e-10 for m in by_mac.modes)
    by_frequency = update_model(model, spec(False))
    assert np.abs(by_frequency.factors / truth - 1).max() > 1e-3


def test_unreachable_target_leaves_the_factor_on_its_bound():
    model = two_material_beam()
    f1 = solve_modes(model, 1).frequencies_hz[0]
    spec = UpdateSpec(
        modes=[{"frequency_hz": 3.0 * f1}], parameters=[{"card": "MAT1", "id": 1, "field": "E", "bounds": [0.5, 2.0]}]
    )
    result = update_model(model, spec)
    assert result.factors[0] == pytest.approx(2.0, abs=1e-9)
    assert result.parameters[0]["estimate"] == pytest.approx(2.0 * E_AL)
    assert any("MAT1 1 E" in n and "upper bound" in n for n in result.notes)
    assert result.modes[0]["final_hz"] < 3.0 * f1


@pytest.mark.parametrize(
    ("parameter", "message"),
    [
        ({"card": "MAT1", "id": 99, "field": "E"}, "no MAT1 99"),
        ({"card": "PROD", "id": 1, "field": "E"}, "PROD has no updatable field E"),
        ({"card": "PQUAD2", "id": 1, "field": "T"}, "property 1 is a PQUAD1"),
        ({"card": "MAT1", "id": 1, "field": "E", "bounds": [1.2, 2.0]}, "bounds"),
    ],
)
def test_bad_parameters_are_named(parameter, message):
    spec = UpdateSpec(modes=[{"frequency_hz": 100.0}], parameters=[parameter])
    with pytest.raises(ModelError, match=message):
        update_model(load_model(SLED), spec)


def test_cli_json_and_updated_deck(tmp_path, capsys):
    targets = tmp_path / "targets.json"
    targets.write_text(
        json.dumps(
            {
                "modes": [{"frequency_hz": 103.0, "mode": 1}, {"frequency_hz": 212.0, "mode": 6}],
                "parameters": [
                    {"card": "PQUAD1", "id": 1, "field": "FACES", "bounds": [0.5, 2.0]},
                    {"card": "PQUAD1", "id": 2, "field": "FACES", "bounds": [0.5, 2.0]},
                    {"card": "PQUAD1", "id": 1, "field": "NSM", "bounds": [0.5, 2.0]},
                    {"card": "PROD", "id": 5, "field": "A", "bounds": [0.5, 2.0]},
                ],
            }
        )
    )
    out = tmp_path / "updated.bdf"
    assert main(["update", str(SLED), "--targets", str(targets), "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"parameters", "modes", "converged", "iterations", "cost_initial", "cost_final", "notes"}
    assert set(doc["parameters"][0]) == {"card", "id", "field", "initial", "estimate", "factor"}
    assert set(doc["modes"][0]) == {"target_hz", "initial_hz", "final_hz", "mac_initial", "mac_final", "mode"}
    assert doc["converged"] and doc["cost_final"] < 1e-16
    assert [m["final_hz"] for m in doc["modes"]] == pytest.approx([103.0, 212.0], rel=1e-7)
    back = read_bdf(out)
    floor = next(p for p in back.shell_properties if p.id == 1)
    posts = next(p for p in back.rod_properties if p.id == 5)
    assert floor.t == pytest.approx(doc["parameters"][0]["estimate"], rel=1e-11)
    assert floor.nsm == pytest.approx(doc["parameters"][2]["estimate"], rel=1e-11)
    assert pytest.approx(doc["parameters"][3]["estimate"], rel=1e-11) == posts.A
    again = solve_modes(back, 6).frequencies_hz
    assert again[[0, 5]] == pytest.approx([103.0, 212.0], rel=1e-7)


def test_cli_bad_parameter_exits_2(tmp_path, capsys):
    targets = tmp_path / "targets.yaml"
    targets.write_text("modes: [{frequency_hz: 100.0}]\nparameters: [{card: MAT1, id: 42, field: E}]\n")
    assert main(["update", str(SLED), "--targets", str(targets)]) == 2
    assert "MAT1 42" in capsys.readouterr().err
    targets.write_text("modes: [{frequency_hz: -1}]\nparameters: [{card: MAT1, id: 1, field: E}]\n")
    assert main(["update", str(SLED), "--targets", str(targets)]) == 2
    assert "modes.0.frequency_hz" in capsys.readouterr().err
