"""Measured profiles: CSV round trip of a known sinusoid, and bad files named by line and problem."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from solver.rail.measured import ProfileDataError, read_csv
from solver.rail.spec import MeasuredProfileSpec, build_profile

RUN = dict(velocity=24000.0, duration=2.001, units="in-lbf-s")  # 4923 stations over 49214 in


def _write(path, rows, header="station,right,left"):
    lines = [header] + [",".join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_sinusoid_round_trip(tmp_path):
    # Survey every 2 in of a = 0.05 in, wavelength 500 in (right) and 320 in (left), over 50,000 in.
    a, lam_r, lam_l, h = 0.05, 500.0, 320.0, 2.0
    x = np.arange(0.0, 50_000.0 + h, h)
    f = _write(
        tmp_path / "survey.csv",
        np.column_stack([x, a * np.sin(2 * np.pi * x / lam_r), a * np.cos(2 * np.pi * x / lam_l)]),
    )
    p = build_profile(MeasuredProfileSpec(path=str(f)), **RUN)
    assert p.kind == "measured"
    assert p.tracks == ("right", "left")
    assert p.seeds == ()
    xs = np.arange(p.n_stations) * p.spacing
    # Straight-line interpolation error bound: h^2/8 * max|y''| = h^2/8 * a (2 pi / lambda)^2.
    tol_l = h**2 / 8 * a * (2 * np.pi / lam_l) ** 2
    assert (
        np.max(np.abs(p.heights[0, 0] - a * np.sin(2 * np.pi * xs / lam_r))) <= h**2 / 8 * a * (2 * np.pi / lam_r) ** 2
    )
    assert np.max(np.abs(p.heights[0, 1] - a * np.cos(2 * np.pi * xs / lam_l))) <= tol_l
    assert any("sha256" in n for n in p.notes)


def test_survey_on_the_stations_is_reproduced_exactly(tmp_path):
    spacing = 10.0
    x = np.arange(200) * spacing
    rows = np.column_stack([x, np.sin(x / 37.0), np.cos(x / 23.0)])
    spec = MeasuredProfileSpec(path=str(_write(tmp_path / "s.csv", rows)), spacing=spacing)
    p = build_profile(spec, stations=200, units="in-lbf-s")
    np.testing.assert_array_equal(p.heights[0].T, rows[:, 1:])


def test_start_offset_and_inline_rows():
    rows = [(100.0, 0.0, 1.0), (200.0, 1.0, 3.0), (300.0, 2.0, 5.0)]
    p = build_profile(MeasuredProfileSpec(rows=rows, start=150.0, spacing=25.0), stations=5, units="in-lbf-s")
    np.testing.assert_allclose(p.heights[0, 0], [0.5, 0.75, 1.0, 1.25, 1.5])
    np.testing.assert_allclose(p.heights[0, 1], [2.0, 2.5, 3.0, 3.5, 4.0])


def test_comments_blank_lines_and_header_case(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text("# survey 2024\n\n Station , Right , LEFT \n0,0,0\n# mid comment\n10,1,2\n")
    s = read_csv(f)
    assert s.station.tolist() == [0.0, 10.0]
    assert s.left.tolist() == [0.0, 2.0]


BAD = [
    ("station,right\n0,0\n1,1\n", r"line 1: expected the header 'station,right,left'"),
    ("x,right,left\n0,0,0\n", r"line 1: expected the header"),
    ("station,right,left\n0,0,0\n1,1\n", r"line 3: expected 3 fields"),
    ("station,right,left\n0,0,0\n1,1,1,1\n", r"line 3: expected 3 fields"),
    ("station,right,left\n0,0,0\n1,abc,0\n", r"line 3: right 'abc' is not a number"),
    ("station,right,left\n0,0,0\n1,nan,0\n", r"line 3: right is nan; every value must be finite"),
    ("station,right,left\n0,0,0\n1,0,inf\n", r"line 3: left is inf"),
    (
        "station,right,left\n0,0,0\n2,0,0\n1,0,0\n",
        r"line 4: station 1 is not greater than the previous station 2 \(.*line 3\)",
    ),
    ("station,right,left\n0,0,0\n0,1,1\n", r"line 3: station 0 is not greater"),
    ("station,right,left\n0,0,0\n", r"at least 2 rows"),
    ("", r"empty file"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_files_are_rejected_with_line_and_problem(tmp_path, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ProfileDataError, match=message):
        read_csv(f)


def test_too_short_for_the_run(tmp_path):
    f = _write(tmp_path / "short.csv", [(0, 0, 0), (1000, 0, 0), (40_000, 0, 0)])
    with pytest.raises(
        ProfileDataError,
        match=r"line 4: the survey ends at station 40000 but the run needs stations up to 49214.*too short",
    ):
        build_profile(MeasuredProfileSpec(path=str(f)), **RUN)


def test_run_starting_before_the_survey(tmp_path):
    f = _write(tmp_path / "late.csv", [(100, 0, 0), (60_000, 0, 0)])
    with pytest.raises(ProfileDataError, match="before the first survey station"):
        build_profile(MeasuredProfileSpec(path=str(f), start=0.0), **RUN)


def test_missing_file_and_non_utf8(tmp_path):
    with pytest.raises(ProfileDataError, match="cannot read measured profile"):
        read_csv(tmp_path / "nope.csv")
    f = tmp_path / "latin.csv"
    f.write_bytes(b"station,right,left\n0,0,\xe9\n")
    with pytest.raises(ProfileDataError, match="not UTF-8"):
        read_csv(f)


def test_bad_inline_rows_named_by_row():
    with pytest.raises(ValidationError, match=r"row 3: station 1 is not greater"):
        MeasuredProfileSpec(rows=[(0, 0, 0), (2, 0, 0), (1, 0, 0)])
    with pytest.raises(ValidationError, match="exactly one of path and rows"):
        MeasuredProfileSpec()
    with pytest.raises(ValidationError):
        MeasuredProfileSpec(rows=[(0, 0, math.nan), (1, 0, 0)])
