"""ParaView export (solver/fe/vtu.py, ``sledyne vtu``): every file written by meshio and read back by meshio.

- the mesh: points are the grids' basic coordinates, one cell per element with its grids in card
  order (quad, triangle, line, vertex), its type, id and property id;
- the mode series: each file's ``displacement``/``rotation`` are the solver's basic mode shape
  bit for bit, ``frequency_hz`` its frequency, the PVD lists the files by mode number;
- the static case: displacements and loads of the solver, per-element strain energies summing to
  the total, densities per unit volume;
- a short 3-D ride: each frame's displacement is ``SpatialRide.grid_displacements`` at its row, the
  PVD's timesteps are the ride times of those rows;
- the CLI writes them (exit 0) and refuses bad input (exit 2).
"""

from __future__ import annotations

import math
from pathlib import Path

import meshio
import numpy as np
import pytest
import yaml

from cli.main import main
from solver.fe.io import load_model
from solver.fe.modal import solve_modes
from solver.fe.model import (
    Bar,
    BarProperty,
    ConcentratedMass,
    Grid,
    Material,
    Shell,
    ShellProperty,
    Spring,
    StructuralModel,
)
from solver.fe.static import nodal_loads, solve_static
from solver.fe.vtu import ELEMENT_TYPES, build_mesh, frame_rows, read_pvd, write_mesh, write_modes, write_static

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DECK = EXAMPLES / "mx_forebody_a.bdf"  # CQUAD1/2, CTRIA2, CSHEAR, CROD; SPC, METHOD and LOAD in the deck


@pytest.fixture(scope="module")
def deck():
    return load_model(DECK)


def mixed_model() -> StructuralModel:
    """A quad and a triangle (CQUAD4, CTRIA3), a bar, a spring between two grids, a grounded spring,
    a concentrated mass: every cell kind, in m-N-s."""
    grids = [
        Grid(id=10 + i, xyz=xyz) for i, xyz in enumerate([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0.5, 0)])
    ]
    return StructuralModel(
        units="m-N-s",
        grids=grids,
        materials=[Material(id=1, E=70e9, nu=0.3, rho=2700.0)],
        shell_properties=[ShellProperty(id=5, mid1=1, t=0.01, mid2=1)],
        bar_properties=[BarProperty(id=6, mid=1, A=2e-4, I1=1e-8, I2=1e-8, J=2e-8)],
        shells=[
            Shell(id=1, pid=5, kind="quad4", grids=(10, 11, 12, 13)),
            Shell(id=2, pid=5, kind="tria3", grids=(11, 14, 12)),
        ],
        bars=[Bar(id=3, pid=6, grids=(13, 14), v=(0.0, 0.0, 1.0))],
        springs=[Spring(id=4, k=1e5, g1=10, c1=3, g2=14, c2=3), Spring(id=7, k=1e4, g1=12, c1=3)],
        masses=[ConcentratedMass(id=1, grid=14, mass=2.0)],
    )


def read(path) -> meshio.Mesh:
    return meshio.read(path)


