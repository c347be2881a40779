"""What a 3-D ride reports, as plain data: per-slipper peaks by direction, contacts, rigid motion.

``ride_summary`` is one realization of a ``SpatialEnsembleResult`` as a JSON-able dict (the CLI's
``--json``, the archive); ``contact_names`` names each contact (``F1.vertical``, ``F1.lateral``, a
pad's two edges ``F1.vertical-`` and ``F1.vertical+``); ``write_history_csv`` writes a history.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.ride.decimate import envelope
from solver.ride.history_csv import STATE_UNIT, write_table_csv
from solver.ride.kernel import W_DAMPER, W_RAIL, W_SPRING, W_STATE, W_TOTAL
from solver.ride.spatial.ride import PEAK_KINDS, SpatialEnsembleResult, SpatialHistory, rigid_summary
from solver.ride.spatial.system import SpatialSystem
from solver.units import unit_system

RIGID_SUMMARY = ("y", "z", "roll", "pitch", "yaw")  # ``rigid_summary``'s columns, about the cg


def contact_names(system: SpatialSystem) -> list[str]:
    names = []
    for c in system.contacts:
        edge = "" if c.lever == 0 else ("-" if c.lever < 0 else "+")
        names.append(f"{c.slipper}.{c.direction}{edge}")
    return names


def coordinate_units(system: SpatialSystem) -> list[str]:
    """Each η's unit: a boundary translation is a length, a roll or rigid rotation a radian, a mode's
    amplitude length·mass^½ (mass-normalized shapes)."""
    L = unit_system(system.units).length
    out = []
    for name in system.coordinates:
        rotation = name.endswith(".rx") or name in ("rigid rx", "rigid ry", "rigid rz")
        out.append("rad" if rotation else (L if "." in name or name.startswith("rigid") else f"{L}·mass^½"))
    return out


def ride_summary(ens: SpatialEnsembleResult, r: int = 0) -> dict:
    """Realization ``r``: each slipper's peak vertical, lateral and resultant force (|F|, signed F,
    time), η̈ at its resultant peak, and every contact's impacts and fraction of the run in contact."""
    u = unit_system(ens.system.units)
    coords = list(ens.system.coordinates)
    slippers = []
    for s, name in enumerate(ens.slipper_names):
        peaks = {
            kind: {"peak": float(ens.peak[r, s, k, 0]), "force": float(ens.peak[r, s, k, 1]),
                   "time": float(ens.peak[r, s, k, 2])}
            for k, kind in enumerate(PEAK_KINDS)
        }  # fmt: skip
        acc = ens.peak_accelerations("resultant")[r, s]
        slippers.append(
            {"slipper": name, **peaks, "accelerations_at_peak": dict(zip(coords, acc.tolist(), strict=True))}
        )
    contacts = [
        {"contact": n, "impacts": int(ens.impacts[r, c]), "contact_fraction": float(ens.contact_fraction[r, c])}
        for c, n in enumerate(contact_names(ens.system))
    ]
    return {
        "formulation": "complete",
        "units": u.name,
        "force_unit": u.force,
        "duration": ens.duration,
        "integrator": {"method": "sledyne", "step": ens.step, "n_steps": ens.n_steps},
        "coordinates": coords,
        "slippers": slippers,
        "contacts": contacts,
        "status": "diverged" if ens.status[r] else "succeeded",
        "divergence": ens.divergence[r],
    }


def strain_energy_peak(system: SpatialSystem, history: SpatialHistory) -> dict:
    """The largest dynamic strain energy over the history, and when."""
    U = dynamic_strain_energy(system, history.eta)
    i = int(np.argmax(U))
    return {"max": float(U[i]), "time": float(history.t[i])}


def rigid_extremes(system: SpatialSystem, history: SpatialHistory) -> dict:
    """Largest |y|, |z|, |roll|, |pitch|, |yaw| of the cg over the history, and when."""
    rb = rigid_summary(system, history.eta)
    i = np.abs(rb).argmax(axis=0)
    return {name: {"max_abs": float(abs(rb[i[a], a])), "time": float(history.t[i[a]])}
            for a, name in enumerate(RIGID_SUMMARY)}  # fmt: skip


