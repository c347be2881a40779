"""The run state machine: claiming, heartbeats, results, failures, reaping, and the study status
that follows from its runs' states.

    create_study ──> queued ──claim_run/claim_next──> running ──complete_run──> succeeded
                       ^                                 │  └──fail_run──────> failed
                       └──── reap_stale (attempt < max) ─┤
                                                         ├── reap_stale (attempt ≥ max) ──> failed
    cancel_study: queued ──> canceled;  running ──(its next heartbeat)──> canceled

Every state change is one conditional ``UPDATE … WHERE status = …`` inside a write transaction
(``Archive._write``), so two workers can never both claim a run (``claim_fair`` claims like
``claim_next``, choosing among owners: ``archive.fairness``); ``refresh_studies`` recomputes the
status of the studies a changed run belongs to with their rows locked. ``RunLifecycle`` is a part
of :class:`archive.store.Archive` (docs/design.md §10).
"""

from __future__ import annotations

import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

import numpy as np
from sqlalchemy import and_, exists, func, select, update
from sqlalchemy.orm import Session, aliased

from archive.arrays import MEDIA_TYPE as HDF5_MEDIA_TYPE
from archive.arrays import pause_point
from archive.errors import NotFoundError, RunConflictError
from archive.fairness import Turns, fair_order, live_studies_of, queue_heads, running_by_owner, studies_of_runs
from archive.identity import canonical_json, json_safe
from archive.provenance import machine, software_versions
from archive.records import RunRecord, RunStatus, StudyRecord, StudyStatus
from archive.rows import run_record
from archive.tables import Artifact, Run, Study, StudyRunLink

RUN_ARRAYS = "run-arrays"  # artifact kind of the arrays a run's completion stores
PENDING = (RunStatus.QUEUED, RunStatus.RUNNING)


@dataclass(frozen=True)
class ReapResult:
    requeued: tuple[int, ...]  # run ids queued again: publish their tasks anew
    failed: tuple[int, ...]  # run ids failed for good (attempt bound reached)


