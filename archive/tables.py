"""The archive's tables (SQLAlchemy 2 ORM). The Alembic revisions in ``archive/migrations`` create them;
a test holds the two together (autogenerate finds no difference).

    models      a sled model document, verbatim, once per content hash
    studies     a study (sweep / ensemble) spec, verbatim, once per owner and content hash; its totals
                and status
    cases       the cases a study expands to: index, parameters, content hash
    runs        one computation, once per content hash of its inputs and seed (its identity); its
                lifecycle (queued → running → succeeded | failed | canceled), attempts, worker,
                heartbeat, times, error, summary, provenance
    study_runs  which run computes which (case, realization) of which study — a table of its own because
                runs are shared: a study that asks for a computation already made reuses its run
    artifacts   files (content hash, kind, path, size, media type) and what they belong to
    model_readers  owners other than a model's who uploaded its content too (``archive.visibility``)
    inference_jobs  a calibration or a model update (one computation each, ``archive.inference``):
                its submitted document, lifecycle, progress, the report (JSON text) and the updated deck

Times are stored in UTC (``UTCDateTime``). JSON columns hold plain JSON (no NaN: see ``identity.json_safe``).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    PrimaryKeyConstraint,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.dialects import postgresql
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column
from sqlalchemy.types import TypeDecorator

# Named constraints, so that migrations can refer to them identically on SQLite and PostgreSQL.
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

HASH = String(64)  # SHA-256, hex
# Ids are never reused: a stored ``/models/6`` must never come to mean another sled after model 6 is
# deleted. SQLite reuses the largest rowid after a delete unless the key is AUTOINCREMENT (its
# ``sqlite_sequence`` remembers the largest id ever given); PostgreSQL's sequences never go back anyway.
NEVER_REUSE_IDS = {"sqlite_autoincrement": True}
# Who may read a model or a study where reading needs a key (``archive.visibility``, migration 0005):
# ``private`` its owner only, ``shared`` every key. Rows made before 0005 were readable by every key.
VISIBILITY = String(16)
# JSONB on PostgreSQL (indexable, compact), JSON text elsewhere.
JSONType = JSON().with_variant(postgresql.JSONB(), "postgresql")


class UTCDateTime(TypeDecorator):
    """Aware UTC datetimes in and out; stored as timestamptz on PostgreSQL, naive UTC on SQLite."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("archive times must be timezone-aware")
        value = value.astimezone(UTC)
        return value if dialect.name == "postgresql" else value.replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)


class Model(Base):
    __tablename__ = "models"
    __table_args__ = NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    content_hash: Mapped[str] = mapped_column(HASH, unique=True)
    format: Mapped[str] = mapped_column(String(16))
    title: Mapped[str | None] = mapped_column(String(200))
    units: Mapped[str | None] = mapped_column(String(32))
    document: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    owner: Mapped[str | None] = mapped_column(String(200))
    visibility: Mapped[str] = mapped_column(VISIBILITY, server_default="shared")


class ModelReader(Base):
    """An owner who uploaded a model's content after its owner did: holding the content, they may
    read the model (and name it in their studies) whatever its visibility."""

    __tablename__ = "model_readers"
    __table_args__ = (PrimaryKeyConstraint("model_id", "owner", name="pk_model_readers"),)

    model_id: Mapped[int] = mapped_column(ForeignKey("models.id", ondelete="CASCADE"))
    owner: Mapped[str] = mapped_column(String(200))


class Study(Base):
    __tablename__ = "studies"
    __table_args__ = NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    # The spec's content: several owners may each hold a study of one spec (they share its runs).
    content_hash: Mapped[str] = mapped_column(HASH, index=True)
    # The study's identity: owner and spec (``identity.study_identity``); one study per owner and spec.
    identity_hash: Mapped[str] = mapped_column(HASH, unique=True)
    title: Mapped[str | None] = mapped_column(String(200))
    spec: Mapped[str] = mapped_column(Text)
    spec_format: Mapped[str] = mapped_column(String(16))
    status: Mapped[str] = mapped_column(String(16), index=True)
    n_cases: Mapped[int] = mapped_column(Integer)
    n_runs: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    error: Mapped[Any | None] = mapped_column(JSONType)
    owner: Mapped[str | None] = mapped_column(String(200))
    visibility: Mapped[str] = mapped_column(VISIBILITY, server_default="shared")


