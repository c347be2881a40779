"""Studies (sweeps): submit one (202 + the job's Location), list them, read one, its cases and runs;
re-run a canceled or failed one; delete one.

A submission is validated in full before anything is stored: the spec against ``StudySpec`` (422
naming each offending field by its path), its size, every expanded case, and what it names (archived
models only, see ``api.spec_checks``). The study is then planned into the archive by the same
``archive.submission.submit`` the CLI uses, and its work is published to the queue *after* the database
commit (so a worker never gets a message for a study it cannot find).

One study per owner and spec: the same spec content from the same owner (or a repeated
``Idempotency-Key``) returns that owner's study — run again if it was canceled or failed; another
owner's submission is a study of their own, whose runs are the first study's runs (``archive.submission``:
finished ones are not computed again, running ones are shared). Only a study's owner may cancel,
re-run or delete it (``check_owner``).
"""

from __future__ import annotations

import base64
import binascii
import functools
import json
import time
from pathlib import Path
from typing import Annotated, Any

import anyio
import anyio.to_thread
from fastapi import APIRouter, Depends, Header, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from api import idempotency
from api.deps import ArchiveDep, CeleryDep, Reader, ResourceId, SettingsDep, Submitter, Writer
from api.documents import _check_finite as check_finite
from api.documents import decode, document_format, parse_document, read_body
from api.fairness import check_ride_quota, pending_rides
from api.jobs import job_of, job_status, run_error
from api.keys import Caller
from api.pagination import Cursor, Limit, fetch, link_next
from api.problems import Problem, conflict, invalid, invalid_field, not_found, responses, validation_errors
from api.schemas import Case, Job, Page, Run, Study
from api.settings import API_PREFIX
from api.spec_checks import (
    axis_fields,
    check_cost,
    check_physical,
    check_references,
    check_size,
    check_sleds,
    check_unit_free_bounds,
)
from api.visibility import (
    CHANGE_BODY,
    OwnerQuery,
    VisibilityQuery,
    owner_filter,
    reader_of,
    visibility_change,
    visible_study,
)
from api.visibility import DEFAULT as DEFAULT_VISIBILITY
from archive import visibility as visibility_rules
from archive.identity import document_hash
from archive.identity import parse_document as parse_stored
from archive.inputs import run_input
from archive.queue import dispatch_study
from archive.records import RunRecord, StudyRecord, StudyStatus
from archive.reduce import TABLES
from archive.store import Archive, NotFoundError, StudyLiveError
from archive.submission import StudyInputError, submit
from solver.ride.spec import RideSpec
from solver.study.spec import StudySpec, plan

router = APIRouter(prefix="/studies", tags=["studies"])

RETRY_AFTER_S = "1"
RERUNNABLE = (StudyStatus.CANCELED, StudyStatus.FAILED)
_ACCEPTED = {
    202: {
        "description": "accepted: the job's status is at Location",
        "headers": {
            "Location": {"description": "the job resource", "schema": {"type": "string"}},
            "Retry-After": {"description": "seconds before polling the job", "schema": {"type": "integer"}},
        },
    }
}
_SUBMIT_BODY = {
    "required": True,
    "description": "A study spec (see the StudySpec schema), as JSON or YAML; models named as archive:<sha256>.",
    "content": {
        "application/json": {"schema": {"$ref": "#/components/schemas/StudySpec"}},
        "application/yaml": {"schema": {"type": "string"}},
    },
}


def get_record(archive: Archive, study_id: int) -> StudyRecord:
    try:
        return archive.get_study(study_id)
    except NotFoundError:
        raise not_found(f"no study {study_id}") from None


def check_owner(study: StudyRecord, caller: Caller, action: str) -> None:
    """Only a study's owner may ``action`` it (403). A study made without a key (the CLI, the local
    viewer, on the archive's own machine) has no owner: any write key may."""
    if study.owner is not None and study.owner != caller.owner:
        raise Problem(403, "Forbidden", f"only the study's owner may {action} it", kind="forbidden")


