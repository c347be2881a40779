"""The NASTRAN bulk-data reader: numbers, field formats, continuations, control, sources, load_model.

Decks are built inline; expected values come from the card formats in NASA's NASTRAN-95 User's
Manual (um/BULK.TXT), not from the reader's output. Each card's mapping: tests/test_bdf_cards.py.
"""

from __future__ import annotations

import json
import math

import pytest
from bdf_decks import SQUARE, deck, row

from solver.fe.bdf import read_bdf
from solver.fe.bdf.fields import parse_integer, parse_real
from solver.fe.errors import BdfError, ModelError
from solver.fe.io import load_model

# ---------------------------------------------------------------- numbers


@pytest.mark.parametrize(
    "text, value",
    [
        ("1.04+7", 1.04e7),
        (".2523-3", 0.2523e-3),
        ("-1.-4", -1.0e-4),
        ("7.0", 7.0),
        (".7E1", 7.0),
        ("0.7+1", 7.0),
        ("70.-1", 7.0),
        ("7.0D0", 7.0),
        ("1.23E+4", 1.23e4),
        ("12", 12.0),  # integers are accepted where reals are expected
        ("-3", -3.0),
    ],
)
def test_real_syntax(text, value):
    assert parse_real(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("text", ["ABC", "1.2.3", "1.0E", "1-", "", "E5", "1.0+999"])
def test_not_a_real(text):
    assert parse_real(text) is None


def test_integer_syntax():
    assert parse_integer("+12") == 12
    assert parse_integer("-7") == -7
    assert parse_integer("1.0") is None


def test_embedded_blanks_are_ignored_in_fixed_fields():
    # d01011a's MAT1 1: "10.4  +6" in field 3 and "4.   +6" in field 4.
    m = read_bdf(deck(*SQUARE[:1], "MAT1    1       10.4  +64.   +6"))
    assert math.isclose(m.materials[0].E, 10.4e6, rel_tol=1e-15)
    assert math.isclose(m.materials[0].G, 4.0e6, rel_tol=1e-15)
    assert m.materials[0].nu == pytest.approx(10.4 / (2 * 4.0) - 1.0, rel=1e-12)


# ---------------------------------------------------------------- field formats


def test_small_field():
    m = read_bdf(deck(row("GRID", 5, None, 1.5, "-2.5", ".25-1", None, 123)))
    g = m.grids[0]
    assert g.id == 5
    assert g.xyz == pytest.approx((1.5, -2.5, 0.025))
    assert g.ps == "123"


def test_large_field_with_continuation():
    lines = [
        row("GRID*", 12, None, "1.234567890123", "-2.5", "*G12", large=True),
        row("*G12", "3.75", 0, 246, large=True),
    ]
    g = read_bdf(deck(*lines)).grids[0]
    assert g.xyz == pytest.approx((1.234567890123, -2.5, 3.75), rel=1e-15)
    assert (g.cd, g.ps) == (0, "246")


def test_large_field_then_small_continuation():
    # UM 2.4.1.1: a pair of large-field lines may point to a small-field continuation.
    lines = [
        row("CBAR*", 1, 9, 1, 2, "*B1", large=True),
        row("*B1", 0.0, 0.0, 1.0, None, "+B2", large=True),
        row("+B2", None, None, 0.5, 0.0, 0.0, 0.5, 0.0, 0.0),
    ]
    m = read_bdf(deck(*SQUARE, row("PBAR", 9, 7, 1.0, 1.0, 1.0, 1.0), *lines))
    bar = m.bars[0]
    assert bar.v == (0.0, 0.0, 1.0)
    assert bar.offset_a == (0.5, 0.0, 0.0)
    assert bar.offset_b == (0.5, 0.0, 0.0)


def test_free_field_and_equal_sign_duplication():
    # t01301a: "GRID,1,,0.0" then "=,2,,0.0,1.0" (= repeats the previous card's name).
    m = read_bdf(
        deck("GRID,1,,0.0", "=,2,,0.0,1.0", "=,3,=,=,2.0,3.0", "GRID,4,,1.0 2.0 3.0,,==", "GRID,5 , , 1., 2., 3.")
    )
    xyz = {g.id: g.xyz for g in m.grids}
    assert xyz == {1: (0, 0, 0), 2: (0, 1, 0), 3: (0, 2, 3), 4: (1, 2, 3), 5: (1, 2, 3)}


def test_free_field_double_equal_copies_trailing_fields():
    m = read_bdf(deck("GRID,1,,1.0,2.0,3.0,,345", "=,2,=="))
    assert m.grids[1].xyz == (1.0, 2.0, 3.0)
    assert m.grids[1].ps == "345"


def test_free_field_continuation_and_large_free_field():
    m = read_bdf(
        deck(
            *SQUARE,
            "CORD2R,3,,0.,0.,0.,0.,0.,1.",
            ",1.,0.,0.",
            "GRID*,9,3,1.0,2.0,+X",
            "*X,3.0",
        )
    )
    assert m.coords[0].id == 3
    assert m.grid_index[9] == 4
    assert m.grids[4].xyz == pytest.approx((1.0, 2.0, 3.0))


def test_free_field_generation_commands_are_refused_clearly():
    with pytest.raises(BdfError, match=r"line 2: free-field generation command '\*\(1\)'"):
        read_bdf(deck("GRID,1,,0.0", "=,*(1),,1.0"))


def test_tabs_comments_and_cr_line_ends():
    text = "$ a comment\rGRID\t1\t\t1.0\t2.0\t3.0 $ trailing comment\rGRID\t2\t\t4.\t5.\t6.\r"
    m = read_bdf(text)
    assert [g.xyz for g in m.grids] == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)]
    assert m.grids[1].source == "GRID 2 at line 3"


