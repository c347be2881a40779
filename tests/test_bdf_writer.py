"""The NASTRAN deck writer: number formatting, deck layout, and write → read round trips.

Sixteen columns hold 13 significant digits of a positive real with a one-digit exponent and 12 of
a negative one (``-1.23456789012-4``), so a round trip is good to 5e-12 relative at worst for
magnitudes 1e-9 … 1e10, and 5e-11 out to 1e±99 (where the exponent takes a third column).
"""

from __future__ import annotations

import io
import itertools
import math
import os
from pathlib import Path

import numpy as np
import pytest

from solver.fe import model as fe
from solver.fe.bdf import bdf_text, read_bdf, write_bdf
from solver.fe.bdf.fields import parse_real
from solver.fe.bdf.writer import real16, real_field, small_field_card
from solver.fe.errors import ModelError

REL = 5e-12
PEERS = Path(os.environ.get("SLEDYNE_PEERS", Path(__file__).resolve().parent / "data" / "nastran95"))


# ---------------------------------------------------------------- numbers


@pytest.mark.parametrize("exponents, rel", [((-9, 10), REL), ((-99, 100), 10 * REL)])
def test_real16_round_trips_within_16_columns(exponents, rel):
    rng = np.random.default_rng(2024)
    mantissas = rng.uniform(1, 10, 2000) * rng.choice([-1, 1], 2000)
    values = mantissas * 10.0 ** rng.integers(*exponents, 2000)  # |x| in [1e-9, 1e10) or [1e-99, 1e100)
    for x in values:
        text = real16(float(x))
        assert len(text) <= 16
        assert "." in text
        assert math.isclose(parse_real(text), x, rel_tol=rel), (x, text)


@pytest.mark.parametrize("x", [0.0, 1.0, -2.5, 1.0e-5, 10.4e6, 0.2523e-3, 123456.789, 1.0e300])
def test_real16_is_exact_when_the_shortest_repr_fits(x):
    assert parse_real(real16(x)) == x


def test_real16_uses_nastran_syntax():
    assert (real16(1.0e-5), real16(-2.5e-12), real16(3.0)) == ("1.-5", "-2.5-12", "3.0")
    with pytest.raises(ModelError, match="non-finite"):
        real16(float("nan"))


# ---------------------------------------------------------------- a model with every entity


def _rotation(rng) -> tuple:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 2] *= -1
    return tuple(tuple(float(v) for v in row) for row in q.T)


