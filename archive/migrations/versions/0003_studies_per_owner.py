"""One study per owner and spec: studies get an identity (owner + spec hash); the spec hash is no longer unique.

Revision ID: 0003
Revises: 0002
Create Date: 2027-01-24

Until now a study was its spec's content (``studies.content_hash`` unique), whoever submitted it: Bob
submitting Alice's spec got Alice's study, which he could not cancel. Now ``identity_hash`` (SHA-256
of the canonical JSON ``{"owner": …, "spec": <content hash>}``, ``archive.identity.study_identity``)
is unique, and ``content_hash`` is an ordinary index (several owners' studies of one spec share runs).
Existing rows get their identity from their owner and hash; no two of them can collide, since their
hashes were unique.

On SQLite the table is rebuilt (batch mode) with AUTOINCREMENT kept (``sqlite_autoincrement``, as in
0002), and ``sqlite_sequence`` is put back to at least what it was: a rebuild seeds it with the
largest id present, which would hand out again the id of a newest study deleted before.
"""

import hashlib
import json
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

HASH = sa.String(length=64)
NEVER_REUSE_IDS = {"sqlite_autoincrement": True}
STUDIES = sa.table(
    "studies", sa.column("id"), sa.column("content_hash"), sa.column("owner"), sa.column("identity_hash")
)


def _identity(spec_hash: str, owner: str | None) -> str:
    """A frozen copy of ``archive.identity.study_identity`` (a revision must not change with the code)."""
    document = json.dumps(
        {"owner": owner, "spec": spec_hash}, sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(document.encode()).hexdigest()


def _sqlite_sequence() -> int | None:
    bind = op.get_bind()
    if bind.dialect.name != "sqlite":
        return None
    return bind.exec_driver_sql("SELECT seq FROM sqlite_sequence WHERE name = 'studies'").scalar()


def _restore_sqlite_sequence(seq: int | None) -> None:
    if seq is not None:
        op.get_bind().exec_driver_sql(f"UPDATE sqlite_sequence SET seq = max(seq, {int(seq)}) WHERE name = 'studies'")


def upgrade() -> None:
    seq = _sqlite_sequence()
    with op.batch_alter_table("studies") as batch:
        batch.add_column(sa.Column("identity_hash", HASH, nullable=True))
    bind = op.get_bind()
    for study_id, spec_hash, owner in bind.execute(sa.select(STUDIES.c.id, STUDIES.c.content_hash, STUDIES.c.owner)):
        bind.execute(STUDIES.update().where(STUDIES.c.id == study_id).values(identity_hash=_identity(spec_hash, owner)))
    with op.batch_alter_table("studies", table_kwargs=NEVER_REUSE_IDS) as batch:
        batch.alter_column("identity_hash", existing_type=HASH, nullable=False)
        batch.drop_constraint("uq_studies_content_hash", type_="unique")
        batch.create_unique_constraint("uq_studies_identity_hash", ["identity_hash"])
        batch.create_index("ix_studies_content_hash", ["content_hash"], unique=False)
    _restore_sqlite_sequence(seq)


def downgrade() -> None:
    bind = op.get_bind()
    shared = bind.execute(
        sa.select(STUDIES.c.content_hash).group_by(STUDIES.c.content_hash).having(sa.func.count() > 1).limit(1)
    ).scalar()
    if shared is not None:
        raise RuntimeError(f"several owners hold studies of spec {shared}: delete all but one before downgrading")
    seq = _sqlite_sequence()
    with op.batch_alter_table("studies", table_kwargs=NEVER_REUSE_IDS) as batch:
        batch.drop_index("ix_studies_content_hash")
        batch.drop_constraint("uq_studies_identity_hash", type_="unique")
        batch.create_unique_constraint("uq_studies_content_hash", ["content_hash"])
        batch.drop_column("identity_hash")
    _restore_sqlite_sequence(seq)