def cells_of(mesh: meshio.Mesh) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Cell kind → (connectivity, cell data), whatever block order meshio reads back."""
    out = {}
    for k, block in enumerate(mesh.cells):
        out[block.type] = (block.data, {name: data[k] for name, data in mesh.cell_data.items()})
    return out


def test_the_mesh_is_the_models_grids_and_elements(tmp_path):
    model = mixed_model()
    mesh = read(write_mesh(tmp_path / "mesh.vtu", model))
    np.testing.assert_array_equal(mesh.points, model.xyz)
    np.testing.assert_array_equal(mesh.point_data["grid_id"], [10, 11, 12, 13, 14])
    cells = cells_of(mesh)
    assert set(cells) == {"quad", "triangle", "line", "vertex"}
    ids = model.grid_index
    quad, data = cells["quad"]
    np.testing.assert_array_equal(quad, [[ids[g] for g in (10, 11, 12, 13)]])
    assert data["element_type"].tolist() == [ELEMENT_TYPES["CQUAD4"]] and data["property_id"].tolist() == [5]
    tria, data = cells["triangle"]
    np.testing.assert_array_equal(tria, [[ids[g] for g in (11, 14, 12)]])
    assert data["element_type"].tolist() == [ELEMENT_TYPES["CTRIA3"]] and data["element_id"].tolist() == [2]
    line, data = cells["line"]  # the bar, then the spring between two grids
    np.testing.assert_array_equal(line, [[ids[13], ids[14]], [ids[10], ids[14]]])
    assert data["element_id"].tolist() == [3, 4] and data["property_id"].tolist() == [6, -1]
    vertex, data = cells["vertex"]  # the grounded spring, then the mass
    np.testing.assert_array_equal(vertex, [[ids[12]], [ids[14]]])
    assert data["element_type"].tolist() == [ELEMENT_TYPES["CELAS2"], ELEMENT_TYPES["CONM2"]]
    fd = mesh.field_data
    assert fd["unit_length_m"].tolist() == [1.0] and fd["unit_force_N"].tolist() == [1.0]
    assert fd["element_type_CONM2"].tolist() == [ELEMENT_TYPES["CONM2"]]


def test_a_decks_cells_keep_its_card_names(deck, tmp_path):
    mesh = read(write_mesh(tmp_path / "mesh.vtu", deck))
    np.testing.assert_array_equal(mesh.points, deck.xyz)
    cells = cells_of(mesh)
    index = deck.grid_index
    by_id = {("quad", e.id): e for e in [*deck.shear_panels, *deck.shells] if len(e.grids) == 4}
    by_id |= {("triangle", e.id): e for e in deck.shells if len(e.grids) == 3}
    by_id |= {("line", e.id): e for e in deck.rods}
    n = 0
    for kind, (conn, data) in cells.items():
        for nodes, eid, pid in zip(conn, data["element_id"], data["property_id"], strict=True):
            element = by_id[(kind, int(eid))]
            assert nodes.tolist() == [index[g] for g in element.grids] and pid == element.pid
            n += 1
    assert n == deck.element_count()
    names = {name.removeprefix("element_type_") for name in mesh.field_data if name.startswith("element_type_")}
    assert names == {"CQUAD1", "CQUAD2", "CTRIA2", "CSHEAR", "CROD"}


def test_each_mode_file_holds_the_solvers_mode_shape(deck, tmp_path):
    modes = solve_modes(deck, 3)
    pvd = write_modes(tmp_path, deck, modes)
    entries = read_pvd(pvd)
    assert [t for t, _ in entries] == [1.0, 2.0, 3.0]
    assert [p.name for _, p in entries] == ["mode_1.vtu", "mode_2.vtu", "mode_3.vtu"]
    for j, (_, path) in enumerate(entries):
        mesh = read(path)
        np.testing.assert_array_equal(mesh.points, deck.xyz)
        shape = modes.grid_shape(j)
        np.testing.assert_allclose(mesh.point_data["displacement"], shape[:, :3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(mesh.point_data["rotation"], shape[:, 3:], rtol=0, atol=1e-12)
        assert mesh.field_data["frequency_hz"][0] == modes.frequencies_hz[j]  # exactly: written as repr
        assert mesh.field_data["mode"].tolist() == [j + 1]
        assert mesh.field_data[f"normalization_{modes.normalization}"].tolist() == [1]


def test_the_static_case_holds_displacements_loads_and_element_energies(deck, tmp_path):
    result = solve_static(deck)
    loads = nodal_loads(deck, deck.case.load)
    path = write_static(tmp_path / "static.vtu", deck, result.displacements, loads, result.element_energy)
    mesh = read(path)
    np.testing.assert_allclose(mesh.point_data["displacement"], result.displacements[:, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(mesh.point_data["load"], loads[:, :3], rtol=0, atol=1e-12)
    energy = result.energy_by_element()
    total = 0.0
    volume = build_mesh(deck).volume
    for kind, (_, data) in cells_of(mesh).items():
        expected = [energy[int(e)] for e in data["element_id"]]
        np.testing.assert_allclose(data["strain_energy"], expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(data["strain_energy_density"], data["strain_energy"] / volume[kind], rtol=1e-14)
        total += data["strain_energy"].sum()
    assert total == pytest.approx(result.total_strain_energy, rel=1e-12)
    rod = deck.rods[0]
    a, b = (deck.xyz[deck.grid_index[g]] for g in rod.grids)
    area = next(p.A for p in deck.rod_properties if p.id == rod.pid)
    line_ids = cells_of(mesh)["line"][1]["element_id"].tolist()
    density = cells_of(mesh)["line"][1]["strain_energy_density"][line_ids.index(rod.id)]
    assert density == pytest.approx(energy[rod.id] / (np.linalg.norm(b - a) * area), rel=1e-12)


def test_masses_and_springs_have_energy_but_no_density(tmp_path):
    model = mixed_model()
    u = np.zeros((5, 6))
    u[:, 2] = [0.0, 0.0, 1e-3, 0.0, 2e-3]
    energies = {"spring": (np.array([4, 7]), np.array([0.2, 0.005]))}
    mesh = read(write_static(tmp_path / "s.vtu", model, u, element_energy=energies))
    vertex = cells_of(mesh)["vertex"][1]
    assert vertex["strain_energy"].tolist() == [0.005, 0.0]  # the grounded spring, the mass (none)
    assert all(math.isnan(v) for v in vertex["strain_energy_density"])
    assert "load" not in mesh.point_data


def test_frames_are_evenly_spaced_rows_from_the_first_to_the_last():
    assert frame_rows(101, 5).tolist() == [0, 25, 50, 75, 100]
    assert frame_rows(3, 10).tolist() == [0, 1, 2]
    assert frame_rows(50, 1).tolist() == [0]


# ---------------------------------------------------------------- a short 3-D ride and the CLI


def ride_spec(tmp_path, **over) -> Path:
    doc = yaml.safe_load((EXAMPLES / "monorail_ride.yaml").read_text())
    doc |= {"model": str(EXAMPLES / "monorail_sled.bdf"), "duration": 0.005} | over
    path = tmp_path / "ride.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_ride_frame_is_every_grids_displacement_at_its_row(tmp_path):
    from solver.fe.vtu import write_ride
    from solver.ride.formulation import run
    from solver.ride.spatial.results import SpatialRide

    spec = yaml.safe_load(ride_spec(tmp_path).read_text())
    prep, (ens, history) = run(spec, tmp_path)
    ride = SpatialRide(prep.system, ens, history)
    pvd = write_ride(tmp_path / "out", prep.structural_model, ride, frames=6)
    entries = read_pvd(pvd)
    rows = frame_rows(len(history.t), 6)
    assert len(entries) == 6 and rows[-1] == len(history.t) - 1
    assert [t for t, _ in entries] == history.t[rows].tolist()
    model = prep.structural_model
    for (t, path), row in zip(entries, rows, strict=True):
        mesh = read(path)
        np.testing.assert_array_equal(mesh.points, model.xyz)
        u = ride.grid_displacements(int(row))
        np.testing.assert_allclose(mesh.point_data["displacement"], u[:, :3], rtol=0, atol=1e-12)
        assert mesh.field_data["time_s"][0] == t and mesh.field_data["row"].tolist() == [row]
    assert np.abs(read(entries[-1][1]).point_data["displacement"]).max() > 0  # it moves


def test_the_cli_writes_modes_static_mesh_and_ride(tmp_path, capsys):
    assert main(["vtu", "modes", str(DECK), "--modes", "2", "--out", str(tmp_path / "m")]) == 0
    assert [p.name for _, p in read_pvd(tmp_path / "m" / "modes.pvd")] == ["mode_1.vtu", "mode_2.vtu"]
    assert (
        main(["vtu", "modes", str(DECK), "--modes", "1", "--normalization", "mass", "--out", str(tmp_path / "k")]) == 0
    )
    assert "normalization_mass" in read(tmp_path / "k" / "mode_1.vtu").field_data
    assert main(["vtu", "static", str(DECK), "--out", str(tmp_path / "s")]) == 0
    assert "strain_energy" in read(tmp_path / "s" / "static.vtu").cell_data
    assert main(["vtu", "mesh", str(DECK), "--out", str(tmp_path / "x")]) == 0
    assert len(read(tmp_path / "x" / "mesh.vtu").points) == len(load_model(DECK).grids)
    spec = ride_spec(tmp_path)
    assert main(["vtu", "ride", str(spec), "--out", str(tmp_path / "r"), "--frames", "4"]) == 0
    assert len(read_pvd(tmp_path / "r" / "ride.pvd")) == 4
    inertial = sorted(p.name for p in (tmp_path / "r").glob("inertial_*.vtu"))
    assert inertial == ["inertial_A.vtu", "inertial_F.vtu"]
    assert "load" in read(tmp_path / "r" / "inertial_A.vtu").point_data
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["modes", "missing.bdf", "--out", "{tmp}/o"], "no such file"),
        (["modes", str(DECK), "--modes", "0", "--out", "{tmp}/o"], "--modes"),
        (["static", "{tmp}/free.json", "--out", "{tmp}/o"], "no static load case"),
        (["static", str(DECK), "--load", "99", "--out", "{tmp}/o"], "load set 99"),
        (["modes", str(DECK), "--out", "{tmp}/file.txt"], "not a folder"),
        (["ride", "{tmp}/ride.yaml", "--frames", "0", "--out", "{tmp}/o"], "--frames"),
        (["ride", "{tmp}/ride.yaml", "--out", "{tmp}/o", "realizations=2"], "single ride"),
        (["ride", str(EXAMPLES / "thesis_baseline_ride.yaml"), "--out", "{tmp}/o"], "formulation: complete"),
    ],
)
def test_bad_input_exits_2_with_a_message(tmp_path, capsys, argv, message):
    (tmp_path / "free.json").write_text(mixed_model().model_dump_json())
    (tmp_path / "file.txt").write_text("")
    over = dict(a.split("=") for a in argv if "=" in a and not a.startswith("{"))
    ride_spec(tmp_path, **{k: int(v) for k, v in over.items()})
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv if a not in {f"{k}={v}" for k, v in over.items()}]
    assert main(["vtu", *args]) == 2
    assert message in capsys.readouterr().err
