"""Who may read a model or a study where reading needs a key: its visibility.

A model or study is ``private`` (its owner's) or ``shared`` (every key's); one made without an owner
(the CLI, the local viewer) is everyone's. A model may also be read by an owner who uploaded its
content after its owner did (``model_readers``): holding the content, they learn nothing from it.
A run, shared by content between studies, is readable where one of the studies that link it is.

A reader here is an owner name, or None for a reader that sees everything — the API passes None
unless ``SLEDYNE_READ_REQUIRES_KEY`` is set (reading open to anonymous callers hides nothing from
keys either), so this module only answers "may this owner see it", never whether to ask.
"""

from __future__ import annotations

from sqlalchemy import ColumnElement, exists, insert, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from archive.errors import NotFoundError
from archive.records import ModelRecord, StudyRecord
from archive.tables import Model, ModelReader, Study, StudyRunLink

PRIVATE, SHARED = "private", "shared"
VISIBILITIES = (PRIVATE, SHARED)


def check(visibility: str) -> str:
    if visibility not in VISIBILITIES:
        raise ValueError(f"visibility is {' or '.join(VISIBILITIES)}, not {visibility!r}")
    return visibility


def study_clause(reader: str) -> ColumnElement[bool]:
    """The studies ``reader`` may see, as a WHERE clause."""
    return or_(Study.visibility == SHARED, Study.owner.is_(None), Study.owner == reader)


def model_clause(reader: str) -> ColumnElement[bool]:
    """The models ``reader`` may see, as a WHERE clause."""
    uploaded = exists().where(ModelReader.model_id == Model.id, ModelReader.owner == reader)
    return or_(Model.visibility == SHARED, Model.owner.is_(None), Model.owner == reader, uploaded)


def sees_study(study: StudyRecord, reader: str | None) -> bool:
    return reader is None or study.visibility == SHARED or study.owner in (None, reader)


def sees_model(archive, model: ModelRecord, reader: str | None) -> bool:
    if reader is None or model.visibility == SHARED or model.owner in (None, reader):
        return True
    with Session(archive.engine) as s:
        found = select(ModelReader.model_id).where(ModelReader.model_id == model.id, ModelReader.owner == reader)
        return s.scalar(found) is not None


def sees_run(archive, run_id: int, reader: str | None) -> bool:
    """Whether one of the studies that link the run is visible to ``reader``."""
    if reader is None:
        return True
    query = select(StudyRunLink.id).join(Study, Study.id == StudyRunLink.study_id)
    with Session(archive.engine) as s:
        return s.scalar(query.where(StudyRunLink.run_id == run_id, study_clause(reader)).limit(1)) is not None


def add_model_reader(archive, model_id: int, owner: str) -> None:
    """Record that ``owner`` uploaded the model's content too (idempotent)."""
    try:
        with Session(archive.engine.execution_options(archive_write=True)) as s, s.begin():
            s.execute(insert(ModelReader).values(model_id=model_id, owner=owner))
    except IntegrityError:
        pass  # recorded already (or by a concurrent upload of the same content)


def set_study_visibility(archive, study_id: int, visibility: str) -> None:
    _set(archive, Study, study_id, check(visibility))


def set_model_visibility(archive, model_id: int, visibility: str) -> None:
    _set(archive, Model, model_id, check(visibility))


def _set(archive, table, row_id: int, visibility: str) -> None:
    with Session(archive.engine.execution_options(archive_write=True)) as s, s.begin():
        if not s.execute(update(table).where(table.id == row_id).values(visibility=visibility)).rowcount:
            raise NotFoundError(f"no {table.__tablename__[:-1]} {row_id}")
