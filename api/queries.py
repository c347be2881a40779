"""Questions the API asks of the archive's tables that ``Archive`` has no method for (yet): rides
done, whether the reduce step has run, where a run sits in a study, deleting a model. Kept in this
one module so that they can move into ``archive.store`` without touching the routes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import String, bindparam, cast, delete, exists, func, select
from sqlalchemy.orm import Session

from api.problems import Problem, conflict
from archive.records import ModelRecord, RunStatus, StudyRecord
from archive.references import MODEL_REF
from archive.store import Archive, NotFoundError, study_record
from archive.tables import Artifact, Case, Model, Run, Study, StudyRunLink


@dataclass(frozen=True)
class JobState:
    """What a status poll reads: the study, its runs by status (every status, zeros included), the
    realizations ridden so far (the succeeded chunks' sizes) and which of the asked artifact kinds
    it has."""

    study: StudyRecord
    counts: dict[str, int]
    done: int
    kinds: set[str]


# A status poll's statements, built once (with bound parameters): building them per call cost
# about as much as running them.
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


def job_state(archive: Archive, study_id: int, kinds: Sequence[str], study: StudyRecord | None = None) -> JobState:
    """The job's state: a status poll's whole database cost, three small queries on one connection in
    one read transaction, so the study's status and its runs' counts are of the same moment.
    ``study``, when the caller already holds it, is not read again."""
    with archive.engine.connect() as c:  # Core, not the ORM: a poll has no use for identity maps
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
        return JobState(study, counts, done, present)


def run_positions(archive: Archive, study_id: int, run_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """run id → (case index, first realization) in this study (a run may serve several studies)."""
    if not run_ids:
        return {}
    stmt = (
        select(StudyRunLink.run_id, Case.index, StudyRunLink.realization)
        .join(Case, Case.id == StudyRunLink.case_id)
        .where(StudyRunLink.study_id == study_id, StudyRunLink.run_id.in_(list(run_ids)))
    )
    with Session(archive.engine) as s:
        return {run_id: (case, realization) for run_id, case, realization in s.execute(stmt)}


def delete_model(archive: Archive, record: ModelRecord, owner: str) -> None:
    """Delete a model: only its owner may, and only while no study's runs name it (their re-rides,
    histories and load cases need it). Its cached modes go with it; their files stay (content-addressed,
    possibly shared)."""
    if record.owner != owner:
        raise Problem(403, "Forbidden", "only the model's owner may delete it", kind="forbidden")
    ref = f"%{MODEL_REF}{record.content_hash}%"
    with Session(archive.engine.execution_options(archive_write=True)) as s, s.begin():
        if s.scalar(select(exists().where(cast(Run.inputs, String).like(ref)))):
            raise conflict("Model in use", "runs of a study name this model; it is kept for their results")
        s.execute(delete(Artifact).where(Artifact.model_id == record.id))
        s.execute(delete(Model).where(Model.id == record.id))
