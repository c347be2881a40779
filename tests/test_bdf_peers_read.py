"""Reading NASA's NASTRAN-95 demonstration decks exactly as published (``peers/nastran95``).

The expected values are read off the decks themselves and NASA's write-ups (the card formats in
``um/BULK.TXT``), so they check the reader against NASTRAN's conventions, not against itself.
The decks are vendored in ``tests/data/nastran95`` (or give ``$SLEDYNE_PEERS``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from solver.fe.bdf import read_bdf
from solver.fe.errors import BdfError

PEERS = Path(os.environ.get("SLEDYNE_PEERS", Path(__file__).resolve().parent / "data" / "nastran95"))

pytestmark = pytest.mark.skipif(
    not (PEERS / "d03011a.inp").is_file(),
    reason=f"NASTRAN-95 peer decks not found in {PEERS} (set SLEDYNE_PEERS to the folder holding d03011a.inp)",
)


def peer(*names: str):
    paths = [PEERS / n for n in names]
    return read_bdf(paths if len(paths) > 1 else paths[0])


def skipped(model) -> set[str]:
    return {s.card for s in model.skipped_cards}


def test_d03011a_plate_of_quad1():
    m = peer("d03011a.inp")
    assert len(m.grids) == 231
    assert len(m.shells) == 200
    assert all(s.kind == "quad1" for s in m.shells)
    assert all(s.source.startswith("CQUAD1") for s in m.shells)
    # PQUAD1 23 2 1.0 2 .0833333 _ _ 6.04393: T1 = 1, 12 I / T1³ = 0.9999996, no MID3 (shear rigid).
    (p,) = m.shell_properties
    assert (p.id, p.mid1, p.t, p.mid2, p.mid3) == (23, 2, 1.0, 2, None)
    assert math.isclose(p.bending_ratio, 12 * 0.0833333, rel_tol=1e-14)
    assert math.isclose(p.bending_ratio, 0.9999996, rel_tol=1e-14)
    assert p.nsm == 6.04393
    (mat,) = m.materials
    assert (mat.E, mat.nu, mat.rho) == (3.0e7, 0.3, 200.0)
    assert all(g.ps == "126" for g in m.grids)  # GRDSET 126
    # The half plate is 10 by 20; fields that run together ("10.0000020.00000") still parse.
    assert m.xyz.min(axis=0) == pytest.approx((0, 0, 0))
    assert m.xyz.max(axis=0) == pytest.approx((10, 20, 0))
    assert (m.case.spc, m.case.method) == (37, 5)
    method = m.eigen_methods[5]  # EIGR 5 INV .89 2.4 1 3 0 / MAX
    assert (method.f_min_hz, method.f_max_hz, method.n_modes, method.normalization) == (0.89, 2.4, 3, "max")
    assert len(m.eigen_methods) == 11
    assert skipped(m) == {"CNGRNT", "PLOTEL", "PARAM"}
    # SPC1 set 37: 21 + 21 + 11 + 11 grids over four cards with labelled continuations.
    assert len(m.spc_sets[37]) == 64


def test_d01011a_delta_wing_statics():
    m = peer("d01011a.inp")
    mats = m.material_by_id
    assert (mats[1].E, mats[1].G) == (10.4e6, 4.0e6)  # "10.4  +6" and "4.   +6"
    assert math.isclose(mats[1].nu, 0.3, rel_tol=1e-12)
    assert mats[1].rho == 0.0
    assert mats[2].rho == 2.523e-4
    assert len(m.grids) == 48
    assert all(g.ps == "456" for g in m.grids)
    kinds = [s.kind for s in m.shells]
    assert kinds.count("qdmem") == 14
    assert kinds.count("trmem") == 3
    assert len(m.shear_panels) == 36
    # 12 CROD cards with two rods each, and 36 CONRODs with sections of their own.
    crods = [r for r in m.rods if r.source.startswith("CROD")]
    conrods = [r for r in m.rods if r.source.startswith("CONROD")]
    assert len(crods) == 24
    assert {r.id for r in crods} == set(range(60, 84))
    assert len(conrods) == 36
    property_ids = {p.id for p in [*m.shell_properties, *m.shear_properties]} | {5, 6, 7, 8, 9}
    conrod_pids = {r.pid for r in conrods}
    assert len(conrod_pids) == 36
    assert not conrod_pids & property_ids
    area_of = {p.id: p.A for p in m.rod_properties}
    assert area_of[next(r.pid for r in conrods if r.id == 104)] == 0.03  # CONROD 104 15 16 1 .03
    assert area_of[next(r.pid for r in crods if r.id == 61)] == 3.5  # second rod on "CROD 60 5 1 11 61 6 2 12"
    # FORCE 1 16 0 -1. .0 .0 500.: 500 lb in -z at grid 16.
    (force,) = m.load_sets[1]
    assert force.grid == 16
    assert np.multiply(force.magnitude, force.direction) == pytest.approx((0, 0, -500))
    assert (m.case.spc, m.case.load) == (1, 1)
    assert {e.grid for e in m.spc_sets[1] if e.components == "12"} == {
        1, 2, 3, 4, 5, 6, 21, 22, 23, 24, 25, 26, 41, 42, 43, 44, 45, 61, 62, 63, 64, 81, 82, 83,
    }  # fmt: skip
    assert skipped(m) == {"PARAM"}


def test_d01011a_with_d01011c_modes():
    m = peer("d01011a.inp", "d01011c.inp")
    assert len(m.grids) == 48
    method = m.eigen_methods[12]  # EIGR 12 INV 30.0 160.0 1 3 0 1.-4 / MAX
    assert (method.f_min_hz, method.f_max_hz, method.n_modes, method.normalization) == (30.0, 160.0, 3, "max")
    assert (m.case.spc, m.case.method, m.case.load) == (1, 12, None)
    assert m.title.startswith("DELTA WING")
    assert "RESTART" in m.title
    assert method.source.endswith("of d01011c.inp")


def test_d01014a_qdmem2():
    m = peer("d01014a.inp")
    kinds = [s.kind for s in m.shells]
    assert kinds.count("qdmem2") == 14
    assert kinds.count("trmem") == 3
    assert {p.id: p.t for p in m.shell_properties} == {1: 0.16, 3: 0.16}


def test_d12011a_free_beam():
    m = peer("d12011a.inp")
    assert len(m.grids) == 101
    assert all(g.ps == "1246" for g in m.grids)
    assert len(m.bars) == 100
    assert all(b.v == (10.0, 0.0, 100.0) for b in m.bars)  # BAROR X = (10, 0, 100)
    assert all(b.pid == 17 for b in m.bars)
    (mass,) = m.masses
    assert (mass.grid, mass.mass, mass.inertia[2]) == (1, 10.0, 1666.66)
    (pbar,) = m.bar_properties
    assert (pbar.A, pbar.I1, pbar.I2) == (1.0, 0.083, 0.083)
    assert (m.materials[0].E, m.materials[0].G, m.materials[0].rho) == (10.4e6, 4.0e6, 2.523e-4)
    assert [(e.grid, e.components) for e in m.suport] == [(1, "3"), (1, "5")]
    method = m.eigen_methods[2]  # EIGR 2 INV .0 1500. 5 6 / MASS, continued "PEG" → "+EG"
    assert (method.f_min_hz, method.f_max_hz, method.n_modes, method.normalization) == (0.0, 1500.0, 6, "mass")
    assert m.case.method == 2
    assert skipped(m) == {"DAREA", "OMIT1", "PARAM", "TABDMP1", "TLOAD2", "TSTEP"}


def test_t01301a_free_field():
    m = peer("t01301a.inp")
    xyz = {g.id: g.xyz for g in m.grids}
    assert xyz == {1: (0, 0, 0), 2: (0, 1, 0), 3: (1, 1, 0), 4: (1, 0, 0), 5: (2, 0, 0), 6: (2, 1, 0)}
    (p,) = m.shell_properties
    assert (p.mid1, p.t, p.mid2, p.bending_ratio, p.mid3, p.ts_t) == (100, 0.1, 100, 1.0, 100, 0.8333)
    assert [s.grids for s in m.shells] == [(1, 2, 3, 4), (4, 3, 6, 5)]
    # SPC1,10,123456,1,2 and SPC1,10,6,1,THRU,6.
    assert sorted((e.grid, e.components) for e in m.spc_sets[10]) == [
        (1, "123456"), (1, "6"), (2, "123456"), (2, "6"), (3, "6"), (4, "6"), (5, "6"), (6, "6"),
    ]  # fmt: skip
    (force,) = m.load_sets[20]
    assert (force.grid, force.magnitude, force.direction) == (6, 10.0, (1.0, 1.0, 1.0))
    assert (m.case.spc, m.case.load) == (10, 20)


def test_d02011a_rforce_is_unsupported_unless_skipped():
    with pytest.raises(BdfError, match=r"unsupported card RFORCE at line 102"):
        peer("d02011a.inp")
    m = read_bdf(PEERS / "d02011a.inp", skip_unsupported=True)
    assert ("RFORCE", 102, "unsupported (skipped on request)") in {(s.card, s.line, s.reason) for s in m.skipped_cards}
    # CORD2C 2: origin (0, 10, 0), z up; the ring's 24 grids at r = 11 every 15° (GRDSET CP = 2).
    (c,) = m.coords
    assert c.kind == "cylindrical"
    assert c.origin == (0.0, 10.0, 0.0)
    ring = m.xyz[:24] - np.array([0.0, 10.0, 0.0])
    assert np.linalg.norm(ring, axis=1) == pytest.approx(np.full(24, 11.0), rel=1e-14)
    assert ring[:, 2] == pytest.approx(np.zeros(24), abs=1e-14)
    spacing = np.degrees(np.arccos(np.sum(ring * np.roll(ring, -1, axis=0), axis=1) / 121.0))
    assert spacing == pytest.approx(np.full(24, 15.0), abs=1e-9)
    assert all(g.cd == 2 for g in m.grids)
    assert m.grids[24].ps == "123456"
    assert m.grids[0].ps == "345"
    # BAROR: PID 5 and v = (1, 0, 0) for every CBAR; W1A = W1B = -1 on each continuation.
    assert all(b.pid == 5 for b in m.bars)
    assert all(b.v == (1.0, 0.0, 0.0) for b in m.bars)
    assert all(b.offset_a == (-1.0, 0.0, 0.0) for b in m.bars)
    assert all(b.offset_b == (-1.0, 0.0, 0.0) for b in m.bars)
    assert m.materials[0].nu == pytest.approx(1000.0 / 800.0 - 1.0)
    combo = m.load_combinations[3]  # LOAD 3 1.0 1.0 1 1.0 2
    assert (combo.scale, combo.terms) == (1.0, [(1.0, 1), (1.0, 2)])
    assert [(e.grid, e.components) for e in m.suport] == [(1, "2"), (1, "1"), (13, "2")]
