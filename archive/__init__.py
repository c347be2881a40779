"""The result archive shared by the CLI study runner, the Celery workers, the HTTP API and the viewer.

Metadata (models, studies, cases, runs, artifacts) lives in a SQL database through SQLAlchemy: SQLite in
the data directory by default, PostgreSQL when ``SLEDYNE_DATABASE_URL`` names one. Arrays live in
immutable, content-addressed HDF5 files; study summary tables in Parquet. The database says what
exists, the files hold the numbers, and a file is always written (atomically) before the row that
points at it, so a crash never leaves a row without its data (docs/design.md §10).

* :mod:`archive.store` — :class:`Archive`, the API everyone else uses (run life cycle, artifacts);
* :mod:`archive.settings` / :mod:`archive.db` / :mod:`archive.tables` — where it lives, engines, ORM, migrations;
* :mod:`archive.identity` / :mod:`archive.arrays` — content hashes, the content-addressed HDF5 store;
* :mod:`archive.references` / :mod:`archive.inputs` / :mod:`archive.materialize` — ``archive:<hash>``
  names, a run's decoded inputs, archived models as local files;
* :mod:`archive.submission` / :mod:`archive.execute` / :mod:`archive.reduce` / :mod:`archive.replay` —
  a study planned into runs, a run executed (the one task body), a study reduced to tables, one
  realization ridden again;
* :mod:`archive.queue` — the queue's task names and Celery configuration, shared by workers and API.

May import: solver and itself, with its storage libraries (SQLAlchemy, Alembic, h5py, pyarrow,
pydantic-settings); never worker, api, web or cli, nor a web framework or Celery itself
(tests/test_architecture.py).
"""

from archive.records import (
    ArtifactRecord,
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
from archive.settings import ArchiveSettings
from archive.store import Archive, ArchiveError, NotFoundError, ReapResult, RunConflictError

__all__ = [
    "Archive",
    "ArchiveError",
    "ArchiveSettings",
    "ArtifactRecord",
    "CaseRecord",
    "ModelRecord",
    "NotFoundError",
    "Page",
    "ReapResult",
    "RunConflictError",
    "RunKey",
    "RunRecord",
    "RunStatus",
    "StudyRecord",
    "StudyRun",
    "StudyStatus",
]
