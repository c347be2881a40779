"""The result archive shared by the CLI study runner, the Celery workers, the HTTP API and the viewer.

Metadata (models, studies, cases, runs, artifacts) lives in a SQL database through SQLAlchemy: SQLite in
the data directory by default, PostgreSQL when ``SLEDYNE_DATABASE_URL`` names one. Arrays live in
immutable, content-addressed HDF5 files; study summary tables in Parquet. The MLflow split: the database
says what exists, the files hold the numbers, and a file is always written (atomically) before the row
that points at it, so a crash never leaves a row without its data.

* :mod:`archive.settings` — where the archive lives and how its queue is reached (environment variables);
* :mod:`archive.identity` — canonical documents and their content hashes (run identity, cache keys);
* :mod:`archive.arrays` / :mod:`archive.files` — the content-addressed HDF5 array store, atomic files;
* :mod:`archive.tables` / :mod:`archive.db` — the ORM tables, engines, Alembic migrations;
* :mod:`archive.records` / :mod:`archive.rows` — the immutable records handed to callers, from rows;
* :mod:`archive.store` — :class:`Archive`, the API everyone else uses, with its parts
  :mod:`archive.lifecycle` (the run state machine), :mod:`archive.artifacts`, :mod:`archive.pagination`,
  :mod:`archive.progress` (a status poll) and :mod:`archive.errors`;
* :mod:`archive.summary_table` — a study's runs as an Arrow table / Parquet file;
* the service's shared vocabulary: :mod:`archive.references` (``archive:<hash>``), :mod:`archive.inputs`
  (run inputs decoded), :mod:`archive.materialize` (archived models as files), :mod:`archive.submission`
  and :mod:`archive.reduce` (a study in and its tables out), :mod:`archive.execute` (the task body),
  :mod:`archive.replay` (one realization ridden again), :mod:`archive.queue` (task names, Celery config).

Imports: the solver and this package (never api, worker, web, cli, celery). The names below are
loaded on first use, so importing one small module of the archive does not load the database layer.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "archive.records": "ArtifactRecord CaseRecord ModelRecord Page RunKey RunRecord RunStatus StudyRecord StudyRun"
    " StudyStatus",
    "archive.settings": "ArchiveSettings",
    "archive.store": "Archive ArchiveError NotFoundError ReapResult RunConflictError",
}
_HOME_OF = {name: module for module, names in _HOMES.items() for name in names.split()}
__all__ = sorted(_HOME_OF)


def __getattr__(name: str):
    if name not in _HOME_OF:
        raise AttributeError(f"module 'archive' has no attribute {name!r}")
    return getattr(importlib.import_module(_HOME_OF[name]), name)
