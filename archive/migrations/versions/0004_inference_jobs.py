"""Calibrations and model updates as jobs: the ``inference_jobs`` table.

Revision ID: 0004
Revises: 0003
Create Date: 2027-02-01

A calibration (``sledyne calibrate``: ride inputs from observed peaks) or a model update (``sledyne
update``: card fields from measured modes) is one computation, not a study of many runs, so it is a
row of its own with its own lifecycle (``archive.inference``): queued → running (claimed, heartbeat)
→ succeeded | failed | canceled, reaped and queued again when its worker is lost.

* ``kind``: ``calibration`` or ``update``; ``content_hash`` the canonical JSON of the submitted
  document with its kind; ``identity_hash`` (unique) that and the owner — one job per owner and
  document, as for studies (``archive.identity.study_identity`` of the content hash).
* ``spec``: the submitted document as JSON text; ``progress`` (JSON): what the worker reports while
  it computes; ``result``: the report as JSON *text*, served verbatim, so the bytes a client gets are
  the same from SQLite and PostgreSQL (JSONB would reorder its keys); ``output``: the updated deck of
  an update (NASTRAN bulk data text); ``error`` (JSON): where and why it failed.

Written out in full (no import of ``archive.tables``): a revision is a frozen record of one schema.
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

HASH = sa.String(length=64)


def json_type():
    return sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql")


def utc():
    return sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "inference_jobs",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("content_hash", HASH, nullable=False),
        sa.Column("identity_hash", HASH, nullable=False),
        sa.Column("title", sa.String(length=200), nullable=True),
        sa.Column("spec", sa.Text(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("attempt", sa.Integer(), nullable=False),
        sa.Column("worker", sa.String(length=200), nullable=True),
        sa.Column("progress", json_type(), nullable=True),
        sa.Column("result", sa.Text(), nullable=True),
        sa.Column("output", sa.Text(), nullable=True),
        sa.Column("error", json_type(), nullable=True),
        sa.Column("owner", sa.String(length=200), nullable=True),
        sa.Column("created_at", utc(), nullable=False),
        sa.Column("started_at", utc(), nullable=True),
        sa.Column("heartbeat_at", utc(), nullable=True),
        sa.Column("finished_at", utc(), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_inference_jobs")),
        sa.UniqueConstraint("identity_hash", name=op.f("uq_inference_jobs_identity_hash")),
        sqlite_autoincrement=True,  # ids are never reused (as 0002 made every other table)
    )
    op.create_index(op.f("ix_inference_jobs_kind"), "inference_jobs", ["kind"], unique=False)
    op.create_index(op.f("ix_inference_jobs_content_hash"), "inference_jobs", ["content_hash"], unique=False)
    # The reaper's query: running jobs by heartbeat age.
    op.create_index("ix_inference_jobs_status_heartbeat_at", "inference_jobs", ["status", "heartbeat_at"], unique=False)


def downgrade() -> None:
    op.drop_table("inference_jobs")
