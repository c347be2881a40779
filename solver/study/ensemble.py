"""One unit of study work: a chunk of realizations of one case, ridden as a compiled batch.

For every realization the result holds Table 2's quantities per slipper (peak dynamic force,
its time, the acceleration vector η̈ there), the ride's counts, the largest mass-point
acceleration, and Table 3's quantity: the total strain energy of the FE model under each
slipper's inertial load case (eq. 41). With one static solve per case that would dominate an
ensemble, so the vertical flexibility G at the mass points is computed once per model and
U = ½ Pᵀ G P for all realizations and slippers at once (the same number solve_static gives:
tests/test_study_ensemble.py).

Pure solver code: it returns arrays; storing them is the caller's business (archive, worker).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.rail.profile import HeightsBuffer, SeedRecord
from solver.ride.spec import RideSpec
from solver.study.spec import Chunk

# Per-realization arrays of a chunk result and their meaning (R realizations, S slippers, n = k+2).
ARRAYS = {
    "peak_force": "(R, S) max_t |F_s|, model force unit",
    "force_at_peak": "(R, S) signed F_s at the peak (positive up on the sled)",
    "peak_time": "(R, S) s",
    "peak_accelerations": "(R, S, n) η̈ at each slipper's peak: z̈, θ̈, q̈_j",
    "strain_energy": "(R, S) total strain energy of the inertial load case, model energy unit (NaN: no FE model)",
    "impacts": "(R, S) contact onsets",
    "contact_fraction": "(R, S) fraction of the run in contact",
    "max_node_acceleration": "(R,) largest |a| of a mass point, model acceleration unit",
    "max_node_time": "(R,) s",
    "status": "(R,) 0 succeeded, 1 diverged",
    "realization": "(R,) realization index within the case",
    "spawn_key": "(R,) the last entry of each realization's SeedSequence spawn key",
}


@dataclass
class ChunkResult:
    case: int
    first_realization: int
    slippers: list[str]
    dof_names: list[str]
    arrays: dict[str, np.ndarray]
    divergence: list[str | None]
    seeds: list[dict]
    units: str
    elapsed_s: float = 0.0
    notes: list[str] = field(default_factory=list)
    meanings: dict[str, str] = field(default_factory=lambda: dict(ARRAYS))  # what each array is

    def summary(self) -> dict:
        a = self.arrays
        ok = a["status"] == 0
        return {
            "case": self.case,
            "first_realization": self.first_realization,
            "realizations": len(a["status"]),
            "diverged": int((~ok).sum()),
            "slippers": self.slippers,
            "dof_names": self.dof_names,
            "units": self.units,
            "seconds": self.elapsed_s,
            "max_peak_force": float(np.nanmax(a["peak_force"][ok])) if ok.any() else None,
            "divergence": [d for d in self.divergence if d][:5],
        }


_FLEXIBILITY: dict[tuple, tuple[object, np.ndarray]] = {}


def _mass_point_flexibility(model, grids: tuple[int, ...], slipper_grids: tuple) -> np.ndarray:
    """G (N, N) of vertical loads at the mass points, sled supported at its slippers; computed
    once per model object (the ride caches the model per file version, so a study reuses it)."""
    from solver.fe.modal_model import slipper_constraints
    from solver.fe.static import flexibility

    key = (id(model), grids, slipper_grids)
    hit = _FLEXIBILITY.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    G = flexibility(model, [(g, 3) for g in grids], constrained=slipper_constraints(dict(slipper_grids)))
    if len(_FLEXIBILITY) >= 8:
        _FLEXIBILITY.pop(next(iter(_FLEXIBILITY)))
    _FLEXIBILITY[key] = (model, G)
    return G


def strain_energies(prepared, peak_accelerations: np.ndarray) -> np.ndarray:
    """(R, S) Table 3's total strain energy for every realization's slipper peaks (NaN without a model)."""
    R, S, _ = peak_accelerations.shape
    model, modal = prepared.structural_model, prepared.modal
    if model is None or modal.grids is None or not prepared.slipper_grids:
        return np.full((R, S), np.nan)
    G = _mass_point_flexibility(model, tuple(modal.grids), tuple(sorted(prepared.slipper_grids.items())))
    system = prepared.system
    # Eq. (41): P_i = −m_i (node_matrix · η̈), for all realizations and slippers at once; then ½ Pᵀ G P
    # as one product with G (a three-operand einsum loops in C without BLAS: 4 ms of a chunk).
    P = -system.masses * (peak_accelerations @ system.node_matrix.T)
    return 0.5 * np.einsum("rsn,rsn->rs", P @ G, P)


# The 3-D ride's chunk arrays (formulation: complete): the same names, read in every direction, and
# the peaks of each direction apart. n = the 3-D coordinates (``dof_names``).
SPATIAL_ARRAYS = ARRAYS | {
    "peak_force": "(R, S) max_t of the resultant |F_s| = √(F_v² + F_l²), model force unit",
    "force_at_peak": "(R, S) signed vertical F_s at its own largest |F_v| (positive up on the sled)",
    "peak_time": "(R, S) s, of the resultant peak",
    "peak_accelerations": "(R, S, n) η̈ at each slipper's resultant peak (the 3-D coordinates)",
    "strain_energy": "(R, S) total strain energy of eq. (41)'s load case in every direction, −M T η̈",
    "impacts": "(R, S) contact onsets, all of a slipper's contacts",
    "contact_fraction": "(R, S) fraction of the run a slipper's vertical contact is engaged",
    "max_node_acceleration": "(R,) largest |a| of a grid at the instants of the slippers' peaks (a lower bound "
    "of the ride's largest: the 3-D ride does not recover every grid at every step)",
    "max_node_time": "(R,) s, of that instant",
    "peak_vertical_force": "(R, S) max_t |F_v|",
    "peak_vertical_time": "(R, S) s",
    "peak_lateral_force": "(R, S) max_t |F_l| (0 for a slipper without side faces)",
    "lateral_force_at_peak": "(R, S) signed lateral F_l at its own largest |F_l| (positive toward +y)",
    "peak_lateral_time": "(R, S) s",
}


def _planar_arrays(prep, threads) -> tuple[dict, object]:
    from solver.ride.driver import simulate

    ens, _ = simulate(prep.system, prep.profile, threads=threads, **prep.ride_kwargs())
    return {
        "peak_force": ens.peak_force,
        "force_at_peak": ens.force_at_peak,
        "peak_time": ens.peak_time,
        "peak_accelerations": ens.peak_acc,
        "strain_energy": strain_energies(prep, ens.peak_acc),
        "impacts": ens.impacts.astype(np.int64),
        "contact_fraction": ens.contact_fraction,
        "max_node_acceleration": ens.node_max_value,
        "max_node_time": ens.node_max_time,
        "status": ens.status.astype(np.int64),
    }, ens


def _spatial_arrays(prep, threads) -> tuple[dict, object]:
    from solver.ride.spatial.inertial import grid_accelerations, inertial_strain_energies
    from solver.ride.spatial.ride import simulate

    ens, _ = simulate(prep.system, prep.profile, threads=threads, **prep.ride_kwargs())
    peak_acc = ens.peak_accelerations("resultant")
    S = len(ens.slipper_names)
    of = np.array([ens.slipper_names.index(c.slipper) for c in prep.system.contacts])
    vertical = np.array([c.direction == "vertical" for c in prep.system.contacts])
    per_slipper = np.zeros((len(of), S))
    per_slipper[np.arange(len(of)), of] = 1.0
    share = per_slipper * vertical[:, None]
    every = ens.peak_acc.reshape(len(ens.status), -1, ens.peak_acc.shape[-1])  # all kinds' peak instants
    if prep.system.basis.shape[0]:
        a = np.linalg.norm(grid_accelerations(prep.system, every), axis=-1).max(axis=-1)
    else:  # a reduced model from outside: no grids to recover
        a = np.full(every.shape[:2], np.nan)
    k = np.nan_to_num(a, nan=0.0).argmax(axis=1)
    times = ens.peak.reshape(len(ens.status), -1, 3)[:, :, 2]
    return {
        "peak_force": ens.peak_force("resultant"),
        "force_at_peak": ens.peak_signed("vertical"),
        "peak_time": ens.peak_time("resultant"),
        "peak_accelerations": peak_acc,
        "strain_energy": inertial_strain_energies(prep.system, prep.structural_model, prep.slipper_grids, peak_acc),
        "impacts": (ens.impacts @ per_slipper).astype(np.int64),
        "contact_fraction": ens.contact_fraction @ share / np.maximum(share.sum(axis=0), 1),
        "max_node_acceleration": a[np.arange(len(k)), k],
        "max_node_time": times[np.arange(len(k)), k],
        "status": ens.status.astype(np.int64),
        "peak_vertical_force": ens.peak_force("vertical"),
        "peak_vertical_time": ens.peak_time("vertical"),
        "peak_lateral_force": ens.peak_force("lateral"),
        "lateral_force_at_peak": ens.peak_signed("lateral"),
        "peak_lateral_time": ens.peak_time("lateral"),
    }, ens


def preload() -> None:
    """Load now what every chunk loads on its first ride, whatever its model: the modules
    ``run_chunk`` imports when called, and numba's typing and lowering registries, which the first
    compiled function a process calls pays for (about 0.3 s here), by calling one small cached
    function. A worker does this before it forks its pool, so each pool process starts with them."""
    import importlib

    from solver.rail.streams import child_states

    for module in ("fe.modal_model", "fe.static", "ride.driver", "ride.formulation", "ride.spatial.ride"):
        importlib.import_module(f"solver.{module}")
    child_states(0, (), 0, 1)


def run_chunk(
    case_document: dict,
    chunk: Chunk,
    entropy: int,
    *,
    base_dir: str | Path = ".",
    threads: int | None = None,
    heights_buffer: HeightsBuffer | None = None,
) -> ChunkResult:
    """Ride realizations ``chunk.realizations`` of the case, seeds spawned from ``entropy``;
    ``heights_buffer``: where its rails are built, lent by a worker for chunk after chunk (the
    result holds nothing of the rails, so the next chunk may reuse it at once)."""
    from solver.ride.formulation import is_spatial, prepare_ride
    from solver.ride.results import dof_names

    t0 = time.perf_counter()
    doc = dict(case_document, realizations=chunk.count, seed=int(entropy))
    spec = RideSpec.model_validate(doc)
    first = chunk.spawn_offset + chunk.first_realization
    prep = prepare_ride(spec, base_dir, first_realization=first, heights_buffer=heights_buffer)
    spatial = is_spatial(prep)
    arrays, ens = (_spatial_arrays if spatial else _planar_arrays)(prep, threads)
    arrays |= {
        "realization": np.arange(chunk.first_realization, chunk.first_realization + chunk.count),
        "spawn_key": np.arange(first, first + chunk.count),
    }
    bad = arrays["status"] != 0
    for name in ("peak_force", "force_at_peak", "peak_time", "peak_accelerations", "strain_energy"):
        if bad.any():
            arrays[name] = arrays[name].astype(float).copy()
            arrays[name][bad] = np.nan  # a diverged ride has no meaningful peak
    seeds = [SeedRecord(int(entropy), (int(k),)).as_dict() for k in arrays["spawn_key"]]
    return ChunkResult(
        case=chunk.case,
        first_realization=chunk.first_realization,
        slippers=list(ens.slipper_names),
        dof_names=list(prep.system.coordinates) if spatial else dof_names(prep.system),
        arrays={k: np.ascontiguousarray(v) for k, v in arrays.items()},
        divergence=list(ens.divergence),
        seeds=seeds,
        units=prep.system.units if spatial else prep.modal.units,
        elapsed_s=time.perf_counter() - t0,
        notes=list(prep.notes),
        meanings=SPATIAL_ARRAYS if spatial else ARRAYS,
    )