def _accepted(response: Response, study: StudyRecord) -> None:
    response.headers["Location"] = f"{API_PREFIX}/jobs/{study.id}"
    response.headers["Retry-After"] = RETRY_AFTER_S


@router.post(
    "",
    status_code=202,
    response_model=Job,
    responses={**_ACCEPTED, **responses(401, 403, 413, 415, 422, 429)},
    openapi_extra={"requestBody": _SUBMIT_BODY},
)
async def submit_study(
    request: Request,
    response: Response,
    caller: Submitter,
    archive: ArchiveDep,
    celery: CeleryDep,
    settings: SettingsDep,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key", max_length=255)] = None,
    visibility: VisibilityQuery = DEFAULT_VISIBILITY,
) -> Job:
    """Submit a study: answered at once with 202 and the job, which the workers then work off. Your
    own earlier study of the same spec is the answer (``Idempotent-Replayed``), run again if it was
    canceled or failed — with its visibility as it was (change it with ``PATCH``). 429 (with
    ``Retry-After``) beyond your submission rate or your quota of queued and running rides."""
    body = await read_body(request, settings.max_spec_bytes, "a study spec")
    document = _parse_spec(decode(body), document_format(request, None))
    if not isinstance(document, dict):
        raise invalid_field(
            "body", f"a study spec is a mapping, not a {type(document).__name__}", title="Invalid study spec"
        )
    submit = functools.partial(_submit, archive, celery, settings, document, caller, idempotency_key, visibility)
    study, replayed = await anyio.to_thread.run_sync(submit, limiter=_submitting(request))
    _accepted(response, study)
    if replayed:
        response.headers["Idempotent-Replayed"] = "true"
    return await run_in_threadpool(job_of, archive, study)


# A submission is CPU work in the thread pool (validation, planning, the sled's checks, its study
# written: about 20 ms of CPU). A burst of clients submitting at once would take every thread of the
# pool (40) and share the GIL 40 ways with the status polls queued behind them; a few submissions at
# a time leave the pool's other threads to the polls, and the submissions themselves finish as soon.
SUBMISSIONS_AT_ONCE = 2


def _submitting(request: Request) -> anyio.CapacityLimiter:
    """The application's submission limiter (made on first use: it belongs to the server's event loop)."""
    limiter = getattr(request.app.state, "submission_limiter", None)
    if limiter is None:
        limiter = request.app.state.submission_limiter = anyio.CapacityLimiter(SUBMISSIONS_AT_ONCE)
    return limiter


def _parse_spec(text: str, fmt: str) -> Any:
    """The spec document; a JSON ``NaN``/``Infinity`` is reported against the field that holds it
    (a YAML ``.nan`` already is), not against the whole body."""
    if fmt == "json":
        try:
            value = json.loads(text, parse_constant=float)
        except (ValueError, RecursionError):
            return parse_document(text, fmt)  # the parse error, as a 422 against the body
        check_finite(value, [])
        return value
    return parse_document(text, fmt)


