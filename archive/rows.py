"""Row mappers: a database row (ORM object or Core row) as the frozen record handed to callers.

A record's fields are named as the table's columns, so one mapper reads them by name; only the
values the database stores in another shape (statuses as text, the 128-bit entropy as a decimal
string, lists for tuples) are converted.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from archive.records import ArtifactRecord, CaseRecord, ModelRecord, RunRecord, RunStatus, StudyRecord, StudyStatus


def _record(cls, row, **converted: Any):
    """``cls`` from the row's columns of the same names, with ``converted`` values in place of some."""
    return cls(**{f.name: converted[f.name] if f.name in converted else getattr(row, f.name) for f in fields(cls)})


def model_record(r) -> ModelRecord:
    return _record(ModelRecord, r)


def study_record(r) -> StudyRecord:
    return _record(StudyRecord, r, status=StudyStatus(r.status))


def case_record(r) -> CaseRecord:
    return _record(CaseRecord, r)


def run_record(r) -> RunRecord:
    return _record(
        RunRecord,
        r,
        status=RunStatus(r.status),
        seed_entropy=None if r.seed_entropy is None else int(r.seed_entropy),
        spawn_key=tuple(r.spawn_key or ()),
        inputs=dict(r.inputs or {}),
    )


def artifact_record(r) -> ArtifactRecord:
    return _record(ArtifactRecord, r)
