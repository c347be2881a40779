"""Jobs: the status resource of a submitted study (``Location`` of ``POST /studies``), and cancel.

Cancellation is cooperative: the study is marked canceled at once (so is the job), its queued runs
are canceled with it, and a run being computed stops at its next heartbeat — its result is dropped.
A job that has finished cannot be canceled (409).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response

from api.deps import ArchiveDep, CeleryDep, Reader, ResourceId, SettingsDep, Writer
from api.jobs import job_by_id, job_of
from api.pagination import Cursor, fetch, link_next
from api.problems import conflict, not_found, responses
from api.routes.studies import RETRY_AFTER_S, check_owner
from api.schemas import Job, Page
from api.visibility import OwnerQuery, owner_filter, reader_of, seen_study, visible_study
from archive.records import StudyStatus
from archive.store import NotFoundError

router = APIRouter(prefix="/jobs", tags=["jobs"])


@router.get("", response_model=Page[Job], responses=responses(401, 422))
def list_jobs(
    request: Request,
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    status: Annotated[StudyStatus | None, Query(description="the study's status")] = None,
    owner: OwnerQuery = None,
    cursor: Cursor = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
):
    """The jobs of the studies you may see, of ``owner`` if given (``me``: yours)."""
    page = fetch(
        archive.list_studies,
        status=status,
        reader=reader_of(settings, caller),
        owner=owner_filter(owner, caller),
        cursor=cursor,
        limit=limit,
    )
    link_next(request, response, page.next_cursor)
    return Page[Job](items=[job_of(archive, s) for s in page.items], next_cursor=page.next_cursor)


@router.get("/{job_id}", response_model=Job, responses=responses(401, 404, 422))
def get_job(
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    celery: CeleryDep,
    job_id: ResourceId,
) -> Job:
    """Status, progress (rides done of total, rate), timestamps, error and links to the results."""
    try:
        job = job_by_id(archive, job_id, celery, visible=lambda study: seen_study(settings, caller, study, job_id))
    except NotFoundError:
        raise not_found(f"no study {job_id}") from None
    if job.status in ("queued", "running"):
        response.headers["Retry-After"] = RETRY_AFTER_S
    return job


@router.post("/{job_id}/cancel", status_code=202, response_model=Job, responses=responses(401, 403, 404, 409, 422))
def cancel_job(caller: Writer, archive: ArchiveDep, settings: SettingsDep, job_id: ResourceId) -> Job:
    """Cancel the study: at once for its queued runs, at the next heartbeat for running ones."""
    study = visible_study(archive, settings, caller, job_id)
    check_owner(study, caller, "cancel")
    if study.status in (StudyStatus.SUCCEEDED, StudyStatus.FAILED):
        raise conflict("Job finished", f"the job has {study.status.value}; there is nothing to cancel")
    return job_of(archive, archive.cancel_study(job_id))