def _submit(
    archive: Archive, celery, settings, document: dict, caller: Caller, key: str | None, visibility: str
) -> tuple[StudyRecord, bool]:
    owner = caller.owner
    try:
        spec = StudySpec.model_validate(document)
    except ValidationError as exc:
        raise invalid(validation_errors(exc), title="Invalid study spec") from None
    check_size(spec, settings)
    try:
        cases = plan(spec, entropy=0).cases  # validates every case; the entropy does not matter here
    except ValueError as exc:  # StudyAxisError and friends name the axis and the case
        raise invalid_field(
            "zip" if spec.zip and not spec.grid else "grid", str(exc), title="Invalid study spec"
        ) from None
    documents = [c.document for c in cases]
    check_references(archive, documents, axis_fields(spec), reader=reader_of(settings, caller))
    rides = [RideSpec.model_validate(d) for d in documents]
    check_unit_free_bounds(spec, rides, settings)
    sleds = check_sleds(archive, spec, rides, documents)  # the model analysed, as a worker will
    check_physical(spec, rides, sleds, settings)
    check_cost(spec, rides, sleds, settings)
    # Stored as JSON whatever it came as: the study's identity is its owner and its content (canonical
    # JSON), not its formatting, so the same spec sent as YAML is the same study, and a YAML file of it
    # run by the CLI shares its runs; and JSON reads back ten times faster than YAML, which
    # submissions and status calls pay for.
    text = json.dumps(document, ensure_ascii=False, allow_nan=False)
    digest = document_hash(text, "json")
    if key is not None:
        prior = _prior_study(archive, owner, key, digest)
        if prior is not None:
            return prior, True  # a retried request: its study as it is, not run again
    existing = archive.owned_study(digest, owner)
    if existing is not None:
        study, replayed = _submitted_again(archive, celery, settings, existing, owner)
    else:
        check_ride_quota(archive, settings, owner, len(cases) * spec.realizations)
        study, replayed = _submit_new(archive, celery, settings, spec, text, owner, visibility), False
    if key is not None:
        study = archive.get_study(idempotency.remember(archive, owner, key, digest, study.id))
    return study, replayed


def _prior_study(archive: Archive, owner: str, key: str, digest: str) -> StudyRecord | None:
    prior = idempotency.prior_study(archive, owner, key, digest)
    if prior is None:
        return None
    try:
        return archive.get_study(prior)
    except NotFoundError:  # deleted since: the key is free again
        idempotency.forget_study(archive, prior)
        return None


def _submit_new(
    archive: Archive, celery, settings, spec: StudySpec, text: str, owner: str, visibility: str
) -> StudyRecord:
    try:
        study, _ = submit(
            archive,
            spec,
            text,
            base_dir=Path(settings.data_dir),
            owner=owner,
            spec_format="json",
            visibility=visibility,
        )
    except (StudyInputError, ValueError) as exc:
        raise invalid_field("base", str(exc), title="Invalid study spec") from None
    dispatch_study(celery, archive, study)
    return study


def _submitted_again(archive: Archive, celery, settings, study: StudyRecord, owner: str) -> tuple[StudyRecord, bool]:
    """The owner's study of a spec submitted again, and whether it is answered as it was (replayed)
    or was run again (it had been canceled or had failed)."""
    rerun = _rerun(archive, celery, settings, study, owner) if study.status in RERUNNABLE else None
    return (rerun, False) if rerun is not None else (archive.get_study(study.id), True)


def _rerun(archive: Archive, celery, settings, study: StudyRecord, owner: str) -> StudyRecord | None:
    """Queue the study's canceled and failed runs again and publish its work; None when it was not
    canceled or failed (any more: another request re-ran it first). Its rides not yet ridden count
    against the ``owner``'s quota."""
    study_id = study.id
    if study.status in RERUNNABLE:
        check_ride_quota(archive, settings, owner, pending_rides(archive, study))
    if not archive.rerun_study(study_id):
        return None
    study = archive.get_study(study_id)
    # A message id of its own: the first attempt's messages may still be about (canceled work).
    dispatch_study(celery, archive, study, why=f"rerun-{time.time_ns()}")
    return study


def study_status(archive: Archive, record: StudyRecord) -> str:
    """The study's status as its job gives it (``api.jobs.job_status``): a finished study is still
    ``running`` until its reduce step has stored its tables, so the two never disagree."""
    state = archive.study_state(record.id, (TABLES,), study=record)
    return job_status(state.study, TABLES in state.kinds)


def as_study(record: StudyRecord, *, with_spec: bool, status: str | None = None) -> Study:
    spec: dict[str, Any] = parse_stored(record.spec, record.spec_format) if with_spec else {}
    return Study(
        id=record.id,
        content_hash=record.content_hash,
        name=record.title,
        status=status or record.status.value,
        owner=record.owner,
        visibility=record.visibility,
        n_cases=record.n_cases,
        n_runs=record.n_runs,
        realizations=int((spec or {}).get("realizations", 1)) if with_spec else 0,
        created_at=record.created_at,
        started_at=record.started_at,
        finished_at=record.finished_at,
        spec=spec or {},
        job=f"{API_PREFIX}/jobs/{record.id}",
    )