def test_crlf_and_stop_at_enddata():
    text = deck("BEGIN BULK", row("GRID", 1, None, 1.0), "ENDDATA", "GRID    garbage after ENDDATA").replace(
        "\n", "\r\n"
    )
    assert len(read_bdf(text).grids) == 1


# ---------------------------------------------------------------- continuations


def test_continuation_by_label_when_not_adjacent():
    # NASTRAN-95 sorted the bulk data, so a continuation need not follow its parent; columns 74-80
    # of field 10 match columns 2-8 of the continuation (column 73 is not referenced).
    lines = [
        row("CORD2R", 5, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "CAXIS"),
        row("GRID", 1, None, 0.0),
        row("+AXIS", 0.0, 1.0, 0.0),  # C on +y: the system's x axis is basic y
        row("GRID", 2, 5, 1.0, 0.0, 0.0),
    ]
    m = read_bdf(deck(*lines))
    assert m.coords[0].axes[0] == pytest.approx((0.0, 1.0, 0.0))
    assert m.grids[1].xyz == pytest.approx((0.0, 1.0, 0.0))


def test_continuation_by_label_before_its_parent():
    lines = [row("+AXIS", 0.0, 1.0, 0.0), row("CORD2R", 5, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "+AXIS")]
    m = read_bdf(deck(*lines, row("GRID", 1, None, 0.0)))
    assert m.coords[0].axes[0] == pytest.approx((0.0, 1.0, 0.0))


def test_adjacent_continuation_with_blank_field_one():
    lines = [row("SPC1", 3, 123, 1, 2, 3, 4, 5, 6), row("", 7, 8)]
    grids = [row("GRID", i, None, float(i)) for i in range(1, 9)]
    m = read_bdf(deck(*grids, *lines))
    assert [e.grid for e in m.spc_sets[3]] == [1, 2, 3, 4, 5, 6, 7, 8]


def test_orphan_continuation_is_an_error():
    with pytest.raises(BdfError, match=r"continuation '\+ZZ' has no parent card") as info:
        read_bdf(deck("+ZZ     1"))
    assert info.value.line == 1


# ---------------------------------------------------------------- executive and case control


def test_case_control_title_and_subcases():
    text = deck(
        "ID TEST,DECK",
        "SOL 101",
        "CEND",
        "TITLE = A TEST DECK",
        "SPC = 1",
        "LOAD = 5 $ the global load",
        "SPCFORCE = ALL",
        "SUBCASE 1",
        "  LOAD = 7",
        "SUBCASE 2",
        "  SPC = 3",
        "  LOAD = 9",
        "  METH = 4",
        "BEGIN BULK",
        row("GRID", 1, None, 0.0),
        "ENDDATA",
    )
    m = read_bdf(text)
    assert m.title == "A TEST DECK"
    assert (m.case.spc, m.case.load, m.case.method) == (3, 7, 4)


