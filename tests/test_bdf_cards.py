"""The NASTRAN bulk-data reader, card by card: geometry, materials and properties, elements,
constraints, loads and solution data, and the cards it skips or refuses, with their errors.

Decks are built inline; expected values come from the card formats in NASA's NASTRAN-95 User's
Manual (um/BULK.TXT), not from the reader's output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from bdf_decks import SQUARE, deck, row

from solver.fe.bdf import read_bdf
from solver.fe.errors import BdfError

# ---------------------------------------------------------------- geometry


def test_grdset_defaults_apply_to_blank_fields_only():
    lines = [
        row("GRDSET", None, None, None, None, None, None, 456),
        row("GRID", 1, None, 0.0),
        row("GRID", 2, None, 1.0, None, None, None, 12),
        row("GRID", 3, None, 2.0, None, None, None, 0),
    ]
    assert [g.ps for g in read_bdf(deck(*lines)).grids] == ["456", "12", ""]


def test_cord2c_and_grid_in_it():
    # Origin (1,2,3), z along basic y, x along basic -x; the grid at r=2, θ=90°, z=5.
    lines = [
        row("CORD2C", 4, None, 1.0, 2.0, 3.0, 1.0, 3.0, 3.0, "+C"),
        row("+C", 0.0, 2.0, 3.0),
        row("GRID", 1, 4, 2.0, 90.0, 5.0, 4),
    ]
    m = read_bdf(deck(*lines))
    c = m.coords[0]
    assert c.kind == "cylindrical"
    assert np.allclose(c.axes, [(-1, 0, 0), (0, 0, 1), (0, 1, 0)], atol=1e-15)
    # e1 = -x, e2 = e3 × e1 = +z, e3 = +y: the point is origin + 2·e2 + 5·e3.
    assert m.grids[0].xyz == pytest.approx((1.0, 7.0, 5.0), abs=1e-12)
    assert m.grids[0].cd == 4


def test_cord2s_given_in_a_cord2r():
    # System 2 is basic shifted by (10, 0, 0); system 3 (spherical) is given in system 2.
    lines = [
        row("CORD2S", 3, 2, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "+S"),
        row("+S", 1.0, 0.0, 0.0),
        row("CORD2R", 2, None, 10.0, 0.0, 0.0, 10.0, 0.0, 1.0, "+R"),
        row("+R", 11.0, 0.0, 0.0),
        row("GRID", 1, 3, 2.0, 90.0, 90.0),  # r=2, θ=90° from z, φ=90° from x: +y
    ]
    m = read_bdf(deck(*lines))
    assert m.coord_by_id[3].origin == pytest.approx((10.0, 0.0, 0.0))
    assert m.grids[0].xyz == pytest.approx((10.0, 2.0, 0.0), abs=1e-12)


def test_circular_coordinate_systems():
    lines = [
        row("CORD2R", 2, 3, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "+A"),
        row("+A", 1.0),
        row("CORD2R", 3, 2, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "+B"),
        row("+B", 1.0),
    ]
    with pytest.raises(BdfError, match="loop"):
        read_bdf(deck(*lines, row("GRID", 1)))


def test_undefined_cp():
    with pytest.raises(BdfError, match=r"GRID at line 1: GRID 1: CP 8 is not a defined coordinate system"):
        read_bdf(deck(row("GRID", 1, 8, 0.0)))


# ---------------------------------------------------------------- materials and properties


def test_mat1_negative_modulus_names_card_id_and_line():
    with pytest.raises(BdfError) as info:
        read_bdf(deck(row("GRID", 1), row("MAT1", 3, "-1.0+7", None, 0.3)))
    message = str(info.value)
    assert "MAT1" in message
    assert "MAT1 3" in message
    assert "line 2" in message
    assert "negative" in message
    assert (info.value.card, info.value.line) == ("MAT1", 2)


def test_mat1_rules_for_the_missing_constant():
    m = read_bdf(deck(row("GRID", 1), row("MAT1", 1, "2.6+7", "1.0+7"), row("MAT1", 2, None, "1.0+7", 0.3)))
    assert m.materials[0].nu == pytest.approx(0.3, rel=1e-12)
    assert math.isclose(m.materials[1].E, 2.6e7, rel_tol=1e-12)


def test_pshell_defaults_and_unsupported_fields():
    base = [*SQUARE, row("CQUAD4", 1, 2, 1, 2, 3, 4)]
    p = read_bdf(deck(*base, row("PSHELL", 2, 7, 0.1, 7))).shell_properties[0]
    assert (p.mid1, p.t, p.mid2, p.bending_ratio, p.mid3, p.ts_t) == (7, 0.1, 7, 1.0, None, 0.833333)
    with pytest.raises(BdfError, match="PSHELL 2: MID4"):
        read_bdf(deck(*base, row("PSHELL", 2, 7, 0.1, 7, None, None, None, None, "+P"), row("+P", None, None, 7)))


def test_pquad1_sandwich_mapping():
    # PQUAD1 PID MID1 T1 MID2 I MID3 T3 NSM → 12I/T1³ and TS/T = T3/T1.
    lines = [*SQUARE, row("CQUAD1", 1, 5, 1, 2, 3, 4), row("PQUAD1", 5, 7, 0.25, 7, 0.6, 7, 1.8, 0.01)]
    p = read_bdf(deck(*lines)).shell_properties[0]
    assert p.t == 0.25
    assert p.bending_ratio == pytest.approx(12 * 0.6 / 0.25**3, rel=1e-14)
    assert p.ts_t == pytest.approx(1.8 / 0.25)
    assert (p.mid1, p.mid2, p.mid3, p.nsm) == (7, 7, 7, 0.01)


def test_pquad1_without_t1_or_shear():
    lines = [*SQUARE, row("CTRIA1", 1, 5, 1, 2, 3), row("PTRIA1", 5, None, None, 7, "1.0-3", None, 0.0)]
    m = read_bdf(deck(*lines))
    p = m.shell_properties[0]
    assert p.mid1 is None
    assert p.t == pytest.approx((12 * 1e-3) ** (1 / 3))
    assert p.bending_ratio == pytest.approx(1.0)
    assert p.mid3 is None
    assert m.shells[0].kind == "tria3"


def test_pquad2_two_per_card():
    lines = [
        *SQUARE,
        row("CQUAD2", 1, 5, 1, 2, 3, 4),
        row("CTRIA2", 2, 6, 1, 2, 3),
        row("PQUAD2", 5, 7, 0.1, 0.2, 6, 7, 0.3),
    ]
    props = {p.id: p for p in read_bdf(deck(*lines)).shell_properties}
    assert (props[5].t, props[5].nsm, props[6].t, props[6].nsm) == (0.1, 0.2, 0.3, 0.0)
    assert all((p.mid1, p.mid2, p.mid3, p.bending_ratio, p.ts_t) == (7, 7, 7, 1.0, 1.0) for p in props.values())


def test_membranes_and_their_properties():
    lines = [
        *SQUARE,
        row("CQDMEM", 1, 1, 1, 2, 3, 4),
        row("CQDMEM1", 2, 2, 1, 2, 3, 4),
        row("CQDMEM2", 3, 3, 1, 2, 3, 4),
        row("CTRMEM", 4, 4, 1, 2, 3),
        row("PQDMEM", 1, 7, 0.1, 0.0, 9, 7, 0.9),
        row("PQDMEM1", 2, 7, 0.2),
        row("PQDMEM2", 3, 7, 0.3),
        row("PTRMEM", 4, 7, 0.4, 0.5),
    ]
    m = read_bdf(deck(*lines))
    assert [s.kind for s in m.shells] == ["qdmem", "qdmem1", "qdmem2", "trmem"]
    props = {p.id: p for p in m.shell_properties}
    assert sorted(props) == [1, 2, 3, 4, 9]
    assert props[4].nsm == 0.5
    assert props[9].t == 0.9
    assert all(p.mid1 == 7 for p in props.values())
    assert all(p.mid2 is None for p in props.values())


def test_same_membrane_property_under_two_card_types():
    lines = [*SQUARE, row("CQDMEM", 1, 1, 1, 2, 3, 4), row("CTRMEM", 2, 1, 1, 2, 3)]
    same = read_bdf(deck(*lines, row("PQDMEM", 1, 7, 0.1), row("PTRMEM", 1, 7, 0.1)))
    assert len(same.shell_properties) == 1
    with pytest.raises(BdfError, match=r"PTRMEM 1: shell property id 1 is already defined by PQDMEM at line 8"):
        read_bdf(deck(*lines, row("PQDMEM", 1, 7, 0.1), row("PTRMEM", 1, 7, 0.2)))


def test_pshear_two_per_card_and_msc_form():
    lines = [*SQUARE, row("CSHEAR", 1, 2, 1, 2, 3, 4)]
    m = read_bdf(deck(*lines, row("PSHEAR", 2, 7, 0.14, 0.0, 3, 7, 0.2, 0.1)))
    assert [(p.id, p.t, p.nsm) for p in m.shear_properties] == [(2, 0.14, 0.0), (3, 0.2, 0.1)]
    msc = read_bdf(deck(*lines, row("PSHEAR", 2, 7, 0.14, 0.0, 0.0, 0.0)))
    assert len(msc.shear_properties) == 1
    with pytest.raises(BdfError, match="F1/F2"):
        read_bdf(deck(*lines, row("PSHEAR", 2, 7, 0.14, 0.0, 1.0)))


def test_pbar_second_continuation():
    lines = [
        *SQUARE,
        row("CBAR", 1, 3, 1, 2, 0.0, 0.0, 1.0),
        row("PBAR", 3, 7, 2.0, 0.5, 0.25, 0.1, 0.01, None, "+P1"),
        row("+P1", 1.0, 1.0, -1.0, 1.0, None, None, None, None, "+P2"),
        row("+P2", 0.8, 0.0, 0.05),
    ]
    p = read_bdf(deck(*lines)).bar_properties[0]
    assert (p.A, p.I1, p.I2, p.J, p.nsm, p.k1, p.k2, p.I12) == (2.0, 0.5, 0.25, 0.1, 0.01, 0.8, None, 0.05)


# ---------------------------------------------------------------- elements


def test_crod_two_per_card_and_conrod_property_ids():
    lines = [
        *SQUARE,
        row("CROD", 10, 5, 1, 2, 11, 6, 2, 3),
        row("CONROD", 12, 3, 4, 7, 0.5, 0.02, None, 0.1),
        row("PROD", 5, 7, 1.0),
        row("PROD", 6, 7, 2.0, 0.5),
        row("PSHELL", 40, 7, 0.1),  # the fresh CONROD property id must not collide with any property id
    ]
    m = read_bdf(deck(*lines))
    rods = {r.id: r for r in m.rods}
    assert rods[10].grids == (1, 2)
    assert rods[11].pid == 6
    conrod_pid = rods[12].pid
    assert conrod_pid not in (5, 6, 40)
    prop = next(p for p in m.rod_properties if p.id == conrod_pid)
    assert (prop.mid, prop.A, prop.J, prop.nsm) == (7, 0.5, 0.02, 0.1)
    assert prop.source == "CONROD 12 at line 7"


def test_cbar_g0_baror_and_nastran95_flag():
    lines = [
        *SQUARE,
        row("BAROR", None, 8, None, None, 0.5, 1.0, 0.0, 1),
        row("CBAR", 1, None, 1, 2),  # everything from BAROR
        row("CBAR", 2, 9, 2, 3, 4),  # MSC: integer X1, X2-X3 blank → G0
        row("CBAR", 3, 9, 3, 4, 1, None, None, 2),  # NASTRAN-95 F = 2 → G0
        row("CBAR", 4, 9, 1, 3, 0.0, 0.0, 1.0, 1),  # F = 1 → vector
        row("CBAR", 5, None, 1, 4, None, 0.0, None),  # "zero must be used … to override" BAROR's X2
        row("PBAR", 8, 7, 1.0, 1.0, 1.0),
        row("PBAR", 9, 7, 1.0, 1.0, 1.0),
    ]
    bars = {b.id: b for b in read_bdf(deck(*lines)).bars}
    assert (bars[1].pid, bars[1].v, bars[1].g0) == (8, (0.5, 1.0, 0.0), None)
    assert (bars[2].g0, bars[2].v) == (4, None)
    assert bars[3].g0 == 1
    assert bars[4].v == (0.0, 0.0, 1.0)
    assert (bars[5].pid, bars[5].v) == (8, (0.5, 0.0, 0.0))


def test_baror_g0_default():
    lines = [*SQUARE, row("BAROR", None, 8, None, None, 4), row("CBAR", 1, None, 1, 2), row("PBAR", 8, 7, 1.0)]
    assert read_bdf(deck(*lines)).bars[0].g0 == 4


def test_cbar_pin_flags_are_refused():
    lines = [*SQUARE, row("PBAR", 1, 7, 1.0), row("CBAR", 1, 1, 1, 2, 0.0, 0.0, 1.0, None, "+B"), row("+B", 45)]
    with pytest.raises(BdfError, match=r"CBAR 1: PA: pin flags are not supported") as info:
        read_bdf(deck(*lines))
    assert info.value.line == 8  # the continuation that holds PA


def test_cbar_without_orientation():
    with pytest.raises(BdfError, match="no orientation"):
        read_bdf(deck(*SQUARE, row("PBAR", 1, 7, 1.0), row("CBAR", 1, 1, 1, 2)))


def test_cquad4_ctria3_pid_default_and_unsupported_offsets():
    lines = [
        *SQUARE,
        row("PSHELL", 1, 7, 0.1, 7),
        row("CQUAD4", 1, None, 1, 2, 3, 4, 30.0),
        row("CTRIA3", 2, 1, 1, 2, 3),
    ]
    m = read_bdf(deck(*lines))
    assert m.shells[1].kind == "tria3"
    with pytest.raises(BdfError, match=r"CQUAD4 1 at line 6: property 2 is not defined"):
        read_bdf(deck(*SQUARE, row("CQUAD4", 1, 2, 1, 2, 3, 4)))
    with pytest.raises(BdfError, match=r"CQUAD4 at line 7: CQUAD4 1: ZO"):
        read_bdf(deck(*lines[:6], row("CQUAD4", 1, 1, 1, 2, 3, 4, None, 0.05)))
    with pytest.raises(BdfError, match="per-corner thicknesses"):
        read_bdf(deck(*lines[:6], row("CQUAD4", 1, 1, 1, 2, 3, 4, None, None, "+Q"), row("+Q", None, None, 0.1)))


def test_celas_springs():
    lines = [
        *SQUARE,
        row("CELAS1", 1, 3, 1, 3, 2, 3),
        row("CELAS2", 2, "5.0+4", 2, 1),  # grounded at G2
        row("CELAS2", 3, "1.0+3", None, None, 4, 2),  # grounded at G1: G2 becomes the only end
        row("PELAS", 3, "2.0+5", 0.01, None, 4, 7.0),
    ]
    m = read_bdf(deck(*lines))
    springs = {s.id: s for s in m.springs}
    assert (springs[1].k, springs[1].g1, springs[1].c1, springs[1].g2, springs[1].c2) == (2e5, 1, 3, 2, 3)
    assert (springs[2].g2, springs[2].c2, springs[2].k) == (None, None, 5e4)
    assert (springs[3].g1, springs[3].c1, springs[3].g2) == (4, 2, None)
    assert sorted(p.id for p in m.spring_properties) == [3, 4]


def test_celas1_needs_its_pelas():
    with pytest.raises(BdfError, match=r"CELAS1 1: PELAS 9 is not defined"):
        read_bdf(deck(*SQUARE, row("CELAS1", 1, 9, 1, 3)))


def test_conm2_fields():
    lines = [
        *SQUARE,
        row("CONM2", 20, 1, -1, 10.0, 0.5, 0.0, 0.25, None, "+M"),
        row("+M", 1.0, 0.1, 2.0, 0.2, 0.3, 3.0),
    ]
    mass = read_bdf(deck(*lines)).masses[0]
    assert (mass.id, mass.grid, mass.cid, mass.mass) == (20, 1, -1, 10.0)
    assert mass.offset == (0.5, 0.0, 0.25)
    assert mass.inertia == (1.0, 0.1, 2.0, 0.2, 0.3, 3.0)


def test_conm2_may_share_an_element_id():
    # NASTRAN-95 keeps mass elements apart: d12011a has CBAR 20 and CONM2 20.
    lines = [*SQUARE, row("CROD", 20, 5, 1, 2), row("PROD", 5, 7, 1.0), row("CONM2", 20, 3, None, 2.0)]
    m = read_bdf(deck(*lines))
    assert m.masses[0].id == 20
    assert m.rods[0].id == 20
    assert m.masses[0].source == "CONM2 20 at line 8"


def test_duplicate_element_id():
    lines = [*SQUARE, row("CROD", 1, 5, 1, 2), row("PROD", 5, 7, 1.0), row("CSHEAR", 1, 2, 1, 2, 3, 4)]
    with pytest.raises(BdfError, match=r"CSHEAR at line 8: CSHEAR 1: element id 1 is already used by CROD at line 6"):
        read_bdf(deck(*lines))


def test_undefined_grid_is_reported_with_card_id_and_line():
    with pytest.raises(BdfError, match=r"CROD 1 at line 6: grid 99 is not defined") as info:
        read_bdf(deck(*SQUARE, row("CROD", 1, 5, 1, 99), row("PROD", 5, 7, 1.0)))
    assert (info.value.card, info.value.line) == ("CROD", 6)


def test_undefined_material_and_property():
    with pytest.raises(BdfError, match=r"PROD 5 at line 7: material 8 is not defined"):
        read_bdf(deck(*SQUARE, row("CROD", 1, 5, 1, 2), row("PROD", 5, 8, 1.0)))
    with pytest.raises(BdfError, match=r"CSHEAR 1 at line 6: property 3 is not defined"):
        read_bdf(deck(*SQUARE, row("CSHEAR", 1, 3, 1, 2, 3, 4)))


def test_bad_field_names_card_field_and_line():
    with pytest.raises(BdfError) as info:
        read_bdf(deck(*SQUARE, row("CQUAD4", 12, "1.5", 1, 2, 3, 4)))
    assert str(info.value) == "CQUAD4 at line 6: CQUAD4 12: PID: expected an integer, got '1.5'"


def test_missing_required_field():
    with pytest.raises(BdfError, match=r"PROD 5: A: required field \(field 4\) is blank"):
        read_bdf(deck(*SQUARE, row("PROD", 5, 7)))


def test_model_validation_becomes_bdf_error():
    # A shell with the same grid twice: pydantic's own check, re-raised naming the card.
    with pytest.raises(BdfError, match=r"a grid appears twice"):
        read_bdf(deck(*SQUARE, row("PSHELL", 1, 7, 0.1), row("CQUAD4", 1, 1, 1, 2, 2, 4)))


def test_entity_validation_error_names_the_field():
    with pytest.raises(BdfError, match=r"PROD at line 6: PROD 5: A: Input should be greater than 0"):
        read_bdf(deck(*SQUARE, row("PROD", 5, 7, -1.0)))


# ---------------------------------------------------------------- constraints, loads, solution data


def test_spc_two_triples_spc1_thru_spcadd():
    lines = [
        *SQUARE,
        row("SPC", 1, 1, 123, 0.0, 2, 3, 0.01),
        row("SPC1", 2, 456, 1, "THRU", 4),
        row("SPCADD", 3, 1, 2),
    ]
    m = read_bdf(deck(*lines))
    assert [(e.grid, e.components, e.value) for e in m.spc_sets[1]] == [(1, "123", 0.0), (2, "3", 0.01)]
    assert [e.grid for e in m.spc_sets[2]] == [1, 2, 3, 4]
    assert m.spc_combinations == {3: [1, 2]}
    assert len(m.spc_entries(3)) == 6


def test_force_moment_load():
    lines = [
        *SQUARE,
        row("FORCE", 1, 3, None, 100.0, 0.0, 0.0, -1.0),
        row("MOMENT", 2, 4, 0, 2.5, 1.0),
        row("LOAD", 5, 2.0, 1.0, 1, -0.5, 2),
    ]
    m = read_bdf(deck(*lines))
    f = m.load_sets[1][0]
    assert (f.kind, f.grid, f.cid, f.magnitude, f.direction) == ("force", 3, 0, 100.0, (0.0, 0.0, -1.0))
    assert m.load_sets[2][0].kind == "moment"
    assert m.load_combinations[5].scale == 2.0
    assert m.load_combinations[5].terms == [(1.0, 1), (-0.5, 2)]
    assert [s for s, _ in m.load_terms(5)] == [2.0, -1.0]


def test_load_id_must_differ_from_force_ids():
    lines = [*SQUARE, row("FORCE", 1, 3, None, 1.0, 1.0), row("LOAD", 1, 1.0, 1.0, 1)]
    with pytest.raises(BdfError, match="LOAD needs its own id"):
        read_bdf(deck(*lines))


def test_eigr_and_eigrl():
    lines = [
        *SQUARE,
        row("EIGR", 12, "INV", 30.0, 160.0, 1, 3, 0, "1.-4", "+E"),
        row("+E", "MAX"),
        row("EIGR", 13, "GIV", 0.0, 100.0, 8),  # ND blank: NE is the count
        row("EIGRL", 14, None, 500.0, 10, None, None, None, "MAX"),
        row("EIGRL", 15, None, None, 6),
    ]
    methods = read_bdf(deck(*lines)).eigen_methods
    assert (methods[12].f_min_hz, methods[12].f_max_hz, methods[12].n_modes, methods[12].normalization) == (
        30.0,
        160.0,
        3,
        "max",
    )
    assert methods[13].n_modes == 8
    assert (methods[14].f_max_hz, methods[14].n_modes, methods[14].normalization) == (500.0, 10, "max")
    assert methods[15].normalization == "mass"
    assert methods[15].f_min_hz is None


def test_params_and_suport():
    lines = [
        *SQUARE,
        row("PARAM", "WTMASS", ".00259"),
        row("PARAM", "COUPMASS", 1),
        row("PARAM", "GRDPNT", 0),
        row("SUPORT", 1, 3, 1, 5, 2, 12),
    ]
    m = read_bdf(deck(*lines))
    assert m.params.wtmass == 0.00259
    assert m.params.coupled_mass
    assert [(e.grid, e.components) for e in m.suport] == [(1, "3"), (1, "5"), (2, "12")]
    assert [(s.card, s.line) for s in m.skipped_cards] == [("PARAM", 8)]
    assert "GRDPNT" in m.skipped_cards[0].reason


def test_coupmass_negative_is_lumped():
    assert not read_bdf(deck(*SQUARE, row("PARAM", "COUPMASS", -1))).params.coupled_mass


# ---------------------------------------------------------------- skipped and unsupported cards


@pytest.mark.parametrize(
    "card",
    ["PLOTEL", "CNGRNT", "TSTEP", "TLOAD1", "TLOAD2", "TABDMP1", "DAREA", "DLOAD", "OMIT", "OMIT1", "ASET", "ASET1"],
)
def test_cards_without_effect_are_reported(card):
    m = read_bdf(deck(*SQUARE, row(card, 1, 2, 3)))
    assert [(s.card, s.line) for s in m.skipped_cards] == [(card, 6)]
    assert m.skipped_cards[0].reason


@pytest.mark.parametrize("card", ["CQUAD8", "RBE2", "CBEAM", "MAT2", "RFORCE", "GRAV"])
def test_unsupported_cards(card):
    text = deck(*SQUARE, row(card, 1, 2, 3))
    with pytest.raises(BdfError, match=rf"unsupported card {card} at line 6") as info:
        read_bdf(text)
    assert (info.value.card, info.value.line) == (card, 6)
    m = read_bdf(text, skip_unsupported=True)
    assert [(s.card, s.line, s.reason) for s in m.skipped_cards] == [(card, 6, "unsupported (skipped on request)")]


def test_unknown_param_is_unsupported():
    with pytest.raises(BdfError, match="unsupported card PARAM K6ROT"):
        read_bdf(deck(*SQUARE, row("PARAM", "K6ROT", 100.0)))
