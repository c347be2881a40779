"""Calibrations (``sledyne calibrate`` as a job): submit a calibration spec (202 + Location), poll
its job, fetch its report, cancel it, list them. The routes every inference job has — submit, list,
get, result, cancel — are made here by ``job_routes`` for calibrations and for updates
(``api.routes.updates``); each kind brings its own validation.

Submission is validated in full before anything is stored, with the solver's own checks, so what a
worker cannot do is a 422 naming the field now rather than a failed job later: the spec against
``CalibrationSpec``; the ride's model named as ``archive:<sha256>`` (or an uploaded model's id) and
no server path (``api.spec_checks``); the solver's ``Calibration`` set up on the archived model
(unknown spec paths, paths that are not numbers, bounds the ride spec refuses, observations of a
slipper the ride lacks, an ensemble under 8); the sled analysed as a worker will (slipper grids the
model lacks) and the ride's physical ranges and cost checked at the start and at every parameter's
bounds. Owners, keys, ``Idempotency-Key``, the submission rate and the ride quota are the studies'
(``api.deps``, ``api.idempotency``, ``api.fairness``); the ride quota counts a calibration as its
ensembles (one per case) times its profile points plus one, the rides it rides at least. Test
records (``observations[].record``) are files of the command line's machine: over HTTP an
observation gives its value.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ValidationError

from api import idempotency
from api.deps import ArchiveDep, CeleryDep, Reader, ResourceId, SettingsDep, Submitter, Writer
from api.documents import decode, document_format, read_body
from api.fairness import check_ride_quota
from api.jobs import redact, run_error
from api.keys import Caller
from api.pagination import Cursor, Limit, fetch, link_next
from api.problems import FieldError, Problem, conflict, invalid, invalid_field, not_found, pointer, responses
from api.problems import validation_errors as pydantic_errors
from api.routes.studies import _parse_spec as parse_spec
from api.schemas import Page
from api.settings import API_PREFIX, ApiSettings
from api.spec_checks import check_cost, check_physical, check_references, check_sleds, check_unit_free_bounds
from api.visibility import reader_of
from archive import visibility as visibility_rules
from archive.identity import sha256_hex
from archive.inference import RERUNNABLE, InferenceJobs, InferenceRecord, JobStatus, dispatch, job_hash, sees
from archive.references import model_ref
from archive.store import Archive, NotFoundError

RETRY_AFTER_S = "1"
RIDE_FIELDS = {"model": "ride.model", "modal_model": "ride.modal_model", "profile": "ride.profile.path",
               "reduced_model": "ride.reduced_model"}  # fmt: skip


# --- what a job looks like over HTTP -----------------------------------------------------------------


class JobLinks(BaseModel):
    self: str
    result: str | None = None
    deck: str | None = None
    cancel: str | None = None


class InferenceJob(BaseModel):
    """A calibration or update job: its status, its progress as the worker last reported it (stage,
    elapsed seconds; an update's residual evaluations of its ``max_iterations``), times, its error
    (where and why), links to its report (and an update's deck)."""

    id: int
    kind: str
    status: str
    name: str | None
    owner: str | None
    content_hash: str
    attempt: int
    progress: dict[str, Any] | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    error: dict[str, Any] | None
    links: JobLinks
    spec: dict[str, Any] | None = None


@dataclass(frozen=True)
class Kind:
    """One kind of inference job over HTTP: its name, its URL and how a submission is validated:
    ``validate(archive, settings, document, reader)`` → (the document to store, its title, rides for
    the quota); ``reader``: whose models it may name (``api.visibility.reader_of``)."""

    name: str
    plural: str
    command: str  # the CLI command whose --json report the job's result is
    validate: Callable[[Archive, ApiSettings, dict, str | None], tuple[dict, str | None, int]]
    has_deck: bool = False

    @property
    def base(self) -> str:
        return f"{API_PREFIX}/{self.plural}"


def as_job(job: InferenceRecord, kind: Kind, *, full: bool, with_spec: bool = False) -> InferenceJob:
    """The job as served; its error whole (with the traceback) only to its owner (``full``)."""
    url = f"{kind.base}/{job.id}"
    done = job.status == JobStatus.SUCCEEDED
    return InferenceJob(
        id=job.id,
        kind=job.kind,
        status=job.status.value,
        name=job.title,
        owner=job.owner,
        content_hash=job.content_hash,
        attempt=job.attempt,
        progress=job.progress,
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
        error=_error(job.error, full),
        links=JobLinks(
            self=url,
            result=f"{url}/result" if done else None,
            deck=f"{url}/deck" if done and kind.has_deck else None,
            cancel=f"{url}/cancel" if job.status in (JobStatus.QUEUED, JobStatus.RUNNING) else None,
        ),
        spec=job.document if with_spec else None,
    )


def _error(error: dict | None, full: bool) -> dict | None:
    """The error as a run's is shown (``api.jobs.run_error``), with where it happened for every reader."""
    shown = run_error(error, full=full)
    if shown is not None and not full:
        shown |= {k: redact(error[k]) for k in ("where", "field") if k in error}
    return shown


def owns(job: InferenceRecord, caller: Caller | None) -> bool:
    return caller is not None and (job.owner is None or job.owner == caller.owner)


def get_job_record(archive: Archive, kind: Kind, job_id: int, reader: str | None = None) -> InferenceRecord:
    """The job, or 404 — for an id that is not a job of this kind and for one ``reader`` may not see."""
    try:
        job = InferenceJobs(archive).get(job_id, kind.name)
    except NotFoundError:
        job = None
    if job is None or not sees(job, reader):
        raise not_found(f"no {kind.name} {job_id}")
    return job


# --- submitting ---------------------------------------------------------------------------------------


def submit_job(
    kind: Kind, archive: Archive, celery, settings, document: dict, caller: Caller, key: str | None
) -> tuple[InferenceRecord, bool]:
    """The owner's job of this document, and whether it is answered as it was (replayed): new ones
    are created and published; a canceled or failed one runs again under its id."""
    owner = caller.owner
    stored, title, rides = kind.validate(archive, settings, document, reader_of(settings, caller))
    jobs = InferenceJobs(archive)
    digest = job_hash(kind.name, stored)
    scoped = None if key is None else f"{kind.name}:{key}"  # the key names this kind's submission
    if scoped is not None:
        prior = idempotency.prior_study(archive, owner, scoped, digest)
        if prior is not None:
            try:
                return jobs.get(prior, kind.name), True
            except NotFoundError:
                pass
    job = jobs.owned(kind.name, stored, owner)
    replayed = True
    if job is not None and job.status in RERUNNABLE and jobs.rerun(job.id):
        job, replayed = jobs.get(job.id), False
        dispatch(celery, job, "rerun")
    elif job is None:
        if rides:
            check_ride_quota(archive, settings, owner, rides)
        job, _ = jobs.create(kind.name, stored, title=title, owner=owner)
        dispatch(celery, job)
        replayed = False
    if scoped is not None:
        idempotency.remember(archive, owner, scoped, digest, job.id)
    return job, replayed


def job_routes(router: APIRouter, kind: Kind) -> None:
    """Submit, list, get, result and cancel for ``kind`` on ``router``."""
    body = {
        "required": True,
        "description": f"A {kind.name} document, as JSON or YAML; models named as archive:<sha256> or by id.",
        "content": {"application/json": {"schema": {"type": "object"}}, "application/yaml": {"schema": {"type": "string"}}},
    }  # fmt: skip
    accepted = {
        202: {
            "description": "accepted: the job's status is at Location",
            "headers": {
                "Location": {"description": "the job resource", "schema": {"type": "string"}},
                "Retry-After": {"description": "seconds before polling the job", "schema": {"type": "integer"}},
            },
        }
    }

    async def submit(
        request: Request,
        response: Response,
        caller: Submitter,
        archive: ArchiveDep,
        celery: CeleryDep,
        settings: SettingsDep,
        idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key", max_length=255)] = None,
    ) -> InferenceJob:
        raw = await read_body(request, settings.max_spec_bytes, f"a {kind.name} document")
        document = parse_spec(decode(raw), document_format(request, None))
        if not isinstance(document, dict):
            raise invalid_field("body", f"a {kind.name} document is a mapping, not a {type(document).__name__}")
        job, replayed = await run_in_threadpool(
            submit_job, kind, archive, celery, settings, document, caller, idempotency_key
        )
        response.headers["Location"] = f"{kind.base}/{job.id}"
        response.headers["Retry-After"] = RETRY_AFTER_S
        if replayed:
            response.headers["Idempotent-Replayed"] = "true"
        return as_job(job, kind, full=True)

    def listing(
        request: Request,
        response: Response,
        caller: Reader,
        archive: ArchiveDep,
        settings: SettingsDep,
        status: Annotated[JobStatus | None, Query()] = None,
        cursor: Cursor = None,
        limit: Limit = 100,
    ) -> Page[InferenceJob]:
        jobs = InferenceJobs(archive)
        reader = reader_of(settings, caller)
        page = fetch(functools.partial(jobs.list, kind.name), status=status, reader=reader, cursor=cursor, limit=limit)
        link_next(request, response, page.next_cursor)
        return Page[InferenceJob](items=[as_job(j, kind, full=False) for j in page.items], next_cursor=page.next_cursor)

    def get(
        response: Response, caller: Reader, archive: ArchiveDep, settings: SettingsDep, job_id: ResourceId
    ) -> InferenceJob:
        job = get_job_record(archive, kind, job_id, reader_of(settings, caller))
        if job.status in (JobStatus.QUEUED, JobStatus.RUNNING):
            response.headers["Retry-After"] = RETRY_AFTER_S
        return as_job(job, kind, full=owns(job, caller), with_spec=True)

    def result(
        request: Request, caller: Reader, archive: ArchiveDep, settings: SettingsDep, job_id: ResourceId
    ) -> Response:
        job = get_job_record(archive, kind, job_id, reader_of(settings, caller))
        return finished_text(request, job, job.result, "application/json")

    def cancel(caller: Writer, archive: ArchiveDep, settings: SettingsDep, job_id: ResourceId) -> InferenceJob:
        job = get_job_record(archive, kind, job_id, reader_of(settings, caller))
        if job.owner is not None and job.owner != caller.owner:
            raise Problem(403, "Forbidden", f"only the {kind.name}'s owner may cancel it", kind="forbidden")
        if job.status in (JobStatus.SUCCEEDED, JobStatus.FAILED):
            raise conflict("Job finished", f"the {kind.name} has {job.status.value}; there is nothing to cancel")
        return as_job(InferenceJobs(archive).cancel(job_id), kind, full=True)

    ok_json = {200: {"description": f"the report, as `sledyne {kind.command} --json` prints it",
                     "content": {"application/json": {"schema": {"type": "object"}}}}}  # fmt: skip
    route = router.add_api_route
    route(
        "",
        submit,
        methods=["POST"],
        status_code=202,
        response_model=InferenceJob,
        name=f"submit_{kind.name}",
        responses={**accepted, **responses(401, 403, 413, 415, 422, 429)},
        openapi_extra={"requestBody": body},
        summary=f"Submit a {kind.name}: 202 and its job; your own earlier job of the same document is the answer",
    )
    route(
        "",
        listing,
        methods=["GET"],
        response_model=Page[InferenceJob],
        name=f"list_{kind.plural}",
        responses=responses(401, 422),
        summary=f"{kind.plural.capitalize()} in submission order",
    )
    route(
        "/{job_id}",
        get,
        methods=["GET"],
        response_model=InferenceJob,
        name=f"get_{kind.name}",
        responses=responses(401, 404, 422),
        summary="Status, progress, times, error and links",
    )
    route(
        "/{job_id}/result",
        result,
        methods=["GET"],
        response_class=Response,
        name=f"get_{kind.name}_result",
        responses={**ok_json, 304: {"description": "not modified"}, **responses(401, 404, 409, 422)},
        summary="The report (409 until the job has succeeded)",
    )
    route("/{job_id}/cancel", cancel, methods=["POST"], status_code=202, response_model=InferenceJob,
          name=f"cancel_{kind.name}", responses=responses(401, 403, 404, 409, 422),
          summary="Cancel: a queued job at once, a running one's result is dropped")  # fmt: skip


def finished_text(request: Request, job: InferenceRecord, text: str | None, media_type: str, **headers) -> Response:
    """A succeeded job's stored text, with its hash as a strong ETag (304 on a match); 409 before."""
    if job.status != JobStatus.SUCCEEDED or text is None:
        raise conflict(
            "No result",
            f"the {job.kind} is {job.status.value}; its result exists once it has succeeded",
            job_status=job.status.value,
        )
    etag = f'"{sha256_hex(text.encode())}"'
    headers = {"ETag": etag, "Cache-Control": "public, max-age=31536000, immutable", **headers}
    if request.headers.get("if-none-match") == etag:
        return Response(status_code=304, headers=headers)
    return Response(text, media_type=media_type, headers=headers)


# --- validating a calibration ---------------------------------------------------------------------


def model_reference(archive: Archive, value: Any, field: str, reader: str | None) -> Any:
    """An uploaded model's id as its ``archive:<sha256>`` name (anything else as it is, for the
    checks); a model ``reader`` may not see is, as for studies, no uploaded model."""
    if isinstance(value, bool) or not isinstance(value, int):
        return value
    try:
        record = archive.get_model(value)
    except NotFoundError:
        record = None
    if record is None or not visibility_rules.sees_model(archive, record, reader):
        raise invalid_field(field, f"no uploaded model {value}")
    return model_ref(record.content_hash)


def dotted(field: str) -> str:
    """``parameters[0].path`` (the solver's) as ``parameters.0.path`` (the API's field paths)."""
    return re.sub(r"\[(\d+)\]", r".\1", field)


def validate_calibration(
    archive: Archive, settings: ApiSettings, document: dict, reader: str | None
) -> tuple[dict, str | None, int]:
    from archive.materialize import ride_document
    from solver.ride.calibrate import Calibration, CalibrationSpec
    from solver.ride.errors import RideInputError
    from solver.ride.spec import RideSpec

    title = "Invalid calibration spec"
    document = dict(document)
    name = document.get("name")
    if name is not None and not isinstance(name, str):
        raise invalid_field("name", "a short name for the calibration (a string)", title=title)
    if isinstance(document.get("ride"), dict):
        ride = document["ride"] = dict(document["ride"])
        for field in ("model", "modal_model"):
            if field in ride:
                ride[field] = model_reference(archive, ride[field], f"ride.{field}", reader)
    try:
        spec = CalibrationSpec.model_validate({k: v for k, v in document.items() if k != "name"})
    except ValidationError as exc:
        raise invalid(pydantic_errors(exc), title=title) from None
    check_references(archive, [spec.ride], RIDE_FIELDS, reader=reader)
    for j, case in enumerate(spec.cases or []):
        fields = {k: f"cases.{j}.{v}" for k, v in RIDE_FIELDS.items()}
        check_references(archive, [case.ride], fields, reader=reader)
    for i, o in enumerate(spec.observations):
        if o.record is not None:
            raise invalid_field(f"observations.{i}.record.file", "a test record is read from the server's files by "
                                "the command line (sledyne calibrate); over HTTP give the observed value", title=title)  # fmt: skip
    try:
        cal = Calibration(spec.model_copy(update={"ride": ride_document(archive, spec.ride)}), Path(settings.data_dir))
    except RideInputError as exc:
        raise invalid_field(dotted(exc.field), exc.reason, title=title) from None
    n = RideSpec.model_validate(spec.ride).realizations
    for c in range(len(cal.cases)):
        where = "ride" if not spec.cases else f"cases.{c}.ride"
        _check_ride(archive, settings, _archived(cal.document(cal.initial, c), spec.ride), n, where)
        for i, p in enumerate(spec.parameters):
            for bound in p.bounds:
                values = [bound if k == i else v for k, v in enumerate(cal.initial)]
                local = _archived(cal.document(values, c), spec.ride)
                _check_ride(archive, settings, local, n, f"parameters.{i}.bounds", bound)
    points = spec.optimizer.profile_points or (25 if len(spec.parameters) == 1 else 9)
    return document, name, n * len(cal.cases) * (points + 1)


def _archived(local: dict, ride: dict) -> dict:
    """A candidate's ride document with the ride's archived model names back (the checks expect them)."""
    return local | {field: ride[field] for field in ("model", "modal_model") if field in ride}


def _check_ride(archive, settings, doc: dict, n: int, place: str, bound: float | None = None) -> None:
    """The study checks of one ride (as a one-case study of ``n`` rides in one chunk): the sled
    analysed, physical ranges, cost; their fields given back under ``place``."""
    from solver.study.spec import StudySpec

    try:
        study = StudySpec.model_validate({"name": "calibration", "base": doc, "realizations": n, "chunk": n})
        rides = [study.base]
        check_unit_free_bounds(study, rides, settings)
        sleds = check_sleds(archive, study, rides, [doc])
        check_physical(study, rides, sleds, settings)
        check_cost(study, rides, sleds, settings)
    except ValidationError as exc:
        errors = pydantic_errors(exc)
        raise _placed(errors, place, bound) from None
    except Problem as problem:
        if problem.status != 422:
            raise
        errors = [FieldError(**e) for e in problem.extensions.get("errors") or []]
        raise _placed(errors, place, bound) from None


def _placed(errors: list[FieldError], place: str, bound: float | None) -> Problem:
    out = []
    for e in errors:
        inner = e.field.removeprefix("base.").removeprefix("base")
        if bound is None:
            field, detail = f"{place}.{inner}" if inner else place, e.detail
        else:
            field, detail = place, f"at the bound {bound:g}: {inner or 'ride'}: {e.detail}"
        out.append(FieldError(field=field, pointer=pointer(field.split(".")), detail=detail))
    return invalid(out, title="Invalid calibration spec")


CALIBRATION = Kind("calibration", "calibrations", "calibrate", validate_calibration)
router = APIRouter(prefix="/calibrations", tags=["calibrations"])
job_routes(router, CALIBRATION)
