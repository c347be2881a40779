"""The archive's API: :class:`Archive`, one method per thing a runner, worker, API or viewer does.

This module is the facade (``from archive.store import Archive, NotFoundError, …``); the ideas
behind it have modules of their own: the run state machine (``archive.lifecycle``), artifacts and
study tables (``archive.artifacts``), pagination (``archive.pagination``), row mappers
(``archive.rows``), a status poll's read (``archive.progress``), the errors (``archive.errors``).
Here: opening the archive, its sessions, models, studies and runs (docs/design.md §10; the database
is the source of truth, not the queue).

* **Identity and caching.** A run is the content hash of its inputs and seed (:class:`RunKey`). A study
  that asks for a computation the archive already holds links the existing run; a succeeded one is a
  cache hit, a failed or canceled one is queued again with a fresh attempt count. A study is its owner
  and its spec's content (``identity.study_identity``): one study per owner and spec, several owners'
  studies of one spec sharing its runs. Deleting a study (``archive.retention``) keeps what others share.
* **Idempotency.** ``put_model`` and ``create_study`` return the existing record for known content;
  ``complete_run`` on a succeeded run with the same summary and arrays is a no-op (a redelivered task),
  with different ones a :class:`RunConflictError` (results are immutable; the solver is deterministic, so a
  difference is a bug to surface, not to paper over). ``fail_run`` never overwrites a success.
* **Atomicity.** ``complete_run`` publishes the array file first (temp file, fsync, rename), then
  commits the run row and its artifact row in one transaction. A crash in between leaves a complete but
  unreferenced file (the retry finds it and reuses it) and the run still ``running`` — until its
  heartbeat goes stale and ``reap_stale`` queues it again. Nothing half-written is ever visible.
* **Concurrency.** Every state change is one conditional ``UPDATE … WHERE status = …`` inside a write
  transaction, so two workers can never both claim a run, on SQLite (``BEGIN IMMEDIATE``) or PostgreSQL
  (row locks; ``claim_next`` uses ``FOR UPDATE SKIP LOCKED``). A study's status is recomputed with its
  row locked, so the last two runs finishing at once still close the study.
* **Cooperative cancellation.** A worker calls ``heartbeat`` every few seconds; ``False`` means stop:
  the run was canceled (every study it belongs to was canceled), reaped, or taken over.
* **Lost workers.** ``reap_stale`` (run it periodically, e.g. from Celery beat or the CLI runner)
  returns the runs it queued again; whoever dispatches work must publish them anew.

Open one :class:`Archive` per process (the engine's connection pool is not shared across ``fork``; an
archive that finds itself in a child process drops the parent's connections and opens its own).
Times are the writers' UTC clocks; hosts are assumed NTP-synchronized, far better than heartbeat ages.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy import String, cast, delete, exists, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from archive import db, pagination
from archive import visibility as visibility_rules
from archive.arrays import ArrayStore
from archive.artifacts import PARQUET_MEDIA_TYPE, STUDY_TABLE, Artifacts
from archive.errors import ArchiveError, ModelInUseError, NotFoundError, RunConflictError, StudyLiveError
from archive.identity import content_hash, document_hash, document_text, json_safe, study_identity
from archive.lifecycle import (
    PENDING,
    RUN_ARRAYS,
    ReapResult,
    RunLifecycle,
    locked,
    needed_by_live_study,
    progress,
    refresh_studies,
)
from archive.progress import StudyState, run_positions, study_state
from archive.records import (
    CaseRecord,
    ModelRecord,
    Page,
    RunKey,
    RunRecord,
    RunStatus,
    StudyRecord,
    StudyRun,
    StudyStatus,
)
from archive.references import model_ref
from archive.retention import Retention
from archive.rows import case_record, model_record, run_record, study_record
from archive.settings import ArchiveSettings
from archive.tables import Artifact, Case, Model, Run, Study, StudyRunLink

__all__ = [
    "PARQUET_MEDIA_TYPE",
    "RUN_ARRAYS",
    "STUDY_TABLE",
    "Archive",
    "ArchiveError",
    "ModelInUseError",
    "NotFoundError",
    "ReapResult",
    "RunConflictError",
    "StudyLiveError",
    "StudyState",
]

_CHUNK = 500  # ids per IN (…) list: far below SQLite's bound-parameter limit
_FINISHED_STUDY = (StudyStatus.SUCCEEDED, StudyStatus.FAILED, StudyStatus.CANCELED)


class Archive(RunLifecycle, Artifacts, Retention):
    """The result archive: metadata database + content-addressed array files + Parquet tables."""

    def __init__(self, settings: ArchiveSettings, *, clock: Callable[[], datetime] | None = None):
        self.settings = settings
        self.engine = db.make_engine(settings.database_url, sqlite_busy_timeout_s=settings.sqlite_busy_timeout_s)
        self._writer = self.engine.execution_options(**db.WRITE)
        self.arrays = ArrayStore(settings.array_dir)
        self.table_dir = Path(settings.table_dir)
        self.clock = clock or (lambda: datetime.now(UTC))
        self._pid = os.getpid()

    @classmethod
    def open(cls, settings: ArchiveSettings | None = None, *, migrate: bool = True) -> Archive:
        """Open (and by default migrate to the newest schema) the archive the settings point at."""
        settings = settings or ArchiveSettings()
        archive = cls(settings)
        archive.arrays.root.mkdir(parents=True, exist_ok=True)
        archive.table_dir.mkdir(parents=True, exist_ok=True)
        if migrate:
            db.upgrade(archive.engine)
        return archive

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> Archive:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- sessions -----------------------------------------------------------------------------------

    def _check_process(self) -> None:
        if os.getpid() != self._pid:  # forked: the parent's pooled connections are not ours to use
            self.engine.dispose(close=False)
            self._pid = os.getpid()

    @contextlib.contextmanager
    def _read(self) -> Iterator[Session]:
        self._check_process()
        with Session(self.engine, expire_on_commit=False) as session, session.begin():
            yield session

    @contextlib.contextmanager
    def _write(self) -> Iterator[Session]:
        self._check_process()
        with Session(self._writer, expire_on_commit=False) as session, session.begin():
            yield session

    # --- models --------------------------------------------------------------------------------------

    def put_model(
        self,
        document: str | bytes | Mapping[str, Any],
        format: str,
        *,
        title: str | None = None,
        units: str | None = None,
        owner: str | None = None,
        visibility: str = visibility_rules.SHARED,
    ) -> ModelRecord:
        """Store a sled model document verbatim (idempotent by content hash: the first copy is kept,
        with its owner and visibility)."""
        text = document_text(document)
        digest = document_hash(text, format)
        visibility = visibility_rules.check(visibility)
        columns = dict(
            content_hash=digest,
            format=format,
            title=title,
            units=units,
            document=text,
            owner=owner,
            visibility=visibility,
        )

        def create(session: Session) -> Model:
            row = Model(**columns, created_at=self.clock())
            session.add(row)
            return row

        return model_record(self._get_or_create(Model, digest, create))

    def get_model(self, key: int | str) -> ModelRecord:
        with self._read() as s:
            return model_record(self._one(s, Model, key))

    def list_models(
        self, *, cursor: str | None = None, limit: int = 100, reader: str | None = None, owner: str | None = None
    ) -> Page[ModelRecord]:
        """Models in id order; those ``reader`` may see (``archive.visibility``; None: all), of ``owner``."""
        stmt = select(Model)
        if reader is not None:
            stmt = stmt.where(visibility_rules.model_clause(reader))
        if owner is not None:
            stmt = stmt.where(Model.owner == owner)
        filters = {"reader": reader, "owner": owner}
        return self._page(stmt, Model.id, model_record, "models", filters, cursor, limit)

    def delete_model(self, model_id: int) -> None:
        """Delete a model while no run names it (``ModelInUseError`` otherwise: their re-rides,
        histories and load cases need it). Its cached modes go with it; their files stay
        (content-addressed, possibly shared)."""
        with self._write() as s:
            digest = s.scalar(select(Model.content_hash).where(Model.id == model_id))
            if digest is None:
                raise NotFoundError(f"no model {model_id}")
            named = cast(Run.inputs, String).like(f"%{model_ref(digest)}%")
            if s.scalar(select(exists().where(named))):
                raise ModelInUseError(f"runs of a study name model {digest}")
            s.execute(delete(Artifact).where(Artifact.model_id == model_id))
            s.execute(delete(Model).where(Model.id == model_id))

    # --- studies -------------------------------------------------------------------------------------

    def create_study(
        self,
        spec_document: str | bytes | Mapping[str, Any],
        cases: Sequence[Mapping[str, Any]],
        runs: Sequence[RunKey],
        *,
        spec_format: str = "json",
        title: str | None = None,
        owner: str | None = None,
        visibility: str = visibility_rules.SHARED,
    ) -> StudyRecord:
        """Register a study, its cases and the runs it asks for, all in one transaction.

        Idempotent by owner and spec content: a repeat by the same owner returns the existing study
        untouched (so a client that retries a POST, or a runner restarted on the same spec, gets the
        same study); another owner gets a study of their own, whose runs are the same runs wherever
        their inputs and seeds are (a succeeded one is a cache hit, a running one is shared).
        """
        text = document_text(spec_document)
        digest = document_hash(text, spec_format)
        identity = study_identity(digest, owner)
        visibility = visibility_rules.check(visibility)
        parameters = [json_safe(dict(c), f"cases[{i}]", nonfinite_as_null=False) for i, c in enumerate(cases)]
        case_hashes = [content_hash(p) for p in parameters]
        seen: set[tuple[int, int]] = set()
        for key in runs:
            if not 0 <= key.case_index < len(cases):
                raise ValueError(f"run {key.case_index}/{key.realization}: no case {key.case_index}")
            if (key.case_index, key.realization) in seen:
                raise ValueError(f"run {key.case_index}/{key.realization} listed twice")
            seen.add((key.case_index, key.realization))
        run_hashes = [key.content_hash for key in runs]
        new_runs = {}
        for key, h in zip(runs, run_hashes, strict=True):
            new_runs.setdefault(
                h,
                dict(
                    content_hash=h,
                    status=RunStatus.QUEUED.value,
                    attempt=0,
                    seed_entropy=None if key.seed_entropy is None else str(int(key.seed_entropy)),
                    spawn_key=[int(k) for k in key.spawn_key],
                    inputs=key.documents(),
                ),
            )

        def create(session: Session) -> Study:
            now = self.clock()
            study = Study(
                content_hash=digest,
                identity_hash=identity,
                title=title,
                spec=text,
                spec_format=spec_format,
                status=StudyStatus.QUEUED.value,
                n_cases=len(cases),
                n_runs=len(runs),
                created_at=now,
                owner=owner,
                visibility=visibility,
            )
            session.add(study)
            session.flush()
            case_ids = (
                list(
                    session.scalars(
                        insert(Case).returning(Case.id, sort_by_parameter_order=True),
                        [
                            dict(study_id=study.id, index=i, parameters=p, content_hash=h)
                            for i, (p, h) in enumerate(zip(parameters, case_hashes, strict=True))
                        ],
                    )
                )
                if cases
                else []
            )
            run_ids = self._get_or_create_runs(session, new_runs, now)
            if runs:
                session.execute(
                    insert(StudyRunLink),
                    [
                        dict(
                            study_id=study.id,
                            case_id=case_ids[key.case_index],
                            realization=key.realization,
                            run_id=run_ids[h],
                        )
                        for key, h in zip(runs, run_hashes, strict=True)
                    ],
                )
            refresh_studies(session, self.clock(), [study.id])  # all cache hits: the study is already done
            return study

        row = self._get_or_create(Study, identity, create, column=Study.identity_hash)
        return self.get_study(row.id)

    def _get_or_create_runs(self, session: Session, new_runs: dict[str, dict], now: datetime) -> dict[str, int]:
        """{content hash: run id}, inserting the runs not yet archived and requeuing failed/canceled ones."""
        hashes = list(new_runs)
        ids: dict[str, int] = {}
        retry = []
        for chunk in _chunks(hashes):
            for run_id, h, status in session.execute(
                locked(select(Run.id, Run.content_hash, Run.status).where(Run.content_hash.in_(chunk)), session)
            ):
                ids[h] = run_id
                if status in (RunStatus.FAILED, RunStatus.CANCELED):
                    retry.append(run_id)
        for chunk in _chunks(retry):
            session.execute(
                update(Run)
                .where(Run.id.in_(chunk))
                .values(status=RunStatus.QUEUED.value, attempt=0, worker=None, started_at=None, finished_at=None)
                .execution_options(synchronize_session=False)
            )
        missing = [dict(new_runs[h], created_at=now) for h in hashes if h not in ids]
        if missing:
            for run_id, h in session.execute(
                insert(Run).returning(Run.id, Run.content_hash, sort_by_parameter_order=True), missing
            ):
                ids[h] = run_id
        return ids

    def get_study(self, key: int | str) -> StudyRecord:
        """The study with this id, or the first study of this spec content hash (of any owner)."""
        with self._read() as s:
            return study_record(self._one(s, Study, key))

    def owned_study(self, spec_hash: str, owner: str | None) -> StudyRecord | None:
        """The owner's study of the spec with this content hash (None: the owner has none)."""
        with self._read() as s:
            row = s.scalars(select(Study).where(Study.identity_hash == study_identity(spec_hash, owner))).one_or_none()
            return None if row is None else study_record(row)

    def list_studies(
        self,
        *,
        status: StudyStatus | str | None = None,
        cursor: str | None = None,
        limit: int = 100,
        reader: str | None = None,
        owner: str | None = None,
    ) -> Page[StudyRecord]:
        """Studies in id order; those ``reader`` may see (``archive.visibility``; None: all), of ``owner``."""
        stmt = select(Study)
        if status is not None:
            stmt = stmt.where(Study.status == StudyStatus(status).value)
        if reader is not None:
            stmt = stmt.where(visibility_rules.study_clause(reader))
        if owner is not None:
            stmt = stmt.where(Study.owner == owner)
        filters = {"status": status, "reader": reader, "owner": owner}
        return self._page(stmt, Study.id, study_record, "studies", filters, cursor, limit)

    def list_cases(self, study_id: int) -> list[CaseRecord]:
        with self._read() as s:
            rows = s.scalars(select(Case).where(Case.study_id == study_id).order_by(Case.index))
            return [case_record(r) for r in rows]

    def study_progress(self, study_id: int) -> dict[str, int]:
        """How many of the study's runs are in each status (every status present, zeros included)."""
        with self._read() as s:
            return {status.value: n for status, n in progress(s, study_id).items()}

    def study_state(self, study_id: int, kinds: Sequence[str], *, study: StudyRecord | None = None) -> StudyState:
        """A status poll's whole read (``archive.progress.study_state``)."""
        self._check_process()
        return study_state(self.engine, study_id, kinds, study)

    def run_positions(self, study_id: int, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
        """run id → (case index, first realization) in this study (a run may serve several studies)."""
        with self._read() as s:
            return run_positions(s, study_id, run_ids)

    def cancel_study(self, study_id: int) -> StudyRecord:
        """Cancel a study: its queued runs (unless another live study needs them) are canceled now, its
        running runs at their next heartbeat. A finished study is left as it is."""
        with self._write() as s:
            study = s.scalars(locked(select(Study).where(Study.id == study_id), s)).one_or_none()
            if study is None:
                raise NotFoundError(f"no study {study_id}")
            if study.status not in _FINISHED_STUDY:
                now = self.clock()
                study.status = StudyStatus.CANCELED.value
                study.finished_at = now
                s.flush()
                mine = select(StudyRunLink.run_id).where(StudyRunLink.study_id == study_id)
                s.execute(
                    update(Run)
                    .where(Run.status == RunStatus.QUEUED.value, Run.id.in_(mine), ~needed_by_live_study())
                    .values(status=RunStatus.CANCELED.value, finished_at=now)
                    .execution_options(synchronize_session=False)
                )
        return self.get_study(study_id)

    def rerun_study(self, study_id: int) -> bool:
        """Run a canceled or failed study again, under the same id: its failed and canceled runs are
        queued with fresh attempts, its succeeded runs kept (results are immutable), the tables of its
        last attempt dropped (its reduce step makes new ones). False, and nothing changed, for a study
        that is queued, running or succeeded, or failed with every run succeeded (its rides diverged:
        the same inputs and seeds diverge again); whoever gets True must dispatch it."""
        lost = Run.status.in_([RunStatus.FAILED.value, RunStatus.CANCELED.value])
        with self._write() as s:
            study = s.scalars(locked(select(Study).where(Study.id == study_id), s)).one_or_none()
            if study is None:
                raise NotFoundError(f"no study {study_id}")
            mine = select(StudyRunLink.run_id).where(StudyRunLink.study_id == study_id)
            if study.status == StudyStatus.FAILED:
                if not s.scalar(select(exists().where(Run.id.in_(mine), lost))):
                    return False
            elif study.status != StudyStatus.CANCELED:
                return False
            s.execute(
                update(Run)
                .where(Run.id.in_(mine), lost)
                .values(
                    status=RunStatus.QUEUED.value,
                    attempt=0,
                    worker=None,
                    error=None,
                    started_at=None,
                    heartbeat_at=None,
                    finished_at=None,
                )
                .execution_options(synchronize_session=False)
            )
            study.status = StudyStatus.QUEUED.value
            study.started_at = study.finished_at = study.error = None
            s.flush()
            refresh_studies(s, self.clock(), [study_id])  # every run a cache hit: succeeded at once
            dropped = self._drop_study_artifacts(s, study_id)
        self._remove_unreferenced(dropped)
        return True

    def pending_runs(self, study_id: int) -> list[StudyRun]:
        """What is left of a study: its queued and running runs, in case and realization order.

        After an interruption this is what a resumed runner has to do (run ``reap_stale`` first, so that
        runs left ``running`` by a dead process are queued again)."""
        return self._study_runs(study_id, statuses=PENDING)

    def study_runs(self, study_id: int, *, status: RunStatus | str | None = None) -> list[StudyRun]:
        """All the study's runs (or those in one status), in case and realization order."""
        return self._study_runs(study_id, statuses=None if status is None else (RunStatus(status),))

    def _study_runs(self, study_id: int, statuses: Sequence[RunStatus] | None) -> list[StudyRun]:
        stmt = (
            select(StudyRunLink.study_id, Case.index, StudyRunLink.realization, Run)
            .join(Case, Case.id == StudyRunLink.case_id)
            .join(Run, Run.id == StudyRunLink.run_id)
            .where(StudyRunLink.study_id == study_id)
            .order_by(Case.index, StudyRunLink.realization)
        )
        if statuses is not None:
            stmt = stmt.where(Run.status.in_([s.value for s in statuses]))
        with self._read() as s:
            return [StudyRun(sid, ci, re, run_record(run)) for sid, ci, re, run in s.execute(stmt)]

    # --- runs ----------------------------------------------------------------------------------------

    def get_run(self, key: int | str) -> RunRecord:
        with self._read() as s:
            return run_record(self._one(s, Run, key))

    def list_runs(
        self,
        *,
        study_id: int | None = None,
        status: RunStatus | str | None = None,
        cursor: str | None = None,
        limit: int = 100,
    ) -> Page[RunRecord]:
        stmt = select(Run)
        if study_id is not None:
            stmt = stmt.where(Run.id.in_(select(StudyRunLink.run_id).where(StudyRunLink.study_id == study_id)))
        if status is not None:
            stmt = stmt.where(Run.status == RunStatus(status).value)
        filters = {"study_id": study_id, "status": status}
        return self._page(stmt, Run.id, run_record, "runs", filters, cursor, limit)

    # --- shared machinery ----------------------------------------------------------------------------

    def _one(self, s: Session, table, key: int | str):
        column = table.content_hash if isinstance(key, str) else table.id
        # By hash, the first row: studies of several owners may share a spec hash (ids are unique).
        row = s.scalars(select(table).where(column == key).order_by(table.id).limit(1)).first()
        if row is None:
            raise NotFoundError(f"no {table.__tablename__[:-1]} {key!r}")
        return row

    def _get_or_create(self, table, digest: str, create: Callable[[Session], Any], *, column=None):
        """The row with this hash in its unique ``column`` (the content hash by default), created by
        ``create`` if absent. A concurrent creator on PostgreSQL makes our insert violate the unique
        hash: then theirs is read."""
        column = table.content_hash if column is None else column
        for _ in range(3):
            try:
                with self._write() as s:
                    row = s.scalars(select(table).where(column == digest)).one_or_none()
                    if row is None:
                        row = create(s)
                        s.flush()
                    return row
            except IntegrityError:
                continue
        raise ArchiveError(f"could not create or find {table.__tablename__} {digest}")

    def _page(self, stmt, id_column, to_record, listing: str, filters: dict, cursor: str | None, limit: int) -> Page:
        return pagination.page(self._read, stmt, id_column, to_record, listing, filters, cursor, limit)


def _chunks(items: Sequence, size: int = _CHUNK) -> Iterator[Sequence]:
    for i in range(0, len(items), size):
        yield items[i : i + size]