def dynamic_strain_energy(system: SpatialSystem, eta: np.ndarray) -> np.ndarray:
    """U(t) = ½ ηᵀ K η (…): the sled's own strain energy, exact within the reduction's basis (its rigid
    coordinates carry none; the slipper springs' energy is not the sled's)."""
    return 0.5 * np.einsum("...i,ij,...j->...", eta, system.stiffness, eta)


def history_columns(system: SpatialSystem) -> list[str]:
    u = unit_system(system.units)
    L, T, F = u.length, u.time, u.force
    units = coordinate_units(system)
    cols = [f"t [{T}]", f"X [{L}]", f"strain_energy [{L}·{F}]"]
    cols += [f"cg {n} [{'rad' if n in ('roll', 'pitch', 'yaw') else L}]" for n in RIGID_SUMMARY]
    for suffix, per in (("", ""), ("_dot", f"/{T}"), ("_ddot", f"/{T}^2")):
        cols += [f"{n}{suffix} [{un}{per}]" for n, un in zip(system.coordinates, units, strict=True)]
    for n in contact_names(system):
        cols += [f"{n}_spring [{F}]", f"{n}_damper [{F}]", f"{n}_force [{F}]", f"{n}_state [{STATE_UNIT}]",
                 f"{n}_rail [{L}]"]  # fmt: skip
    for s in system.slippers:
        cols += [f"{s.name}_vertical [{F}]", f"{s.name}_lateral [{F}]", f"{s.name}_resultant [{F}]"]
    return cols


def history_table(system: SpatialSystem, history: SpatialHistory) -> np.ndarray:
    rows = [W_SPRING, W_DAMPER, W_TOTAL, W_STATE, W_RAIL]
    per_contact = history.contacts[:, :, rows].reshape(len(history.t), -1)
    rb = rigid_summary(system, history.eta)
    U = dynamic_strain_energy(system, history.eta)
    vertical, lateral = slipper_forces(system, history, "vertical"), slipper_forces(system, history, "lateral")
    per_slipper = np.stack([vertical, lateral, np.hypot(vertical, lateral)], axis=2).reshape(len(history.t), -1)
    return np.column_stack(
        [history.t, history.X, U, rb, history.eta, history.eta_dot, history.eta_ddot, per_contact, per_slipper]
    )


def slipper_forces(system: SpatialSystem, history: SpatialHistory, direction: str) -> np.ndarray:
    """(samples, S) each slipper's total force in ``direction`` ('vertical' or 'lateral'): its
    contacts summed in order from 0, as the ride's observer sums them (so the peaks agree bit for bit)."""
    names = [s.name for s in system.slippers]
    out = np.zeros((len(history.t), len(names)))
    for c, contact in enumerate(system.contacts):
        if contact.direction == direction:
            out[:, names.index(contact.slipper)] += history.contacts[:, c, W_TOTAL]
    return out


def write_history_csv(path: str | Path, system: SpatialSystem, history: SpatialHistory, every: int = 1) -> int:
    """Write the history (``name [unit]`` header), min–max decimated to buckets of ``every`` steps;
    returns the number of rows."""
    return write_table_csv(path, history_columns(system), envelope(history_table(system, history), every))


@dataclass
class SpatialRide:
    """One 3-D ride: its peaks (an ensemble of one) and, when sampled, its history."""

    system: SpatialSystem
    ensemble: SpatialEnsembleResult
    history: SpatialHistory | None

    def summary(self) -> dict:
        out = ride_summary(self.ensemble)
        if self.history is not None:
            out["rigid_body"] = rigid_extremes(self.system, self.history)
            out["dynamic_strain_energy"] = strain_energy_peak(self.system, self.history)
        return out

    def rigid_history(self) -> np.ndarray:
        """(samples, 5) y, z, roll, pitch, yaw of the cg (``RIGID_SUMMARY``)."""
        return rigid_summary(self.system, self.history.eta)

    def slipper_forces(self, direction: str) -> np.ndarray:
        """(samples, S) each slipper's total force in ``direction`` ('vertical' or 'lateral')."""
        return slipper_forces(self.system, self.history, direction)

    def grid_displacements(self, sample: int) -> np.ndarray:
        """(n_grids, 6) every grid's basic displacement at a history sample (u = T η)."""
        return (self.system.basis @ self.history.eta[sample]).reshape(-1, 6)
