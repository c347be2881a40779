"""One realization of a study, ridden again on demand: its time histories and its inertial load cases.

The re-ride is ``archive.replay``'s (bit-identical to the archived chunk); this module adds what
the API makes of it. A history is made when first asked for, ridden at every step and min–max
decimated as asked for (every extreme kept), and archived as an artifact of the run that holds it; later requests read the file.

The inertial load cases (eq. 41: P_i = −m_i (z̈ + (x_i − x_cg) θ̈ + Σ φ_ij q̈_j) at each slipper's peak)
and, with the FE model, their static response (displacements, Table 3's strain energy) come from the
same re-ride and are archived the same way.
"""

from __future__ import annotations

import json
import threading

import numpy as np

from api.problems import Problem, conflict, not_found
from archive import replay
from archive.materialize import ride_document
from archive.records import ArtifactRecord, RunStatus
from archive.replay import Realization
from archive.store import Archive

_LOCKS: dict[str, threading.Lock] = {}
_GUARD = threading.Lock()


def locate(archive: Archive, study_id: int, case: int, realization: int) -> Realization:
    """The run that rode this realization (404 if the study has no such case or realization; 409 while
    the run has not succeeded: its numbers are not settled yet)."""
    archive.get_study(study_id)  # 404 for an unknown study
    where = replay.locate(archive, study_id, case, realization)
    if where is None:
        raise not_found(f"study {study_id} has no case {case} with realization {realization}")
    if where.run.status != RunStatus.SUCCEEDED:
        raise conflict("Not computed yet", f"run {where.run.id} of this realization is {where.run.status.value}")
    return where


def _lock(key: str) -> threading.Lock:
    with _GUARD:
        return _LOCKS.setdefault(key, threading.Lock())


def _cached(archive: Archive, run_id: int, kind: str, compute) -> ArtifactRecord:
    page = archive.list_artifacts(run_id=run_id, kind=kind, limit=1)
    if page.items:
        return page.items[0]
    with _lock(f"{run_id}:{kind}"):
        page = archive.list_artifacts(run_id=run_id, kind=kind, limit=1)
        if page.items:
            return page.items[0]
        return archive.attach_arrays(compute(), kind, run_id=run_id)


def _ride(archive: Archive, where: Realization, every: int):
    """Prepare and ride the realization alone (409 if it diverges)."""
    from solver.ride.errors import RideDivergenceError

    try:
        ridden = replay.replay(ride_document(archive, where.ride), where.entropy, where.spawn, history_every=every)
    except RideDivergenceError as exc:
        raise conflict("The ride diverged", str(exc), time=exc.time) from None
    return ridden.prepared, ridden.result


def default_every(where: Realization) -> int:
    return int((where.ride.get("history") or {}).get("every", 10))


def history(archive: Archive, where: Realization, every: int, max_samples: int) -> ArtifactRecord:
    """The realization's history (one column per quantity), ridden at full rate and min–max decimated
    to buckets of ``every`` integration steps (``solver.ride.decimate``: every extreme kept)."""
    from solver.ride.decimate import envelope, rows_after

    def compute():
        prep, result = _ride(archive, where, 1)
        table, columns = _history_table(prep, result)
        if rows_after(len(table), every) > max_samples:
            raise Problem(
                422,
                "Invalid input",
                f"{rows_after(len(table), every)} samples; at most {max_samples}: raise every",
                kind="invalid-input",
            )
        table = envelope(table, every)
        return {"table": table, "columns_json": np.frombuffer(json.dumps(columns).encode(), dtype=np.uint8)}

    return _cached(archive, where.run.id, f"history-{where.spawn}-{every}", compute)


def _history_table(prep, result) -> tuple[np.ndarray, list[str]]:
    """The history's samples and column headers, in the prepared ride's formulation."""
    from solver.ride.formulation import is_spatial

    if is_spatial(prep):
        from solver.ride.spatial.results import history_columns, history_table

        return history_table(prep.system, result.history), history_columns(prep.system)
    from solver.ride import history_csv

    return history_csv.table(prep.system, result.history), history_csv.columns(prep.system)


def read_history(archive: Archive, artifact: ArtifactRecord) -> tuple[list[str], np.ndarray]:
    """Column headers (``name [unit]``) and the samples."""
    columns = json.loads(archive.arrays.read(artifact.content_hash, "columns_json").tobytes().decode())
    return columns, archive.arrays.read(artifact.content_hash, "table")


def inertial(archive: Archive, where: Realization) -> ArtifactRecord:
    """Each slipper's inertial load case at its peak, with the FE model's static response."""
    from solver.ride.inertial import inertial_cases
    from solver.ride.results import dof_names

    def compute():
        prep, result = _ride(archive, where, 0)
        from solver.ride.formulation import is_spatial

        if is_spatial(prep):
            return _spatial_inertial(prep, result)
        cases = inertial_cases(result, prep.system, prep.modal, prep.structural_model, prep.slipper_grids)
        names = list(cases)
        model = prep.structural_model
        n_grids = len(model.grids) if model is not None else 0
        meta = {
            "slippers": names,
            "dof_names": dof_names(prep.system),
            "units": prep.modal.units,
            "has_static": model is not None,
        }
        arrays = {
            "times": np.array([cases[n].time for n in names]),
            "accelerations": np.stack([cases[n].accelerations for n in names]),
            "loads": np.stack([cases[n].loads for n in names]),
            "stations": prep.modal.x,
            "mass_grids": np.asarray(prep.modal.grids or [-1] * len(prep.modal.x), dtype=np.int64),
            "strain_energy": np.array(
                [np.nan if cases[n].strain_energy is None else cases[n].strain_energy for n in names]
            ),
            "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
        }
        if model is not None:
            arrays["model_grids"] = np.array([g.id for g in model.grids], dtype=np.int64)
            arrays["displacements"] = np.stack([cases[n].displacements for n in names]).reshape(len(names), n_grids, 6)
            arrays["support_reactions"] = np.stack([cases[n].support_reactions for n in names]).reshape(
                len(names), n_grids, 6
            )
        return arrays

    return _cached(archive, where.run.id, f"inertial-{where.spawn}", compute)


def _spatial_inertial(prep, result) -> dict[str, np.ndarray]:
    """The 3-D ride's load cases: six basic components on every grid (``loads`` (S, n_grids, 6))."""
    from solver.ride.spatial.inertial import inertial_cases

    model = prep.structural_model
    if model is None:
        raise conflict("No FE model", "the study rides a reduced model from outside: there is no structure to load")
    cases = inertial_cases(prep.system, model, prep.slipper_grids, result.ensemble)
    names = list(cases)
    meta = {"slippers": names, "dof_names": list(prep.system.coordinates), "units": prep.system.units,
            "has_static": True, "formulation": "complete"}  # fmt: skip
    grids = np.array([g.id for g in model.grids], dtype=np.int64)
    return {
        "times": np.array([cases[n].time for n in names]),
        "accelerations": np.stack([cases[n].accelerations for n in names]),
        "loads": np.stack([cases[n].loads for n in names]),
        "stations": model.xyz[:, 0].copy(),
        "mass_grids": grids,
        "strain_energy": np.array([cases[n].strain_energy for n in names]),
        "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
        "model_grids": grids,
        "displacements": np.stack([cases[n].displacements for n in names]),
        "support_reactions": np.stack([cases[n].support_reactions for n in names]),
    }


def read_inertial(archive: Archive, artifact: ArtifactRecord) -> tuple[dict, dict[str, np.ndarray]]:
    arrays = archive.arrays.get(artifact.content_hash)
    return json.loads(arrays.pop("meta_json").tobytes().decode()), arrays