@router.get("", response_model=Page[Study], responses=responses(401, 422))
def list_studies(
    request: Request,
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    status: Annotated[StudyStatus | None, Query()] = None,
    owner: OwnerQuery = None,
    cursor: Cursor = None,
    limit: Limit = 100,
):
    """Studies in submission order (without their specs: get one for that): those you may see, of
    ``owner`` if given (``me``: yours)."""
    page = fetch(
        archive.list_studies,
        status=status,
        reader=reader_of(settings, caller),
        owner=owner_filter(owner, caller),
        cursor=cursor,
        limit=limit,
    )
    link_next(request, response, page.next_cursor)
    items = [as_study(r, with_spec=False, status=study_status(archive, r)) for r in page.items]
    return Page[Study](items=items, next_cursor=page.next_cursor)


@router.get("/{study_id}", response_model=Study, responses=responses(401, 404, 422))
def get_study(caller: Reader, archive: ArchiveDep, settings: SettingsDep, study_id: ResourceId) -> Study:
    record = visible_study(archive, settings, caller, study_id)
    return as_study(record, with_spec=True, status=study_status(archive, record))


@router.patch(
    "/{study_id}",
    response_model=Study,
    responses=responses(401, 403, 404, 413, 422),
    openapi_extra={"requestBody": CHANGE_BODY},
)
def change_study(
    caller: Writer,  # first: a missing key is a 401 before the body is read
    visibility: Annotated[str, Depends(visibility_change)],
    archive: ArchiveDep,
    settings: SettingsDep,
    study_id: ResourceId,
) -> Study:
    """Change who may read the study: ``{"visibility": "private" | "shared"}``; its owner only (403)."""
    study = visible_study(archive, settings, caller, study_id)
    check_owner(study, caller, "change")
    try:
        visibility_rules.set_study_visibility(archive, study_id, visibility)
    except NotFoundError:  # deleted meanwhile
        raise not_found(f"no study {study_id}") from None
    record = archive.get_study(study_id)
    return as_study(record, with_spec=True, status=study_status(archive, record))


@router.post(
    "/{study_id}/rerun",
    status_code=202,
    response_model=Job,
    responses={**_ACCEPTED, **responses(401, 403, 404, 409, 422, 429)},
)
def rerun_study(
    response: Response,
    caller: Submitter,
    archive: ArchiveDep,
    celery: CeleryDep,
    settings: SettingsDep,
    study_id: ResourceId,
) -> Job:
    """Run a canceled or failed study again, under the same id and job: its canceled and failed runs
    are queued again, its succeeded runs kept. 409 while it is queued or running, and once it has
    succeeded (results are immutable); 429 beyond your submission rate or ride quota."""
    study = visible_study(archive, settings, caller, study_id)
    check_owner(study, caller, "re-run")
    rerun = _rerun(archive, celery, settings, study, caller.owner)
    if rerun is None:
        raise _nothing_to_rerun(archive, archive.get_study(study_id))
    _accepted(response, rerun)
    return job_of(archive, rerun)


def _nothing_to_rerun(archive: Archive, study: StudyRecord) -> Problem:
    status = study_status(archive, study)
    why = f"the study is {status}; only a canceled study, or the failed runs of a failed one, run again"
    if study.status == StudyStatus.FAILED:  # failed with no failed run: every ride diverged
        why = "every run of the study succeeded and its rides diverged; the same inputs and seeds diverge again"
    return conflict("Nothing to re-run", why, study_status=status)


