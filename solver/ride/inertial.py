"""Inertial load cases of a ride (thesis eq. 41, SLEDNAS's role; docs/design.md §8).

For each slipper, the acceleration vector η̈ = (z̈, θ̈, q̈_1…q̈_k) at the time of its peak force
(Table 2's row) loads every mass point with its d'Alembert force

    P_i = −m_i (z̈ + (x_i − x_cg) θ̈ + Σ_j φ_ij q̈_j)          (41)

applied vertically at the mass point's grid. The full FE model under these loads, supported at
the slipper points (translations 1-2-3, as for the modes), gives nodal displacements, element
strain energies and the total strain energy (Table 3's cell). Each case can also be written as
NASTRAN bulk data (FORCE cards), as SLEDNAS did.

This module holds the only calls into the structural solver's static analysis and deck writer.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.modal_model import ModalModel
from solver.ride.equations import RideSystem
from solver.ride.errors import RideInputError


def inertial_loads(system: RideSystem, accelerations) -> np.ndarray:
    """Eq. (41): P_i at every mass point for η̈ = ``accelerations`` (length k+2)."""
    a = np.asarray(accelerations, dtype=float)
    if a.shape != (system.n_dof,):
        raise ValueError(f"accelerations must have k+2 = {system.n_dof} entries, got {a.shape}")
    return -system.masses * (system.node_matrix @ a)


def grid_loads(model, modal: ModalModel, P: np.ndarray) -> np.ndarray:
    """(n_grids, 6) basic nodal loads ordered like ``model.grids``: P_i as T3 at each mass point's grid."""
    if modal.grids is None:
        raise RideInputError("modal_model", "the modal model has no FE grids for its mass points (built elsewhere)")
    loads = np.zeros((len(model.grids), 6))
    index = model.grid_index
    for g, p in zip(modal.grids, P, strict=True):
        if g not in index:
            raise RideInputError("model", f"mass point grid {g} is not in the structural model")
        loads[index[g], 2] += p
    return loads


@dataclass
class InertialCase:
    """One slipper's load case: Table 3's total strain energy and the deformed shape."""

    slipper: str
    time: float
    accelerations: np.ndarray  # η̈ at the peak
    loads: np.ndarray  # P_i (N,), eq. (41)
    strain_energy: float | None = None  # total, model energy units (in·lbf for in-lbf-s)
    displacements: np.ndarray | None = None  # (n_grids, 6), basic system
    element_energy: dict | None = None  # family -> (ids, energies)
    support_reactions: np.ndarray | None = None  # (n_grids, 6) constraint forces

    def summary(self, units: str) -> dict:
        out = {
            "slipper": self.slipper,
            "time": self.time,
            "total_load": float(self.loads.sum()),
            "max_abs_load": float(np.abs(self.loads).max()) if self.loads.size else 0.0,
        }
        if self.strain_energy is not None:
            out["strain_energy"] = self.strain_energy
            out["max_displacement"] = float(np.abs(self.displacements[:, :3]).max())
        return out


def static_case(model, slipper_grids: dict[str, int], loads: np.ndarray):
    """The full FE model under ``loads``, supported at the slipper points (the modes' restraint)."""
    from solver.fe.errors import ModelError
    from solver.fe.modal_model import slipper_constraints
    from solver.fe.static import solve_static

    try:
        return solve_static(model, loads, constrained=slipper_constraints(slipper_grids))
    except ModelError as exc:
        raise RideInputError("model", f"static analysis of the inertial loads: {exc}") from None


def inertial_cases(
    result, system: RideSystem, modal: ModalModel, model=None, slipper_grids=None
) -> dict[str, InertialCase]:
    """One case per slipper from a ``RideResult``'s peaks; with the FE model, also the static response."""
    cases = {}
    for name, peak in result.peaks.items():
        P = inertial_loads(system, peak.accelerations)
        case = InertialCase(name, peak.time, peak.accelerations.copy(), P)
        if model is not None and slipper_grids:
            st = static_case(model, slipper_grids, grid_loads(model, modal, P))
            case.strain_energy = float(st.total_strain_energy)
            case.displacements = st.displacements
            case.element_energy = st.element_energy
            case.support_reactions = st.spc_forces
        cases[name] = case
    return cases


def force_cards(grids, P: np.ndarray, sid: int) -> list[str]:
    """NASTRAN large-field FORCE cards: F = P_i along basic z at each mass point's grid."""
    from solver.fe.bdf.writer import real16

    lines = []
    for i, (g, p) in enumerate(zip(grids, P, strict=True)):
        key = f"F{sid % 1000}{i}"[:7]
        lines.append(f"{'FORCE*':<8}{sid:<16}{g:<16}{0:<16}{real16(float(p)):<16}*{key}")
        lines.append(f"*{key:<7}{real16(0.0):<16}{real16(0.0):<16}{real16(1.0):<16}")
    return lines


def write_load_cases(
    path: str | Path, modal: ModalModel, cases: dict[str, InertialCase], *, first_sid: int = 101
) -> dict[str, int]:
    """Bulk data (one FORCE set per slipper, SIDs first_sid…) to INCLUDE in a NASTRAN static deck.

    Returns slipper → SID. The deck it joins must constrain T1-T3 at the slipper grids."""
    if modal.grids is None:
        raise RideInputError("modal_model", "the modal model has no FE grids for its mass points")
    sids = {}
    lines = [
        "$ inertial load cases of a sledyne ride, eq. (41): P_i = -m_i (zdd + (x_i - x_cg) thdd + sum phi_ij qdd_j)"
    ]
    for n, (name, case) in enumerate(cases.items()):
        sid = first_sid + n
        sids[name] = sid
        lines.append(f"$ SID {sid}: slipper {name} at its peak force, t = {case.time:.6g} s")
        lines.extend(force_cards(modal.grids, case.loads, sid))
    Path(path).write_text("\n".join(lines) + "\n")
    return sids


def write_static_deck(path: str | Path, model, modal: ModalModel, case: InertialCase, *, sid: int | None = None) -> int:
    """A complete NASTRAN static deck: the model with this case's FORCE set selected (LOAD = sid).

    The deck keeps the model's own SPC selection, which for a sled deck restrains the slipper
    points (as for the modes). Returns the load set id."""
    from solver.fe.bdf.writer import write_bdf
    from solver.fe.model import PointLoad

    if modal.grids is None:
        raise RideInputError("modal_model", "the modal model has no FE grids for its mass points")
    loads = [
        PointLoad(
            grid=int(g),
            kind="force",
            cid=0,
            magnitude=float(p),
            direction=(0.0, 0.0, 1.0),
            source=f"eq. (41), {case.slipper}",
        )
        for g, p in zip(modal.grids, case.loads, strict=True)
    ]
    title = f"INERTIAL LOADS OF SLIPPER {case.slipper} AT ITS PEAK, T = {case.time:.6g} S (SLEDYNE EQ. 41)"
    write_bdf(model, path, loads=loads, load_set_id=sid, title=title, solution="static")
    import re

    text = Path(path).read_text()
    m = re.search(r"^LOAD\s*=\s*(\d+)", text, flags=re.MULTILINE)
    return int(m.group(1)) if m else -1
