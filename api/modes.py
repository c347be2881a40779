"""A model's normal modes, computed once per (content hash, mode count, slipper supports) and archived.

For a structural model (deck or native) the modes come from ``solver.fe.modal.solve_modes`` with the
deck's own SPC and METHOD, like ``sledyne modes``; with ``slippers`` the sled is also restrained in
translation at those grids, as for the ride (docs/design.md §4). The result — frequencies, generalized masses
M_jj = φᵀMφ over all DOFs, vertical participation, mode kinds and the full-grid shapes (basic
T1…R3 per grid, NASTRAN's MAX normalization) — is stored as an HDF5 artifact of the model, whose
content hash is the ETag of every later answer. A modal model already is its modes: its
frequencies, generalized masses and vertical components at the mass points are returned as given.
"""

from __future__ import annotations

import json
import threading

import numpy as np

from api.problems import invalid_field
from archive.identity import content_hash
from archive.materialize import materialize_model
from archive.records import ArtifactRecord, ModelRecord
from archive.store import Archive

_LOCKS: dict[str, threading.Lock] = {}
_LOCKS_GUARD = threading.Lock()


def kind_of(params: dict) -> str:
    """The artifact kind of one set of mode parameters (kinds are short: a hash of the parameters)."""
    return f"modes-{content_hash(params)[:16]}"


def _lock(key: str) -> threading.Lock:
    with _LOCKS_GUARD:
        return _LOCKS.setdefault(key, threading.Lock())


def structural_model(archive: Archive, record: ModelRecord):
    """The archived model's FE model, read once per content in this process (``solver.fe.model_cache``)."""
    from solver.fe.model_cache import fe_model

    return fe_model(materialize_model(archive, record.content_hash))


def modes(archive: Archive, record: ModelRecord, count: int | None, slippers: dict[str, int] | None):
    """(document, artifact) of the model's modes, computing and archiving them on the first request."""
    params = {"count": count, "slippers": dict(sorted((slippers or {}).items()))}
    kind = kind_of(params)
    found = _stored(archive, record.id, kind)
    if found is None:
        with _lock(f"{record.content_hash}:{kind}"):  # one computation per process for concurrent requests
            found = _stored(archive, record.id, kind)
            if found is None:
                arrays = _compute(archive, record, count, slippers)
                found = archive.attach_arrays(arrays, kind, model_id=record.id)
    return _document(archive, found, record, params), found


def _stored(archive: Archive, model_id: int, kind: str) -> ArtifactRecord | None:
    page = archive.list_artifacts(model_id=model_id, kind=kind, limit=1)
    return page.items[0] if page.items else None


def _compute(archive: Archive, record: ModelRecord, count: int | None, slippers: dict[str, int] | None) -> dict:
    from solver.fe.errors import ModelError
    from solver.fe.modal import solve_modes
    from solver.fe.modal_model import slipper_constraints
    from solver.fe.participation import direction_fractions, mode_kinds

    model = structural_model(archive, record)
    for name, grid in (slippers or {}).items():
        if grid not in model.grid_index:
            raise invalid_field("slippers", f"slipper {name}: grid {grid} is not in the model")
    try:
        result = solve_modes(model, count, constrained=slipper_constraints(slippers) if slippers else None)
    except ModelError as exc:
        raise invalid_field("model", f"no modes: {exc}", title="Modal analysis failed") from None
    meta = {
        "kinds": mode_kinds(result),
        "normalization": result.normalization,
        "notes": list(result.notes),
        "units": model.units,
        "orthogonality_error": float(result.orthogonality_error),
        "max_residual": float(result.residuals.max()) if result.n_modes else 0.0,
    }
    return {
        "frequencies_hz": result.frequencies_hz,
        "generalized_mass": result.generalized_mass,
        "vertical_participation": direction_fractions(result)[:, 2],
        "grids": np.array([g.id for g in model.grids], dtype=np.int64),
        "shapes": np.stack([result.grid_shape(j) for j in range(result.n_modes)])
        if result.n_modes
        else np.zeros((0, len(model.grids), 6)),
        "meta_json": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
    }


def _document(archive: Archive, artifact: ArtifactRecord, record: ModelRecord, params: dict) -> dict:
    a = archive.arrays.get(artifact.content_hash)
    meta = json.loads(a["meta_json"].tobytes().decode())
    grids = a["grids"].tolist()
    return {
        "model": record.content_hash,
        "parameters": params,
        "units": meta["units"],
        "normalization": meta["normalization"],
        "frequencies_hz": a["frequencies_hz"].tolist(),
        "generalized_mass": a["generalized_mass"].tolist(),
        "vertical_participation": a["vertical_participation"].tolist(),
        "kinds": meta["kinds"],
        "orthogonality_error": meta["orthogonality_error"],
        "max_residual": meta["max_residual"],
        "notes": meta["notes"],
        "grids": grids,
        "components": ["T1", "T2", "T3", "R1", "R2", "R3"],
        "shapes": a["shapes"].tolist(),  # [mode][grid][component]
    }


def modal_model_modes(record: ModelRecord) -> dict:
    """A modal model's own modes (no computation: it is the modal data)."""
    from archive.identity import parse_document
    from solver.modal_model import ModalModel

    modal = ModalModel.model_validate(parse_document(record.document, record.format))
    return {
        "model": record.content_hash,
        "parameters": {},
        "units": modal.units,
        "normalization": modal.normalization,
        "frequencies_hz": modal.frequencies_hz,
        "generalized_mass": modal.generalized_mass,
        "vertical_participation": modal.vertical_participation,
        "kinds": modal.mode_kinds,
        "notes": [],
        "grids": modal.grids,
        "stations": modal.stations,
        "components": ["T3"],
        "shapes": modal.phi_matrix.T[:, :, None].tolist(),  # [mode][mass point][T3]
    }