@router.delete("/{study_id}", status_code=204, response_class=Response, responses=responses(401, 403, 404, 409, 422))
def delete_study(caller: Writer, archive: ArchiveDep, settings: SettingsDep, study_id: ResourceId) -> Response:
    """Delete a finished or canceled study you own: it leaves every listing and its URLs answer 404
    (its id is never given again); its runs and files go unless another study shares them. 409 while
    it is queued or running: cancel it first."""
    study = visible_study(archive, settings, caller, study_id)
    check_owner(study, caller, "delete")
    try:
        archive.delete_study(study_id)
    except StudyLiveError:
        cancel = f"{API_PREFIX}/jobs/{study_id}/cancel"
        raise conflict(
            "Study not finished",
            f"the study is {study_status(archive, study)}; cancel it first ({cancel})",
            cancel=cancel,
        ) from None
    idempotency.forget_study(archive, study_id)
    return Response(status_code=204)


def _encode(index: int) -> str:
    return base64.urlsafe_b64encode(json.dumps({"after": index}).encode()).decode().rstrip("=")


def _decode(cursor: str) -> int:
    try:
        return int(json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))["after"])
    except (ValueError, KeyError, TypeError, binascii.Error):
        raise invalid_field("cursor", "not a cursor of this listing") from None


@router.get("/{study_id}/cases", response_model=Page[Case], responses=responses(401, 404, 422))
def list_cases(
    request: Request,
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    study_id: ResourceId,
    cursor: Cursor = None,
    limit: Limit = 100,
):
    """The cases the study's axes expand to, with their parameters, in case order."""
    visible_study(archive, settings, caller, study_id)
    after = _decode(cursor) if cursor else -1
    cases = [c for c in archive.list_cases(study_id) if c.index > after]
    page, more = cases[:limit], len(cases) > limit
    next_cursor = _encode(page[-1].index) if more else None
    link_next(request, response, next_cursor)
    return Page[Case](
        items=[Case(index=c.index, parameters=c.parameters, content_hash=c.content_hash) for c in page],
        next_cursor=next_cursor,
    )


def as_run(run: RunRecord, position: tuple[int, int] | None = None, *, owner: bool = False) -> Run:
    """The run as served; its error whole only to an ``owner`` of a study it belongs to."""
    chunk = run_input(run.inputs, "chunk") or {}
    return Run(
        id=run.id,
        content_hash=run.content_hash,
        status=run.status.value,
        attempt=run.attempt,
        worker=run.worker,
        case=position[0] if position else chunk.get("case"),
        first_realization=position[1] if position else chunk.get("first_realization"),
        realizations=chunk.get("count"),
        seed_entropy=None if run.seed_entropy is None else str(run.seed_entropy),
        spawn_key=list(run.spawn_key),
        arrays_hash=run.arrays_hash,
        created_at=run.created_at,
        started_at=run.started_at,
        heartbeat_at=run.heartbeat_at,
        finished_at=run.finished_at,
        error=run_error(run.error, full=owner),
        arrays=f"{API_PREFIX}/runs/{run.id}/arrays" if run.arrays_hash else None,
    )


@router.get("/{study_id}/runs", response_model=Page[Run], responses=responses(401, 404, 422))
def list_runs(
    request: Request,
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    study_id: ResourceId,
    status: Annotated[
        str | None,
        Query(pattern="^(queued|running|succeeded|failed|canceled)$", description="only runs in this status"),
    ] = None,
    cursor: Cursor = None,
    limit: Limit = 100,
):
    """The study's runs (chunks of realizations of a case): status, attempts, worker, times, errors (a
    summary; with the traceback for the key of the study's owner)."""
    study = visible_study(archive, settings, caller, study_id)
    owner = caller is not None and study.owner is not None and caller.owner == study.owner
    page = fetch(archive.list_runs, study_id=study_id, status=status, cursor=cursor, limit=limit)
    positions = archive.run_positions(study_id, [r.id for r in page.items])
    link_next(request, response, page.next_cursor)
    items = [as_run(r, positions.get(r.id), owner=owner) for r in page.items]
    return Page[Run](items=items, next_cursor=page.next_cursor)