class Case(Base):
    __tablename__ = "cases"
    __table_args__ = (UniqueConstraint("study_id", "index", name="uq_cases_study_id_index"), NEVER_REUSE_IDS)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    index: Mapped[int] = mapped_column(Integer)
    parameters: Mapped[Any] = mapped_column(JSONType)
    content_hash: Mapped[str] = mapped_column(HASH, index=True)


class Run(Base):
    __tablename__ = "runs"
    __table_args__ = (Index("ix_runs_status_heartbeat_at", "status", "heartbeat_at"), NEVER_REUSE_IDS)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    content_hash: Mapped[str] = mapped_column(HASH, unique=True)  # the run's identity
    status: Mapped[str] = mapped_column(String(16))
    attempt: Mapped[int] = mapped_column(Integer, default=0)
    worker: Mapped[str | None] = mapped_column(String(200))
    seed_entropy: Mapped[str | None] = mapped_column(String(64))  # decimal: 128-bit entropy overflows BIGINT
    spawn_key: Mapped[Any] = mapped_column(JSONType)
    inputs: Mapped[Any] = mapped_column(JSONType)  # {name: document text verbatim}
    summary: Mapped[Any | None] = mapped_column(JSONType)
    provenance: Mapped[Any | None] = mapped_column(JSONType)
    error: Mapped[Any | None] = mapped_column(JSONType)
    arrays_hash: Mapped[str | None] = mapped_column(HASH)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class StudyRunLink(Base):
    __tablename__ = "study_runs"
    __table_args__ = (
        UniqueConstraint("case_id", "realization", name="uq_study_runs_case_id_realization"),
        NEVER_REUSE_IDS,
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    case_id: Mapped[int] = mapped_column(ForeignKey("cases.id", ondelete="CASCADE"))
    realization: Mapped[int] = mapped_column(Integer)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), index=True)


class Artifact(Base):
    __tablename__ = "artifacts"
    __table_args__ = NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    content_hash: Mapped[str] = mapped_column(HASH, index=True)
    kind: Mapped[str] = mapped_column(String(32))
    path: Mapped[str] = mapped_column(String(300))
    size: Mapped[int] = mapped_column(BigInteger)
    media_type: Mapped[str] = mapped_column(String(100))
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id"), index=True)
    model_id: Mapped[int | None] = mapped_column(ForeignKey("models.id"), index=True)
    study_id: Mapped[int | None] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)


class InferenceJob(Base):
    """A calibration or model update (migration 0004; ``archive.inference``)."""

    __tablename__ = "inference_jobs"
    __table_args__ = (Index("ix_inference_jobs_status_heartbeat_at", "status", "heartbeat_at"), NEVER_REUSE_IDS)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    kind: Mapped[str] = mapped_column(String(16), index=True)  # calibration | update
    content_hash: Mapped[str] = mapped_column(HASH, index=True)  # the document with its kind
    identity_hash: Mapped[str] = mapped_column(HASH, unique=True)  # that and the owner
    title: Mapped[str | None] = mapped_column(String(200))
    spec: Mapped[str] = mapped_column(Text)  # the submitted document, JSON
    status: Mapped[str] = mapped_column(String(16))
    attempt: Mapped[int] = mapped_column(Integer, default=0)
    worker: Mapped[str | None] = mapped_column(String(200))
    progress: Mapped[Any | None] = mapped_column(JSONType)
    result: Mapped[str | None] = mapped_column(Text)  # the report, JSON text served verbatim
    output: Mapped[str | None] = mapped_column(Text)  # an update's deck
    error: Mapped[Any | None] = mapped_column(JSONType)
    owner: Mapped[str | None] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
