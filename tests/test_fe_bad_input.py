"""Bad decks get a clear error naming the card, the id and the problem — never a traceback."""

import subprocess
import sys

import pytest

from solver.fe.bdf import read_bdf
from solver.fe.errors import ModelError
from solver.fe.modal import solve_modes
from solver.fe.static import solve_static

GOOD = """\
$ sledyne units = in-lbf-s
SPC = 1
LOAD = 2
BEGIN BULK
GRID    1               0.0     0.0     0.0             6
GRID    2               10.0    0.0     0.0             6
GRID    3               10.0    10.0    0.0             6
GRID    4               0.0     10.0    0.0             6
CQUAD4  7       3       1       2       3       4
PSHELL  3       9       0.1     9               9
MAT1    9       1.0+7           0.3     2.5-4
SPC1    1       123456  1       4
FORCE   2       3       0       100.0   0.0     0.0     1.0
ENDDATA
"""


def bad(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


def test_the_good_deck_solves():
    model = read_bdf(GOOD)
    assert solve_static(model).total_strain_energy > 0
    assert solve_modes(model, 2).frequencies_hz[0] > 0


@pytest.mark.parametrize(
    "old,new,expected",
    [
        (
            "CQUAD4  7       3       1       2       3       4",
            "CQUAD4  7       3       1       2       3       44",
            r"CQUAD4 7.*grid 44 is not defined",
        ),
        (
            "PSHELL  3       9       0.1     9",
            "PSHELL  3       9       0.0     9",
            r"PSHELL.*(line \d+).*T|PSHELL 3.*t",
        ),
        ("MAT1    9       1.0+7", "MAT1    9       -1.0+7", r"MAT1.*9.*(negative|E)"),
        (
            "GRID    3               10.0    10.0    0.0",
            "GRID    3               10.0    0.0     0.0 ",
            r"CQUAD4 7.*(degenerate|coincident|collinear)",
        ),
        ("QUAD4  7 ", "QUAD8  7 ", r"unsupported card CQUAD8 at line"),
    ],
    ids=["missing grid", "zero thickness", "negative modulus", "coincident nodes", "unsupported card"],
)
def test_bad_decks_name_card_id_and_problem(old, new, expected):
    with pytest.raises(ModelError, match=expected):
        model = read_bdf(bad(old, new))
        solve_static(model)


def test_mechanism_is_reported_with_grid_and_direction():
    """A rod hanging off the plate leaves its far end free to swing: a mechanism."""
    deck = bad(
        "ENDDATA",
        "GRID    5               20.0    0.0     0.0             456\nCROD    8       4       2       5\nPROD    4       9       0.5\nENDDATA",
    )
    with pytest.raises(ModelError, match=r"mechanism: grid 5 has no stiffness for translation"):
        solve_static(read_bdf(deck))


def test_unconstrained_model_is_singular_in_statics():
    deck = GOOD.replace("SPC1    1       123456  1       4\n", "SPC1    1       3       1\n")
    with pytest.raises(ModelError, match=r"(singular|not positive definite).*grid"):
        solve_static(read_bdf(deck))


def test_no_mass_is_reported():
    deck = bad("MAT1    9       1.0+7           0.3     2.5-4", "MAT1    9       1.0+7           0.3")
    with pytest.raises(ModelError, match="no mass"):
        solve_modes(read_bdf(deck), 2)


def test_cli_prints_one_line_and_exit_status_2(tmp_path):
    path = tmp_path / "bad.bdf"
    path.write_text(bad("PSHELL  3       9       0.1     9", "PSHELL  3       9       0.0     9"))
    proc = subprocess.run([sys.executable, "-m", "cli", "static", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert proc.stderr.startswith("sledyne static: error: PSHELL")
