"""A study's progress as a status poll reads it, and where runs sit in a study.

A poll is the service's most frequent request, so its whole database cost is three small Core
queries on one connection in one read transaction — the study's status and its runs' counts are of
the same moment — with the statements built once, with bound parameters (building them per call
cost about as much as running them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import Engine, bindparam, func, select
from sqlalchemy.orm import Session

from archive.errors import NotFoundError
from archive.records import RunStatus, StudyRecord
from archive.rows import study_record
from archive.tables import Artifact, Case, Run, Study, StudyRunLink


@dataclass(frozen=True)
class StudyState:
    """What a status poll reads: the study, its runs by status (every status, zeros included), the
    realizations ridden so far (the succeeded chunks' sizes) and which of the asked artifact kinds
    it has."""

    study: StudyRecord
    counts: dict[str, int]
    done: int
    kinds: set[str]


_STUDY_ID = bindparam("study_id")
_RUN_COUNTS = (
    select(Run.status, func.count(), func.sum(Run.summary["realizations"].as_integer()))
    .join(StudyRunLink, StudyRunLink.run_id == Run.id)
    .where(StudyRunLink.study_id == _STUDY_ID)
    .group_by(Run.status)
)
_STUDY_ROW = select(Study.__table__).where(Study.__table__.c.id == _STUDY_ID)
_KINDS_PRESENT = (
    select(Artifact.kind)
    .where(Artifact.study_id == _STUDY_ID, Artifact.kind.in_(bindparam("kinds", expanding=True)))
    .distinct()
)


def study_state(engine: Engine, study_id: int, kinds: Sequence[str], study: StudyRecord | None = None) -> StudyState:
    """The study's state in one read; ``study``, when the caller already holds it, is not read again."""
    with engine.connect() as c:  # Core, not the ORM: a poll has no use for identity maps
        if study is None:
            row = c.execute(_STUDY_ROW, {"study_id": study_id}).one_or_none()
            if row is None:
                raise NotFoundError(f"no study {study_id}")
            study = study_record(row)
        counts = dict.fromkeys((st.value for st in RunStatus), 0)
        done = 0
        for status, n, ridden in c.execute(_RUN_COUNTS, {"study_id": study_id}):
            counts[status] = n
            if status == RunStatus.SUCCEEDED.value:
                done = int(ridden or 0)
        present = set(c.scalars(_KINDS_PRESENT, {"study_id": study_id, "kinds": list(kinds)}))
        return StudyState(study, counts, done, present)


def run_positions(s: Session, study_id: int, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """run id → (case index, first realization) in this study (a run may serve several studies)."""
    if not run_ids:
        return {}
    stmt = (
        select(StudyRunLink.run_id, Case.index, StudyRunLink.realization)
        .join(Case, Case.id == StudyRunLink.case_id)
        .where(StudyRunLink.study_id == study_id, StudyRunLink.run_id.in_(list(run_ids)))
    )
    return {run_id: (case, realization) for run_id, case, realization in s.execute(stmt)}
