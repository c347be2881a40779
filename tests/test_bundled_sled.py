"""The bundled MX-forebody-configuration-A–like sled (examples/, docs/design.md §9) against the thesis.

Thesis §V: 53 nodes and 98 elements; four slippers (F1/A1 on the right rail); restrained against
translation at the slipper supports, the first mode is ≈ 103 Hz and the sixth 212 Hz, modes 1, 2, 3
and 6 are vertical bending, 4 and 5 in-plane bending. The deck on disk must be the one the build
script writes, and reading it must give the model the script builds.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from solver.fe.bdf.fields import parse_real
from solver.fe.modal import solve_modes
from solver.fe.participation import KIND_THRESHOLD, direction_fractions, mode_kinds

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "examples" / "mx_forebody_a.bdf"
DOC = ROOT / "examples" / "mx_forebody_a.md"
REBUILD = "run: .venv/bin/python examples/build_mx_forebody.py --doc"

sys.path.insert(0, str(ROOT / "examples"))  # the builder's package, as the build script finds it
from mx_forebody.deck import deck_for  # noqa: E402
from mx_forebody.design import GRAVITY, SledDesign, real_field  # noqa: E402
from mx_forebody.layout import deck_data, slipper_grids  # noqa: E402
from mx_forebody.native import build_model, gravity_forces  # noqa: E402
from mx_forebody.report import DOC_BEGIN, DOC_END, doc_section, element_weights  # noqa: E402


@pytest.fixture(scope="module")
def design():
    return SledDesign()


@pytest.fixture(scope="module")
def model(design):
    return build_model(design)


@pytest.fixture(scope="module")
def modes(model):
    # The deck's own selections: SPC = the four slippers in T1 T2 T3, METHOD = EIGR (6 roots, MAX).
    return solve_modes(model)


def _deck_model():
    io = pytest.importorskip("solver.fe.io", reason="the NASTRAN deck reader (solver.fe.io) is not in this checkout")
    return io.load_model(DECK)


def _without_sources(value):
    if isinstance(value, dict):
        return {k: _without_sources(v) for k, v in value.items() if k != "source"}
    if isinstance(value, list | tuple):
        return [_without_sources(v) for v in value]
    return value


# ---------------------------------------------------------------- the structure the thesis states


def test_53_grids_and_98_structural_elements(model):
    assert len(model.grids) == 53
    structural = len(model.rods) + len(model.shear_panels) + len(model.shells) + len(model.bars)
    assert structural == 98
    assert not model.masses
    assert not model.springs  # payload, if any, is NSM on the panels
    assert model.element_count() == 98


def test_element_families_are_the_thesis_revised_model(design):
    data = deck_data(design)
    count = {
        name: sum(e.card == name for e in data.elements) for name in ("CQUAD1", "CSHEAR", "CROD", "CQUAD2", "CTRIA2")
    }
    # Roof and floor sandwich (QUAD1), bulkheads as SHEAR + ROD, fin QUAD2/TRIA2; 63 - 29 + 29 + 35 = 98.
    assert count == {"CQUAD1": 28, "CSHEAR": 29, "CROD": 35, "CQUAD2": 2, "CTRIA2": 4}


def test_sandwich_properties_follow_the_thesis_thicknesses(design):
    floor, other = design.floor_panel, design.other_panel
    assert floor.faces == pytest.approx(0.144)
    assert floor.core == pytest.approx(1.856)
    assert other.faces == pytest.approx(0.126)
    assert other.core == pytest.approx(1.874)
    assert floor.faces + floor.core == pytest.approx(2.0)
    assert other.faces + other.core == pytest.approx(2.0)
    h = 1.856 + 0.072
    assert floor.bending_inertia == pytest.approx(2 * 0.072 * (h / 2) ** 2 + 2 * 0.072**3 / 12, rel=1e-12)
    assert floor.shear_thickness == pytest.approx(h**2 / 1.856, rel=1e-12)
    assert design.fin_thickness == pytest.approx(0.19)


def test_four_slippers_at_floor_level_on_the_right_rails(model, design):
    slippers = slipper_grids(design)
    assert set(slippers) == {"F1", "F2", "A1", "A2"}
    xyz = {name: model.xyz[model.grid_index[g]] for name, g in slippers.items()}
    assert all(p[2] == 0.0 for p in xyz.values())  # floor mid-plane
    assert xyz["F1"][1] < 0 < xyz["F2"][1]
    assert xyz["A1"][1] < 0 < xyz["A2"][1]  # y left: F1, A1 right
    assert xyz["F1"][0] == xyz["F2"][0] > xyz["A1"][0] == xyz["A2"][0]  # x forward
    restrained = {(e.grid, e.components) for e in model.spc_entries(model.case.spc)}
    assert restrained == {(g, "123") for g in slippers.values()}


# ---------------------------------------------------------------- the thesis's modes


def test_first_mode_is_103_hz_within_3_percent(modes):
    assert modes.frequencies_hz[0] == pytest.approx(103.0, rel=0.03)


def test_sixth_mode_is_212_hz_within_5_percent(modes):
    assert modes.n_modes == 6
    assert modes.frequencies_hz[5] == pytest.approx(212.0, rel=0.05)


def test_modes_1_2_3_6_vertical_and_4_5_in_plane(modes):
    """Modes 1, 2, 3, 6 carry ≥ 60 % of their kinetic energy vertically, 4 and 5 laterally (the
    thesis's kinds). Mode 3's vertical motion is antisymmetric (a twist), which the kind names:
    the thesis's mode 3 was symmetric bending — a known shortfall of this reconstruction."""
    kinds = mode_kinds(modes)
    assert kinds == ["vertical bending", "vertical bending", "torsion"] + ["lateral (in-plane)"] * 2 + [
        "vertical bending"
    ]
    fractions = direction_fractions(modes)
    assert np.all(fractions[[0, 1, 2, 5], 2] >= KIND_THRESHOLD)
    assert np.all(fractions[[3, 4], 1] >= KIND_THRESHOLD)


def test_modes_are_clean(modes):
    assert not modes.rigid.any()
    assert modes.orthogonality_error < 1e-8
    assert modes.residuals.max() < 1e-8


def test_modal_model_for_the_ride(model, design):
    from solver.fe.modal_model import build_modal_model

    modal, _ = build_modal_model(model, slipper_grids(design), 6)
    assert np.allclose(modal.frequencies_hz, solve_modes(model).frequencies_hz, rtol=1e-9)
    phi = np.asarray(modal.phi)
    on_centre_line = np.abs(np.asarray(modal.lateral)) < 1e-9
    # The in-plane modes 4 and 5 move the sled's centre line only sideways: its vertical components
    # vanish (the thesis's q̈4 = q̈5 = 0 for a centre-line model); they twist the section, so the
    # side walls' mass points still move vertically, left against right.
    assert np.abs(phi[on_centre_line][:, [3, 4]]).max() < 1e-9
    assert np.abs(phi[on_centre_line][:, [0, 1, 5]]).max(axis=0).min() > 0.5


def test_weight_groups_add_up_to_the_lumped_masses(model, design):
    from solver.fe.assembly import assemble

    data = deck_data(design)
    lumped = assemble(model).mass_diagonal_basic.reshape(-1, 6)[:, 2].sum() * GRAVITY
    assert sum(element_weights(data).values()) == pytest.approx(lumped, rel=1e-9)
    gravity = sum(f for _, f, *_ in gravity_forces(model))
    assert gravity == pytest.approx(lumped, rel=1e-5)  # FORCE magnitudes carry 8-column precision


# ---------------------------------------------------------------- deck, script and document agree


def test_deck_on_disk_is_what_the_script_writes(design):
    assert DECK.read_text() == deck_for(design), REBUILD


def test_deck_is_small_field_nastran(design):
    text = DECK.read_text()
    bulk = text[text.index("BEGIN BULK") :].splitlines()[1:]
    assert bulk[-1] == "ENDDATA"
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "$ sledyne units = in-lbf-s" in text.splitlines()
    for line in bulk[:-1]:
        if not line.startswith("$"):
            assert "," not in line
            assert "*" not in line[:8]  # no free or large field


def test_real_fields_round_trip(design):
    for value in (10.5e6, 0.33, 2.590e-4, 0.1338808, 1.2345678e-5, -20.0, 154.0, 3.0e-9):
        text = real_field(value)
        assert len(text) <= 7  # a blank column between adjacent fields
        assert real_field(parse_real(text)) == text
        assert parse_real(text) == pytest.approx(value, rel=5e-4)  # 7 columns: 4 digits at worst


def test_deck_read_from_disk_equals_the_built_model(model):
    read = _deck_model()
    assert _without_sources(read.model_dump()) == _without_sources(model.model_dump())
    f_read = solve_modes(read).frequencies_hz
    f_built = solve_modes(model).frequencies_hz
    assert np.allclose(f_read, f_built, rtol=1e-9, atol=0)


def test_cli_modes_prints_the_six_frequencies(modes, capsys):
    pytest.importorskip("solver.fe.io", reason="the NASTRAN deck reader (solver.fe.io) is not in this checkout")
    from cli.main import main

    assert main(["modes", str(DECK), "--modes", "6"]) == 0
    out = capsys.readouterr().out
    assert "53 grids, 98 elements" in out
    for f in modes.frequencies_hz:
        assert f"{f:.6g}" in out


def test_document_tables_are_current(design):
    text = DOC.read_text()
    start = text.index(DOC_BEGIN)
    end = text.index(DOC_END) + len(DOC_END)
    assert text[start:end] == doc_section(design), REBUILD