class RunLifecycle:
    """The run transitions of :class:`archive.store.Archive` (its sessions, clock and array store)."""

    def claim_run(self, run_id: int, worker: str) -> RunRecord | None:
        """Take a queued run for ``worker`` (attempt += 1); None if it is not queued — already running
        elsewhere, succeeded, failed or canceled — so a redelivered task simply returns."""
        with self._write() as s:
            if not self._claim(s, run_id, worker):
                if s.get(Run, run_id) is None:
                    raise NotFoundError(f"no run {run_id}")
                return None
            return run_record(s.get(Run, run_id))

    def claim_next(self, worker: str, *, study_id: int | None = None) -> RunRecord | None:
        """Take the oldest queued run (of one study, or any); None when nothing is queued."""
        while True:
            with self._write() as s:
                stmt = select(Run.id).where(Run.status == RunStatus.QUEUED.value).order_by(Run.id).limit(1)
                if study_id is not None:
                    stmt = stmt.where(Run.id.in_(select(StudyRunLink.run_id).where(StudyRunLink.study_id == study_id)))
                run_id = s.scalar(locked(stmt, s, skip_locked=True))
                if run_id is None:
                    return None
                if self._claim(s, run_id, worker):
                    return run_record(s.get(Run, run_id))

    def claim_fair(self, worker: str, turns: Turns) -> RunRecord | None:
        """Take the next queued run of any live study, the owners served in turn (``archive.fairness``:
        fewest running, then least recently served by ``turns``, then oldest); None when nothing is
        queued. The heads are read without the write lock (a claim is conditional: a head another
        worker took meanwhile is skipped), so choosing costs the other writers nothing."""
        while True:
            with self._read() as s:
                heads, running = queue_heads(s), running_by_owner(s)
            if not heads:
                return None
            for owner in fair_order(heads, running, turns.served):
                run = self._claim_head(heads[owner], worker)
                if run is not None:
                    turns.serve(owner)
                    return run
            # every head was taken by other workers since it was read: look again

    def _claim_head(self, run_id: int, worker: str) -> RunRecord | None:
        """Claim this run if it is still queued and no other worker is claiming it right now."""
        with self._write() as s:
            head = select(Run.id).where(Run.id == run_id, Run.status == RunStatus.QUEUED.value)
            if s.scalar(locked(head, s, skip_locked=True)) is None or not self._claim(s, run_id, worker):
                return None
            return run_record(s.get(Run, run_id))

    def run_studies(self, run_ids: Sequence[int]) -> list[int]:
        """The ids of the studies these runs belong to."""
        with self._read() as s:
            return studies_of_runs(s, run_ids)

    def live_studies_of(self, owner: str | None) -> list[StudyRecord]:
        """The owner's queued and running studies, oldest first."""
        with self._read() as s:
            return live_studies_of(s, owner)

    def _claim(self, s: Session, run_id: int, worker: str) -> bool:
        now = self.clock()
        claimed = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.status == RunStatus.QUEUED.value)
            .values(
                status=RunStatus.RUNNING.value,
                attempt=Run.attempt + 1,
                worker=worker,
                started_at=now,
                heartbeat_at=now,
                finished_at=None,
            )
            .execution_options(synchronize_session=False)
        ).rowcount
        if claimed:
            refresh_studies(s, self.clock(), studies_of(s, run_id))
        return bool(claimed)

    def heartbeat(self, run_id: int, worker: str) -> bool:
        """Record that ``worker`` is alive on the run; False means stop working on it (canceled,
        reaped as stale, or claimed by another worker since)."""
        with self._write() as s:
            alive = s.execute(
                update(Run)
                .where(Run.id == run_id, Run.status == RunStatus.RUNNING.value, Run.worker == worker)
                .values(heartbeat_at=self.clock())
                .execution_options(synchronize_session=False)
            ).rowcount
            if not alive:
                return False
            links = s.scalar(select(func.count()).select_from(StudyRunLink).where(StudyRunLink.run_id == run_id))
            live = s.scalar(
                select(func.count())
                .select_from(StudyRunLink)
                .join(Study, Study.id == StudyRunLink.study_id)
                .where(StudyRunLink.run_id == run_id, Study.status != StudyStatus.CANCELED.value)
            )
            if links and not live:
                s.execute(
                    update(Run)
                    .where(Run.id == run_id)
                    .values(status=RunStatus.CANCELED.value, finished_at=self.clock())
                    .execution_options(synchronize_session=False)
                )
                return False
            return True

    def complete_run(
        self,
        run_id: int,
        summary: Mapping[str, Any],
        arrays: Mapping[str, np.ndarray] | None = None,
        provenance: Mapping[str, Any] | None = None,
    ) -> RunRecord:
        """Store a run's result: the arrays file first (atomic, content-addressed), then the run row
        and its artifact row in one transaction. A result is accepted from any state but succeeded (a
        late result from a worker thought lost is still a valid result)."""
        summary_json = json_safe(dict(summary), "summary")
        stored = self.arrays.put(arrays) if arrays else None
        arrays_hash = None if stored is None else stored.content_hash
        pause_point("arrays-written")
        with self._write() as s:
            run = s.scalars(locked(select(Run).where(Run.id == run_id), s)).one_or_none()
            if run is None:
                raise NotFoundError(f"no run {run_id}")
            if run.status == RunStatus.SUCCEEDED:
                if run.arrays_hash == arrays_hash and canonical_json(run.summary) == canonical_json(summary_json):
                    return run_record(run)
                raise RunConflictError(f"run {run_id} already succeeded with a different result")
            now = self.clock()
            extra = json_safe(dict(provenance or {}), "provenance")
            run.status = RunStatus.SUCCEEDED.value
            run.summary = summary_json
            run.arrays_hash = arrays_hash
            run.error = None
            run.finished_at = now
            run.provenance = {
                **extra,
                "software": {**software_versions(), **extra.get("software", {})},
                "machine": machine(),
                "worker": run.worker,
                "attempt": run.attempt,
            }
            if stored is not None:
                s.add(
                    Artifact(
                        content_hash=stored.content_hash,
                        kind=RUN_ARRAYS,
                        path=stored.path,
                        size=stored.size,
                        media_type=HDF5_MEDIA_TYPE,
                        run_id=run_id,
                        created_at=now,
                    )
                )
            s.flush()
            pause_point("run-row-written")  # the transaction is written but not committed
            refresh_studies(s, self.clock(), studies_of(s, run_id))
            return run_record(run)

    def fail_run(self, run_id: int, error: BaseException | Mapping[str, Any] | str) -> RunRecord:
        """Mark a run failed with its error (an exception, a problem-like mapping, or a message).
        A succeeded run stays succeeded: a late failure report of a duplicate must not erase a result."""
        error_json = _error_json(error)
        with self._write() as s:
            run = s.scalars(locked(select(Run).where(Run.id == run_id), s)).one_or_none()
            if run is None:
                raise NotFoundError(f"no run {run_id}")
            if run.status != RunStatus.SUCCEEDED:
                run.status = RunStatus.FAILED.value
                run.error = error_json
                run.finished_at = self.clock()
                s.flush()
                refresh_studies(s, self.clock(), studies_of(s, run_id))
            return run_record(run)

    def reap_stale(self, older_than_s: float, max_attempts: int) -> ReapResult:
        """Running runs whose last heartbeat is older than ``older_than_s``: queued again, or failed
        once they have had ``max_attempts`` attempts (a run that kills its worker every time must not
        loop forever — the Celery docs' warning about ``task_reject_on_worker_lost``)."""
        now = self.clock()
        cutoff = now - timedelta(seconds=older_than_s)
        stale = and_(Run.status == RunStatus.RUNNING.value, Run.heartbeat_at < cutoff)
        requeued: list[int] = []
        failed: list[int] = []
        with self._write() as s:
            for run_id, attempt, worker in s.execute(
                locked(select(Run.id, Run.attempt, Run.worker).where(stale).order_by(Run.id), s)
            ):
                lost = {
                    "type": "stale-heartbeat",
                    "title": "worker lost",
                    "detail": f"no heartbeat from {worker} for over {older_than_s:g} s (attempt {attempt})",
                    "worker": worker,
                    "attempt": attempt,
                }
                if attempt >= max_attempts:
                    outcome, values = failed, dict(status=RunStatus.FAILED.value, finished_at=now, error=lost)
                else:
                    outcome, values = requeued, dict(status=RunStatus.QUEUED.value, worker=None, error=lost)
                # Conditional on still being stale: a heartbeat that just arrived keeps the run.
                if self._transition(s, run_id, stale, values):
                    outcome.append(run_id)
            studies = sorted({sid for run_id in failed for sid in studies_of(s, run_id)})
            refresh_studies(s, self.clock(), studies)
        return ReapResult(tuple(requeued), tuple(failed))

    def _transition(self, s: Session, run_id: int, condition, values: dict) -> bool:
        stmt = update(Run).where(Run.id == run_id, condition).values(**values)
        return bool(s.execute(stmt.execution_options(synchronize_session=False)).rowcount)


