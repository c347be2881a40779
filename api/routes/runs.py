"""Runs: one computation (a chunk of realizations of a case) with its provenance, and its arrays."""

from __future__ import annotations

from fastapi import APIRouter, Request
from sqlalchemy import select
from sqlalchemy.orm import Session

from api.deps import ArchiveDep, Reader, ResourceId, SettingsDep
from api.negotiation import immutable
from api.problems import conflict, not_found, responses
from api.routes.studies import as_run
from api.schemas import RunDetail
from api.visibility import check_run
from archive.inputs import readable_inputs
from archive.records import RunRecord
from archive.store import Archive, NotFoundError
from archive.tables import Study, StudyRunLink

router = APIRouter(prefix="/runs", tags=["runs"])


def get_record(archive: Archive, run_id: int) -> RunRecord:
    try:
        return archive.get_run(run_id)
    except NotFoundError:
        raise not_found(f"no run {run_id}") from None


@router.get("/{run_id}", response_model=RunDetail, responses=responses(401, 404, 422))
def get_run(caller: Reader, archive: ArchiveDep, settings: SettingsDep, run_id: ResourceId) -> RunDetail:
    """A run with its inputs verbatim (its identity), seed, summary and provenance (software versions,
    host, worker, attempt, timing). A failed run's error is a summary, with the traceback for the key
    of an owner of a study the run belongs to. 404 unless one of those studies is one you may see."""
    run = get_record(archive, run_id)
    check_run(archive, settings, caller, run_id)
    inputs = readable_inputs(run.inputs)
    owner = run.error is not None and caller is not None and caller.owner in run_owners(archive, run_id)
    detail = as_run(run, owner=owner).model_dump()
    return RunDetail(**detail, inputs=inputs, summary=run.summary, provenance=run.provenance)


def run_owners(archive: Archive, run_id: int) -> set[str]:
    """The owners of the studies a run belongs to (runs are shared between studies by content)."""
    query = (
        select(Study.owner).join(StudyRunLink, StudyRunLink.study_id == Study.id).where(StudyRunLink.run_id == run_id)
    )
    with Session(archive.engine) as s:
        return {owner for owner in s.scalars(query.distinct()) if owner is not None}


@router.get(
    "/{run_id}/arrays",
    responses={
        200: {"content": {"application/x-hdf5": {}}, "description": "the run's arrays"},
        304: {"description": "not modified"},
        **responses(401, 404, 409, 422),
    },
)
def get_run_arrays(request: Request, caller: Reader, archive: ArchiveDep, settings: SettingsDep, run_id: ResourceId):
    """The run's per-realization arrays as one immutable HDF5 file (ETag: its content hash)."""
    run = get_record(archive, run_id)
    check_run(archive, settings, caller, run_id)
    if not run.arrays_hash:
        raise conflict("No arrays", f"run {run_id} is {run.status.value} and has no arrays")
    path = archive.arrays.path(run.arrays_hash)
    return immutable(request, run.arrays_hash, "hdf5", path.read_bytes, filename=f"run-{run_id}.h5")