def test_case_control_bad_set_id():
    with pytest.raises(BdfError, match=r"SPC = ALL.*set id") as info:
        read_bdf(deck("CEND", "SPC = ALL", "BEGIN BULK", row("GRID", 1), "ENDDATA"))
    assert info.value.line == 2


@pytest.mark.parametrize("units", ["in-lbf-s", "m-N-s", "mm-N-s", "ft-lbf-s"])
def test_units_comment(units):
    m = read_bdf(deck(f"$ sledyne units = {units}", "BEGIN BULK", row("GRID", 1), "ENDDATA"))
    assert (m.units, m.units_declared) == (units, True)


def test_units_default_is_assumed_not_declared():
    m = read_bdf(deck(row("GRID", 1)))
    assert (m.units, m.units_declared) == ("in-lbf-s", False)


def test_unknown_units():
    with pytest.raises(BdfError, match="unknown unit system 'furlong-s'"):
        read_bdf(deck("$ sledyne units = furlong-s", row("GRID", 1)))


# ---------------------------------------------------------------- sources


def test_source_text_list_of_files_and_errors(tmp_path):
    bulk = tmp_path / "bulk.dat"
    bulk.write_text(deck("CEND", "SPC = 1", "BEGIN BULK", *SQUARE, "ENDDATA"))
    modes = tmp_path / "modes.dat"
    modes.write_text(
        deck("CEND", "TITLE = MODES", "METHOD = 3", "BEGIN BULK", row("EIGRL", 3, None, None, 4), "ENDDATA")
    )
    m = read_bdf([bulk, str(modes)])
    assert (m.title, m.case.spc, m.case.method, len(m.grids)) == ("MODES", None, 3, 4)
    assert m.grids[0].source == "GRID 1 at line 4 of bulk.dat"
    with pytest.raises(BdfError, match="cannot read"):
        read_bdf(tmp_path / "missing.bdf")


def test_no_raw_exception_escapes_on_garbage():
    for text in [
        "GRID\n",
        "GRID    x\n",
        ",,,\n",
        "CBAR*   1\n",
        "+\n",
        "EIGR    1\n",
        "SPC1    1       1       THRU\n",
    ]:
        with pytest.raises(ModelError):
            read_bdf(text)


# ---------------------------------------------------------------- load_model


def test_load_model_dispatch(tmp_path):
    path = tmp_path / "square.bdf"
    path.write_text(deck(*SQUARE))
    assert len(load_model(path).grids) == 4
    native = {"grids": [{"id": 1, "xyz": [0, 0, 0]}], "units": "m-N-s"}
    (tmp_path / "m.json").write_text(json.dumps(native))
    (tmp_path / "m.yaml").write_text("grids:\n  - {id: 1, xyz: [0, 0, 0]}\nunits: m-N-s\n")
    assert load_model(tmp_path / "m.json").units == load_model(tmp_path / "m.yaml").units == "m-N-s"
    with pytest.raises(ModelError, match=r"unknown model file extension '\.stl'"):
        load_model(tmp_path / "m.stl")


def test_load_model_validation_names_the_field_path(tmp_path):
    bad = {
        "grids": [{"id": 1, "xyz": [0, 0, 0]}, {"id": 2, "xyz": [1, 0, 0]}, {"id": 3, "xyz": [1, 1, 0]}],
        "shells": [{"id": i, "pid": 1, "kind": "tria3", "grids": [1, 2, 3]} for i in range(1, 4)]
        + [{"id": 4, "pid": "one", "kind": "tria3", "grids": [1, 2, 3]}],
    }
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ModelError, match=r"shells\.3\.pid: Input should be a valid integer"):
        load_model(tmp_path / "bad.json")
    (tmp_path / "broken.yaml").write_text("grids: [\n")
    with pytest.raises(ModelError, match="not valid YAML"):
        load_model(tmp_path / "broken.yaml")


def test_angles_are_degrees():
    lines = [row("CORD2C", 1, None, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, "+C"), row("+C", 1.0), row("GRID", 1, 1, 1.0, 30.0)]
    g = read_bdf(deck(*lines)).grids[0]
    assert g.xyz == pytest.approx((math.cos(math.pi / 6), 0.5, 0.0))