def refresh_studies(s: Session, now: datetime, study_ids: Sequence[int]) -> None:
    """Recompute the status of studies after their runs changed. The study row is locked first
    (ascending ids: one lock order), so of two runs finishing at once the second sees the first.
    Existence checks first: the full count by status is paid only when the study may be done."""
    for study_id in sorted(set(study_ids)):
        study = s.scalars(locked(select(Study).where(Study.id == study_id), s)).one()
        if study.status == StudyStatus.CANCELED:
            continue
        if _any_run(s, study_id, Run.status.in_([st.value for st in PENDING])):
            if study.status != StudyStatus.RUNNING and _any_run(s, study_id, Run.status != RunStatus.QUEUED.value):
                study.status = StudyStatus.RUNNING.value
                study.started_at = study.started_at or now
                study.finished_at = None
                study.error = None
            continue
        counts = progress(s, study_id)
        lost = counts[RunStatus.FAILED] + counts[RunStatus.CANCELED]
        study.status = (StudyStatus.FAILED if lost else StudyStatus.SUCCEEDED).value
        study.finished_at = now
        study.started_at = study.started_at or now
        study.error = {"failed_runs": counts[RunStatus.FAILED]} if lost else None


def locked(stmt, session: Session, **kw):
    """Row locks where the database has them (PostgreSQL); SQLite's write lock already covers it."""
    return stmt.with_for_update(**kw) if session.bind.dialect.name == "postgresql" else stmt


def studies_of(s: Session, run_id: int) -> list[int]:
    return list(s.scalars(select(StudyRunLink.study_id).where(StudyRunLink.run_id == run_id).distinct()))


def needed_by_live_study():
    """A run still belongs to a study that is not canceled (so canceling one study must not stop it)."""
    other = aliased(StudyRunLink)
    return exists(
        select(other.id)
        .join(Study, Study.id == other.study_id)
        .where(other.run_id == Run.id, Study.status != StudyStatus.CANCELED.value)
    )


def _any_run(s: Session, study_id: int, condition) -> bool:
    """Whether any run of the study meets the condition (stops at the first)."""
    return bool(
        s.scalar(
            select(
                exists(
                    select(StudyRunLink.id)
                    .join(Run, Run.id == StudyRunLink.run_id)
                    .where(StudyRunLink.study_id == study_id, condition)
                )
            )
        )
    )


def progress(s: Session, study_id: int) -> dict[RunStatus, int]:
    counts = dict.fromkeys(RunStatus, 0)
    for status, n in s.execute(
        select(Run.status, func.count())
        .join(StudyRunLink, StudyRunLink.run_id == Run.id)
        .where(StudyRunLink.study_id == study_id)
        .group_by(Run.status)
    ):
        counts[RunStatus(status)] = n
    return counts


def _error_json(error: BaseException | Mapping[str, Any] | str) -> dict:
    if isinstance(error, BaseException):
        return {
            "type": f"{type(error).__module__}.{type(error).__qualname__}",
            "title": type(error).__name__,
            "detail": str(error),
            "traceback": "".join(traceback.format_exception(error)),
        }
    if isinstance(error, Mapping):
        return json_safe(dict(error), "error")
    return {"title": "run failed", "detail": str(error)}
