"""Calibrations and model updates as jobs: one row each (``inference_jobs``, migration 0004) and its
lifecycle, beside the studies' runs.

    create ──> queued ──claim──> running ──complete──> succeeded
                 ^                  │  └──fail──────> failed
                 └─ reap_stale (attempt < max) ─┤
                                                ├── reap_stale (attempt ≥ max) ──> failed
    cancel: queued | running ──> canceled (a running one's worker learns it at its next heartbeat
    and its result is dropped);  rerun: canceled | failed ──> queued (same id)

A calibration (``solver.ride.calibrate``) or an update (``solver.fe.update``) is one computation, not
a study of many chunks: it cannot be split across workers, and a worker lost in the middle means it
is computed again from the start (both are deterministic: the same document gives the same report).
As for runs, every state change is one conditional ``UPDATE … WHERE status = …`` in a write
transaction, so two workers never both claim a job, and a worker that lost its job (canceled,
reaped, taken over) cannot write a result over someone else's.

Identity as for studies: a job is its kind, its document's content (canonical JSON) and its owner
(``identity.study_identity`` of the content hash); the same document from the same owner is that
owner's job. Another owner's job of a document already computed is created succeeded, with that
report (nothing is computed twice); otherwise it is computed for them.

The report is kept as JSON *text* and served verbatim: the same bytes from SQLite and PostgreSQL.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import and_, or_, select, update
from sqlalchemy.exc import IntegrityError

from archive import pagination
from archive.errors import ArchiveError, NotFoundError
from archive.identity import canonical_json, content_hash, json_safe, study_identity
from archive.lifecycle import locked
from archive.queue import publish, task_id
from archive.records import Page
from archive.tables import InferenceJob

KINDS = ("calibration", "update")
RUN_INFERENCE = "sledyne.run_inference"  # the Celery task that computes a job (worker.inference)


class JobStatus(enum.StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"


LIVE = (JobStatus.QUEUED, JobStatus.RUNNING)
RERUNNABLE = (JobStatus.CANCELED, JobStatus.FAILED)


@dataclass(frozen=True)
class InferenceRecord:
    id: int
    kind: str
    content_hash: str
    title: str | None
    spec: str = field(repr=False)
    status: JobStatus
    attempt: int
    worker: str | None
    progress: Any
    result: str | None = field(repr=False)
    output: str | None = field(repr=False)
    error: Any
    owner: str | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None

    @property
    def document(self) -> dict:
        import json

        return json.loads(self.spec)


def _record(row: InferenceJob) -> InferenceRecord:
    values = {name: getattr(row, name) for name in InferenceRecord.__dataclass_fields__}
    values["status"] = JobStatus(row.status)
    return InferenceRecord(**values)


def sees(job: InferenceRecord, reader: str | None) -> bool:
    """Whether ``reader`` may see the job where reading needs a key (``archive.visibility``'s reader:
    None sees everything). A job is its owner's — a report says what the owner's observations and
    model are — and one made without an owner is everyone's; there is no shared job."""
    return reader is None or job.owner in (None, reader)


def job_hash(kind: str, document: Mapping[str, Any]) -> str:
    """The content hash of a job: its kind and its document's canonical JSON."""
    return content_hash({"kind": kind, "document": document})


def job_task_id(job: InferenceRecord, why: str) -> str:
    return task_id("inference", job.content_hash, job.id, job.attempt, why)


def dispatch(celery, job: InferenceRecord, why: str = "submit") -> bool:
    """Publish the job's message (a queued job only); False when the broker is down (the recovery
    pass publishes it later: the database holds the job)."""
    if job.status != JobStatus.QUEUED:
        return False
    return publish(celery, RUN_INFERENCE, (job.id,), job_task_id(job, why))


