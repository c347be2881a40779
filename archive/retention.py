"""Deleting a study, and what is kept of it: the retention rule of runs and files.

A study is deleted with its cases, its links to runs and its own artifacts (tables, per-realization
Parquet). Runs are shared between studies (two owners' studies of one spec, or two sweeps that meet
at a case): a run goes with the study only when no other study links it, and with it its artifacts
(arrays, histories, load cases). A file goes when no artifact row names it any more — files are
content-addressed, so two studies with the same tables hold one file — and it goes at once, after
the rows' deletion is committed (a crash in between leaves an unreferenced file, never a row
without its file). Models are not a study's: they stay until deleted themselves. Ids are never
given again (AUTOINCREMENT on SQLite, sequences on PostgreSQL), so a deleted study's URLs stay 404.

A study that is queued or running cannot be deleted (``StudyLiveError``): cancel it first. A run of a
canceled study may still be computing when the study goes (cancellation reaches it at its next
heartbeat); its row goes with the study, so its worker's next heartbeat says stop and its result is
dropped. ``Retention`` is a part of :class:`archive.store.Archive` (its sessions and stores).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from archive.artifacts import PARQUET_MEDIA_TYPE
from archive.errors import NotFoundError, StudyLiveError
from archive.lifecycle import locked
from archive.records import StudyStatus
from archive.tables import Artifact, Case, Run, Study, StudyRunLink

_LIVE = (StudyStatus.QUEUED.value, StudyStatus.RUNNING.value)
_CHUNK = 500  # ids per IN (…) list: far below SQLite's bound-parameter limit

# (content hash, path relative to its store, media type: which store). Files are content-addressed:
# their path is their hash's, so rows naming a file are found by the (indexed) hash.
StoredFile = tuple[str, str, str]


class Retention:
    """Study deletion for :class:`archive.store.Archive`."""

    def delete_study(self, study_id: int) -> None:
        """Delete a finished or canceled study, the runs no other study shares, and their artifacts;
        then the files nothing names any more (see the module docstring)."""
        with self._write() as s:
            study = s.scalars(locked(select(Study).where(Study.id == study_id), s)).one_or_none()
            if study is None:
                raise NotFoundError(f"no study {study_id}")
            if study.status in _LIVE:
                raise StudyLiveError(f"study {study_id} is {study.status}: cancel it first")
            alone = _runs_only_of(s, study_id)
            files = self._drop_study_artifacts(s, study_id)
            for chunk in _chunks(alone):
                files += _artifact_files(s, Artifact.run_id.in_(chunk))
            _delete_in(s, Artifact, Artifact.run_id, alone)
            s.execute(delete(StudyRunLink).where(StudyRunLink.study_id == study_id))
            s.execute(delete(Case).where(Case.study_id == study_id))
            _delete_in(s, Run, Run.id, alone)
            s.execute(delete(Study).where(Study.id == study_id))
        self._remove_unreferenced(files)

    def _drop_study_artifacts(self, s: Session, study_id: int) -> list[StoredFile]:
        """Delete the study's own artifact rows (its tables) in session ``s``; returns their files,
        for ``_remove_unreferenced`` once ``s`` has committed."""
        files = _artifact_files(s, Artifact.study_id == study_id)
        s.execute(delete(Artifact).where(Artifact.study_id == study_id))
        return files

    def _remove_unreferenced(self, files: Iterable[StoredFile]) -> int:
        """Unlink each of these files that no artifact row names (another study's, run's or model's
        artifact of the same content keeps it); returns how many were removed."""
        removed = 0
        for chunk in _chunks(sorted(set(files))):
            with self._read() as s:
                named = select(Artifact.path).where(Artifact.content_hash.in_([digest for digest, _, _ in chunk]))
                kept = set(s.scalars(named))
            for _, path, media_type in chunk:
                if path in kept:
                    continue
                root = self.table_dir if media_type == PARQUET_MEDIA_TYPE else self.arrays.root
                with contextlib.suppress(FileNotFoundError):
                    (root / path).unlink()
                    removed += 1
        return removed


def _runs_only_of(s: Session, study_id: int) -> list[int]:
    """The study's runs that no other study links. On PostgreSQL they are locked, and then looked at
    again: a study being created that links one of them (it locks the run first) either committed,
    and the run is shared, or waits and then links a new run. Runs that others share are never locked
    here: a worker completing one for another study locks the run, then the studies it belongs to."""
    mine = sorted(set(s.scalars(select(StudyRunLink.run_id).where(StudyRunLink.study_id == study_id))))
    candidates = _unshared(s, study_id, mine)
    for chunk in _chunks(candidates):
        list(s.scalars(locked(select(Run.id).where(Run.id.in_(chunk)), s)))
    return _unshared(s, study_id, candidates)


def _unshared(s: Session, study_id: int, run_ids: list[int]) -> list[int]:
    alone = []
    for chunk in _chunks(run_ids):
        others = StudyRunLink.run_id.in_(chunk), StudyRunLink.study_id != study_id
        shared = set(s.scalars(select(StudyRunLink.run_id).where(*others)))
        alone += [run_id for run_id in chunk if run_id not in shared]
    return alone


def _artifact_files(s: Session, condition) -> list[StoredFile]:
    rows = s.execute(select(Artifact.content_hash, Artifact.path, Artifact.media_type).where(condition))
    return [(digest, path, media) for digest, path, media in rows]


def _delete_in(s: Session, table, column, ids: list[int]) -> None:
    for chunk in _chunks(ids):
        s.execute(delete(table).where(column.in_(chunk)).execution_options(synchronize_session=False))


def _chunks(items: list, size: int = _CHUNK) -> Iterable[list]:
    for i in range(0, len(items), size):
        yield items[i : i + size]