def full_model() -> fe.StructuralModel:
    rng = np.random.default_rng(7)

    def r(scale: float = 1.0) -> float:
        return float(scale * rng.uniform(0.1, 1.0) * rng.choice([-1, 1]))

    coords = [
        fe.CoordSystem(id=1, kind="rectangular", origin=(r(100), r(100), r(100)), axes=_rotation(rng)),
        fe.CoordSystem(id=2, kind="cylindrical", origin=(r(), r(), r()), axes=_rotation(rng)),
        fe.CoordSystem(id=3, kind="spherical", origin=(0.0, 0.0, 0.0), axes=_rotation(rng)),
    ]
    grids = [fe.Grid(id=i, xyz=(r(50), r(50), r(50)), cd=i % 4, ps="" if i % 3 else "456") for i in range(1, 9)]
    materials = [
        fe.Material(id=1, E=7.1e10 * (1 + r(0.01)), G=2.6e10 * (1 + r(0.01)), nu=0.33 + r(0.01), rho=2.7e-9),
        fe.Material(id=2, E=1.04e7, G=4.0e6, rho=2.523e-4),
    ]
    shell_properties = [
        fe.ShellProperty(
            id=10, mid1=1, t=0.144 + r(1e-3), mid2=1, bending_ratio=37.2 + r(), mid3=2, ts_t=0.93, nsm=r(1e-4) ** 2
        ),
        fe.ShellProperty(id=11, mid1=None, t=0.31, mid2=2, bending_ratio=1.0, mid3=None, ts_t=0.833333, nsm=0.0),
        fe.ShellProperty(id=12, mid1=2, t=0.16 + r(1e-3), mid2=None, nsm=1.5e-5),
        fe.ShellProperty(id=13, mid1=1, t=0.126, mid2=1, bending_ratio=89.4 + r(), mid3=2, ts_t=15.9, nsm=8.7e-6),
    ]
    shells = [
        fe.Shell(id=100, pid=10, kind="quad4", grids=(1, 2, 3, 4)),
        fe.Shell(id=106, pid=13, kind="quad1", grids=(1, 2, 3, 4)),
        fe.Shell(id=101, pid=11, kind="tria3", grids=(1, 2, 3)),
        fe.Shell(id=102, pid=12, kind="qdmem", grids=(5, 6, 7, 8)),
        fe.Shell(id=103, pid=12, kind="qdmem1", grids=(5, 6, 7, 8)),
        fe.Shell(id=104, pid=12, kind="qdmem2", grids=(5, 6, 7, 8)),
        fe.Shell(id=105, pid=12, kind="trmem", grids=(5, 6, 7)),
    ]
    return fe.StructuralModel(
        title="ROUND TRIP OF EVERY ENTITY",
        units="mm-N-s",
        coords=coords,
        grids=grids,
        materials=materials,
        rod_properties=[fe.RodProperty(id=5, mid=1, A=r(2) ** 2, J=0.01, nsm=1e-3)],
        bar_properties=[fe.BarProperty(id=6, mid=1, A=1.5, I1=0.3, I2=0.2, I12=r(0.01), J=0.4, nsm=0.02, k1=0.85)],
        shear_properties=[fe.ShearProperty(id=7, mid=2, t=0.063 + r(1e-4), nsm=2e-6)],
        shell_properties=shell_properties,
        spring_properties=[fe.SpringProperty(id=20, k=-1.25e5)],
        rods=[fe.Rod(id=1, pid=5, grids=(1, 5))],
        bars=[
            fe.Bar(
                id=2,
                pid=6,
                grids=(2, 6),
                v=(r(), r(), r()),
                offset_a=(r(0.1), 0.0, r(0.1)),
                offset_b=(0.0, r(0.1), 0.0),
            ),
            fe.Bar(id=3, pid=6, grids=(3, 7), g0=8),
        ],
        shear_panels=[fe.ShearPanel(id=4, pid=7, grids=(1, 2, 6, 5))],
        shells=shells,
        springs=[fe.Spring(id=200, k=4.8e5 + r(), g1=1, c1=3, g2=5, c2=3), fe.Spring(id=201, k=1.0e4, g1=8, c1=2)],
        masses=[
            fe.ConcentratedMass(id=300, grid=1, mass=0.25 + r(0.01), inertia=(1.0, -0.1, 2.0, 0.05, r(0.1), 3.0)),
            fe.ConcentratedMass(id=301, grid=2, mass=10.0, cid=-1, offset=(r(10), r(10), r(10))),
            fe.ConcentratedMass(id=302, grid=3, mass=1.0e-3, cid=1, offset=(0.5, 0.0, -0.5)),
        ],
        spc_sets={
            1: [fe.SpcEntry(grid=1, components="123456"), fe.SpcEntry(grid=2, components="3", value=1.0e-3)],
            2: [fe.SpcEntry(grid=g, components="6") for g in range(3, 9)],
        },
        spc_combinations={9: [1, 2]},
        load_sets={
            1: [fe.PointLoad(grid=4, cid=1, magnitude=r(1e3), direction=(r(), r(), r()))],
            2: [fe.PointLoad(grid=5, kind="moment", magnitude=-2.5, direction=(0.0, 1.0, 0.0))],
        },
        load_combinations={3: fe.LoadCombination(scale=1.5, terms=[(1.0, 1), (-2.0, 2)])},
        eigen_methods={
            7: fe.EigenMethod(f_max_hz=500.0, n_modes=12, normalization="max"),
            8: fe.EigenMethod(f_min_hz=0.1, normalization="mass"),
        },
        suport=[fe.SpcEntry(grid=3, components="12")],
        params=fe.Params(wtmass=0.00259, coupled_mass=True),
        case=fe.CaseControl(spc=9, method=7, load=3),
    )