class InferenceJobs:
    """The jobs of an :class:`archive.store.Archive` (its sessions and clock)."""

    def __init__(self, archive):
        self.archive = archive

    def _read(self):
        return self.archive._read()

    def _write(self):
        return self.archive._write()

    def _now(self) -> datetime:
        return self.archive.clock()

    # --- submitting and reading ------------------------------------------------------------------

    def create(
        self, kind: str, document: Mapping[str, Any], *, title: str | None = None, owner: str | None = None
    ) -> tuple[InferenceRecord, bool]:
        """The owner's job of this document: (record, created). A new job of a document another
        owner's job has already computed is succeeded at once with that report."""
        if kind not in KINDS:
            raise ValueError(f"kind {kind!r}: one of {KINDS}")
        document = json_safe(dict(document), "document", nonfinite_as_null=False)
        digest = job_hash(kind, document)
        identity = study_identity(digest, owner)
        for _ in range(3):
            try:
                with self._write() as s:
                    row = s.scalars(select(InferenceJob).where(InferenceJob.identity_hash == identity)).one_or_none()
                    if row is not None:
                        return _record(row), False
                    done = s.scalars(
                        select(InferenceJob)
                        .where(InferenceJob.content_hash == digest, InferenceJob.status == JobStatus.SUCCEEDED.value)
                        .order_by(InferenceJob.id)
                        .limit(1)
                    ).first()
                    now = self._now()
                    row = InferenceJob(
                        kind=kind,
                        content_hash=digest,
                        identity_hash=identity,
                        title=title,
                        spec=canonical_json(document),
                        status=JobStatus.QUEUED.value,
                        attempt=0,
                        owner=owner,
                        created_at=now,
                    )
                    if done is not None:  # computed already for another owner: the same report
                        row.status, row.result, row.output = JobStatus.SUCCEEDED.value, done.result, done.output
                        row.progress = {**(done.progress or {}), "copied_from": done.id}
                        row.started_at = row.finished_at = now
                    s.add(row)
                    s.flush()
                    return _record(row), True
            except IntegrityError:  # a concurrent creator of the same identity (PostgreSQL): read theirs
                continue
        raise ArchiveError(f"could not create or find the {kind} job {identity}")

    def get(self, job_id: int, kind: str | None = None) -> InferenceRecord:
        with self._read() as s:
            row = s.get(InferenceJob, job_id)
            if row is None or (kind is not None and row.kind != kind):
                raise NotFoundError(f"no {kind or 'job'} {job_id}")
            return _record(row)

    def owned(self, kind: str, document: Mapping[str, Any], owner: str | None) -> InferenceRecord | None:
        identity = study_identity(job_hash(kind, json_safe(dict(document), "document")), owner)
        with self._read() as s:
            row = s.scalars(select(InferenceJob).where(InferenceJob.identity_hash == identity)).one_or_none()
            return None if row is None else _record(row)

    def list(
        self,
        kind: str | None = None,
        *,
        status: str | None = None,
        reader: str | None = None,
        cursor: str | None = None,
        limit: int = 100,
    ) -> Page[InferenceRecord]:
        """The jobs in submission order; with a ``reader``, only those it may see (``sees``)."""
        stmt = select(InferenceJob)
        if kind is not None:
            stmt = stmt.where(InferenceJob.kind == kind)
        if reader is not None:
            stmt = stmt.where(or_(InferenceJob.owner.is_(None), InferenceJob.owner == reader))
        if status is not None:
            stmt = stmt.where(InferenceJob.status == JobStatus(status).value)
        filters = {"kind": kind, "status": status, "reader": reader}
        return pagination.page(self._read, stmt, InferenceJob.id, _record, "inference", filters, cursor, limit)

    def ids(self, statuses) -> list[int]:
        with self._read() as s:
            values = [JobStatus(x).value for x in statuses]
            return list(
                s.scalars(select(InferenceJob.id).where(InferenceJob.status.in_(values)).order_by(InferenceJob.id))
            )

    # --- the worker's side -------------------------------------------------------------------------

    def _change(self, job_id: int, condition, **values) -> bool:
        with self._write() as s:
            stmt = update(InferenceJob).where(InferenceJob.id == job_id, condition).values(**values)
            return bool(s.execute(stmt.execution_options(synchronize_session=False)).rowcount)

    def claim(self, job_id: int, worker: str) -> InferenceRecord | None:
        """Take a queued job (attempt += 1); None when it is not queued (a redelivered message)."""
        now = self._now()
        queued = InferenceJob.status == JobStatus.QUEUED.value
        claimed = self._change(
            job_id,
            queued,
            status=JobStatus.RUNNING.value,
            attempt=InferenceJob.attempt + 1,
            worker=worker,
            started_at=now,
            heartbeat_at=now,
            finished_at=None,
            progress={"stage": "starting"},
        )
        return self.get(job_id) if claimed else None

    def _mine(self, worker: str):
        return and_(InferenceJob.status == JobStatus.RUNNING.value, InferenceJob.worker == worker)

    def heartbeat(self, job_id: int, worker: str, progress: Mapping[str, Any] | None = None) -> bool:
        """The worker is alive on the job (and how far it is); False: stop (canceled, reaped, taken over)."""
        values: dict[str, Any] = {"heartbeat_at": self._now()}
        if progress is not None:
            values["progress"] = json_safe(dict(progress), "progress")
        return self._change(job_id, self._mine(worker), **values)

    def complete(self, job_id: int, worker: str, result: str, output: str | None, progress: Mapping) -> bool:
        """Store the report (JSON text) and an update's deck; False, and nothing stored, when the job is
        no longer this worker's (canceled meanwhile: its result is not wanted)."""
        return self._change(
            job_id,
            self._mine(worker),
            status=JobStatus.SUCCEEDED.value,
            result=result,
            output=output,
            error=None,
            progress=json_safe(dict(progress), "progress"),
            finished_at=self._now(),
        )

    def fail(self, job_id: int, worker: str, error: Mapping[str, Any]) -> bool:
        return self._change(
            job_id,
            self._mine(worker),
            status=JobStatus.FAILED.value,
            error=json_safe(dict(error), "error"),
            finished_at=self._now(),
        )

    def reap_stale(self, older_than_s: float, max_attempts: int) -> tuple[list[int], list[int]]:
        """Running jobs without a heartbeat for ``older_than_s``: queued again (requeued), or failed
        once they have had ``max_attempts`` attempts. Returns (requeued, failed) ids."""
        now = self._now()
        stale = and_(
            InferenceJob.status == JobStatus.RUNNING.value,
            InferenceJob.heartbeat_at < now - timedelta(seconds=older_than_s),
        )
        requeued: list[int] = []
        failed: list[int] = []
        with self._write() as s:
            rows = s.execute(
                locked(select(InferenceJob.id, InferenceJob.attempt, InferenceJob.worker).where(stale), s)
            ).all()
        for job_id, attempt, worker in rows:
            lost = {
                "type": "stale-heartbeat",
                "title": "worker lost",
                "detail": f"no heartbeat from {worker} for over {older_than_s:g} s (attempt {attempt})",
                "where": "worker",
                "worker": worker,
                "attempt": attempt,
            }
            if attempt >= max_attempts:
                if self._change(job_id, stale, status=JobStatus.FAILED.value, finished_at=now, error=lost):
                    failed.append(job_id)
            elif self._change(job_id, stale, status=JobStatus.QUEUED.value, worker=None, error=lost):
                requeued.append(job_id)
        return requeued, failed

    # --- the owner's side -------------------------------------------------------------------------

    def cancel(self, job_id: int) -> InferenceRecord:
        """Cancel a queued or running job (a running one's worker stops caring at its next heartbeat);
        a finished job is left as it is."""
        live = InferenceJob.status.in_([st.value for st in LIVE])
        self._change(job_id, live, status=JobStatus.CANCELED.value, finished_at=self._now())
        return self.get(job_id)

    def rerun(self, job_id: int) -> bool:
        """A canceled or failed job queued again under its id (fresh attempts); False otherwise."""
        lost = InferenceJob.status.in_([st.value for st in RERUNNABLE])
        return self._change(
            job_id,
            lost,
            status=JobStatus.QUEUED.value,
            attempt=0,
            worker=None,
            error=None,
            result=None,
            output=None,
            progress=None,
            started_at=None,
            heartbeat_at=None,
            finished_at=None,
        )
