"""Eq. (41) and the static analysis of its loads (Table 3), checked by hand and by mechanics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.modal_model import ModalModel
from solver.ride.equations import build_system
from solver.ride.inertial import (
    force_cards,
    grid_loads,
    inertial_loads,
    static_case,
    write_load_cases,
    write_static_deck,
)

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "examples" / "mx_forebody_a.bdf"
SLIPPERS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}


def test_eq_41_by_hand():
    # three masses at x = 0, 10, 20 (m = 1, 2, 3): x_cg = 80/6 = 13.3333…
    modal = ModalModel(
        stations=[0.0, 10.0, 20.0],
        masses=[1.0, 2.0, 3.0],
        frequencies_hz=[50.0],
        generalized_mass=[10.0],
        phi=[[0.5], [-1.0], [0.25]],
        slippers=[{"name": "F1", "x": 20.0}, {"name": "A1", "x": 0.0}],
    )
    system = build_system(modal, slipper_stiffness={"F1": 1e5, "A1": 1e5}, slipper_gap={"F1": 0.1, "A1": 0.1},
                          slipper_damping={"F1": 0.0, "A1": 0.0})  # fmt: skip
    zdd, thdd, qdd = 2.0, 0.3, -4.0
    xcg = 80.0 / 6.0
    expected = [
        -1.0 * (2.0 + (0.0 - xcg) * 0.3 + 0.5 * -4.0),
        -2.0 * (2.0 + (10.0 - xcg) * 0.3 - 1.0 * -4.0),
        -3.0 * (2.0 + (20.0 - xcg) * 0.3 + 0.25 * -4.0),
    ]
    assert inertial_loads(system, [zdd, thdd, qdd]) == pytest.approx(expected, rel=1e-14)
    # a pure bounce acceleration loads every mass point with −m_i z̈, a pure pitch one sums to zero force
    assert inertial_loads(system, [1.0, 0.0, 0.0]) == pytest.approx([-1.0, -2.0, -3.0])
    assert inertial_loads(system, [0.0, 1.0, 0.0]).sum() == pytest.approx(0.0, abs=1e-12)


@pytest.fixture(scope="module")
def sled():
    from solver.fe.io import load_model
    from solver.fe.modal_model import build_modal_model

    model = load_model(DECK)
    modal, _ = build_modal_model(model, SLIPPERS, 6)
    names = list(SLIPPERS)
    system = build_system(modal, slipper_stiffness=dict.fromkeys(names, 9.6e5), slipper_gap=dict.fromkeys(names, 0.125),
                          slipper_damping=dict.fromkeys(names, 100.0))  # fmt: skip
    return model, modal, system


def test_one_g_up_is_the_decks_own_weight_case(sled):
    """η̈ = (g, 0, …): P_i = −m_i g, the deck's LOAD 20 (its FORCE cards: m_i g down, 6 digits)."""
    from solver.fe.static import solve_static

    model, modal, system = sled
    g = system.units.gravity
    acc = np.zeros(system.n_dof)
    acc[0] = g
    P = inertial_loads(system, acc)
    ours = static_case(model, SLIPPERS, grid_loads(model, modal, P))
    theirs = solve_static(model, load_set=20)
    assert ours.total_strain_energy == pytest.approx(theirs.total_strain_energy, rel=2e-5)
    scale = np.abs(theirs.displacements).max()
    assert np.abs(ours.displacements - theirs.displacements).max() < 2e-5 * scale


def test_strain_energy_is_half_the_work_of_the_loads_and_the_slippers_carry_them(sled):
    model, modal, system = sled
    rng = np.random.default_rng(5)
    acc = rng.normal(size=system.n_dof) * np.r_[1e4, 1e2, np.full(system.n_modes, 1e4)]
    P = inertial_loads(system, acc)
    loads = grid_loads(model, modal, P)
    st = static_case(model, SLIPPERS, loads)
    work = 0.5 * float((loads * st.displacements).sum())
    assert st.total_strain_energy == pytest.approx(work, rel=1e-9)
    # vertical equilibrium: the four slipper reactions balance the inertial loads
    idx = [model.grid_index[g] for g in SLIPPERS.values()]
    assert st.spc_forces[idx, 2].sum() == pytest.approx(-P.sum(), rel=1e-9)
    # linear: twice the accelerations, four times the energy
    st2 = static_case(model, SLIPPERS, 2 * loads)
    assert st2.total_strain_energy == pytest.approx(4 * st.total_strain_energy, rel=1e-12)


def test_force_cards_and_the_static_deck_round_trip(sled, tmp_path):
    from solver.fe.bdf.fields import parse_real
    from solver.fe.io import load_model
    from solver.fe.static import solve_static
    from solver.ride.inertial import InertialCase

    model, modal, system = sled
    acc = np.zeros(system.n_dof)
    acc[[0, 2]] = [3e4, -2e4]
    P = inertial_loads(system, acc)
    lines = force_cards(modal.grids, P, 7)
    assert len(lines) == 2 * len(P)
    for i, p in enumerate(P):
        head, tail = lines[2 * i], lines[2 * i + 1]
        assert head.startswith("FORCE*")
        assert int(head[8:24]) == 7
        assert int(head[24:40]) == modal.grids[i]
        assert parse_real(head[56:72].strip()) == pytest.approx(p, rel=1e-13)  # 16 columns
        assert tail.startswith("*" + head[73:].strip())
        assert parse_real(tail[40:56].strip()) == 1.0
    case = InertialCase("F1", 0.5, acc, P)
    write_load_cases(tmp_path / "loads.bdf", modal, {"F1": case})
    assert "FORCE*" in (tmp_path / "loads.bdf").read_text()
    sid = write_static_deck(tmp_path / "f1.bdf", model, modal, case)
    back = load_model(tmp_path / "f1.bdf")
    again = solve_static(back, load_set=sid)
    direct = static_case(model, SLIPPERS, grid_loads(model, modal, P))
    assert again.total_strain_energy == pytest.approx(direct.total_strain_energy, rel=1e-12)