def assert_same(a, b, path: str = "model") -> None:
    """Every number equal to REL relative (1e-11 absolute near zero), everything else equal."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}.{i}")
    elif isinstance(a, float) and not isinstance(b, str):
        assert b is not None, f"{path}: {a!r} != {b!r}"
        assert math.isclose(a, b, rel_tol=REL, abs_tol=1e-11), f"{path}: {a!r} != {b!r}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def comparable(model: fe.StructuralModel) -> dict:
    """The model without what a deck does not carry: where things came from, skipped cards."""
    data = model.model_dump(exclude={"skipped_cards", "units_declared"})
    return _drop_sources(data)


def _drop_sources(x):
    if isinstance(x, dict):
        return {k: _drop_sources(v) for k, v in x.items() if k != "source"}
    if isinstance(x, list):
        return [_drop_sources(v) for v in x]
    return x


def test_round_trip_of_every_entity():
    model = full_model()
    text = bdf_text(model)
    back = read_bdf(text)
    assert_same(comparable(model), comparable(back))
    assert back.units_declared
    assert back.skipped_cards == []


def test_deck_layout():
    lines = bdf_text(full_model(), solution="modes").splitlines()
    assert lines[0] == "$ sledyne units = mm-N-s"
    begin = lines.index("BEGIN BULK")
    control = lines[:begin]
    assert "SOL 103" in control
    assert "CEND" in control
    assert "TITLE = ROUND TRIP OF EVERY ENTITY" in control
    assert {"SPC = 9", "LOAD = 3", "METHOD = 7"} <= set(control)
    bulk = lines[begin + 1 :]
    assert bulk[-1] == "ENDDATA"
    cards = [line for line in bulk[:-1] if not line.startswith("*")]
    assert all(c[:8].rstrip().endswith("*") for c in cards)  # large field throughout: NAME* in field 1
    assert all(len(line) <= 80 for line in bulk)
    # UM 2.4.1.1: each continuation repeats, in columns 2-8, columns 74-80 of the line before it,
    # and a large-field card is an even number of lines.
    for before, line in itertools.pairwise(bulk):
        if line.startswith("*"):
            assert before[73:80].strip() == line[1:8].strip() != ""
    starts = [i for i, line in enumerate(bulk) if not line.startswith("*")]
    assert all((b - a) % 2 == 0 for a, b in itertools.pairwise(starts))


def test_kinds_keep_their_cards():
    text = bdf_text(full_model())
    names = {line[:8].rstrip().rstrip("*") for line in text.splitlines() if line[:1].isalpha() and "*" in line[:8]}
    assert {"CQUAD4", "CTRIA3", "PSHELL", "CQDMEM", "CQDMEM1", "CQDMEM2", "CTRMEM"} <= names
    assert {"PQDMEM", "PQDMEM1", "PQDMEM2", "PTRMEM", "CORD2R", "CORD2C", "CORD2S", "EIGRL", "CELAS2"} <= names


def test_inertial_load_case_as_force_cards(tmp_path):
    model = full_model()
    loads = [fe.PointLoad(grid=g, magnitude=-(g * 12.5), direction=(0.0, 0.0, 1.0)) for g in range(1, 9)]
    path = tmp_path / "inertial.bdf"
    write_bdf(model, path, loads=loads, title="SLEDNAS LOAD CASE 1", spc_set=1)
    back = read_bdf(path)
    new_id = max([*model.load_sets, *model.load_combinations]) + 1  # a set id nothing else uses
    assert (back.case.load, back.case.spc, back.title) == (new_id, 1, "SLEDNAS LOAD CASE 1")
    assert [(p.grid, p.magnitude, p.direction) for p in back.load_sets[new_id]] == [
        (p.grid, p.magnitude, p.direction) for p in loads
    ]
    assert "SOL 101" in path.read_text()
    stream = io.StringIO()
    write_bdf(model, stream, loads=loads, load_set_id=77)
    assert read_bdf(stream.getvalue()).case.load == 77
    with pytest.raises(ModelError, match="load set 1 already exists"):
        write_bdf(model, io.StringIO(), loads=loads, load_set_id=1)


def test_modes_deck_needs_a_method():
    model = full_model().model_copy(update={"eigen_methods": {}, "case": fe.CaseControl()})
    with pytest.raises(ModelError, match="eigenvalue method"):
        bdf_text(model, solution="modes")
    with pytest.raises(ModelError, match="solution must be"):
        bdf_text(model, solution="transient")


def test_membrane_element_on_a_plate_property_gets_its_own_card():
    base = full_model()
    # The sandwich property 10 also carries a QDMEM: PQDMEM can hold only MID, T and NSM.
    shells = [*base.shells[:2], fe.Shell(id=102, pid=10, kind="qdmem", grids=(5, 6, 7, 8))]
    model = base.model_copy(update={"shells": shells})
    back = read_bdf(bdf_text(model))
    qdmem = back.shells[2]
    assert qdmem.kind == "qdmem"
    assert qdmem.pid not in {p.id for p in base.shell_properties}
    membrane = next(p for p in back.shell_properties if p.id == qdmem.pid)
    original = base.shell_properties[0]
    assert (membrane.mid1, membrane.mid2) == (original.mid1, None)
    assert math.isclose(membrane.t, original.t, rel_tol=REL)
    assert math.isclose(membrane.nsm, original.nsm, rel_tol=REL)
    assert_same(_drop_sources(original.model_dump()), _drop_sources(back.shell_properties[0].model_dump()))


@pytest.mark.parametrize("deck", ["d03011a.inp", "d01011a.inp", "d12011a.inp", "t01301a.inp"])
def test_peer_decks_survive_write_and_read(deck):
    if not (PEERS / deck).is_file():
        pytest.skip(f"NASTRAN-95 peer deck {deck} not found in {PEERS} (set SLEDYNE_PEERS)")
    model = read_bdf(PEERS / deck)
    back = read_bdf(bdf_text(model))
    assert_same(comparable(model), comparable(back))


def test_compact_reals_for_small_fields():
    """The style of a hand-written small-field deck (the bundled sled's): shortest of the closest."""
    values = (0.33, 45000.0, 10.5e6, 0.0, -0.0, 2.59e-4, 1234567.0)
    texts = [real_field(x, 7, compact=True) for x in values]
    assert texts == [".33", "4.5+4", "1.05+7", "0.", "0.", "2.59-4", "1.235+6"]


def test_small_field_card_with_a_continuation():
    lines = small_field_card("EIGR", [10, "INV", 0.0, 400.0, 6, 6, None, None, "MAX"], "EIG")
    assert lines == [f"{'EIGR    10      INV     0.      400.    6       6':<72}+EIG1", "+EIG1   MAX"]
    with pytest.raises(ModelError, match="does not fit"):
        small_field_card("GRID", ["TOOLONGNAME"])
