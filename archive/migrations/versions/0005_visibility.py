"""Visibility of models and studies: ``visibility`` columns and the ``model_readers`` table.

Revision ID: 0005
Revises: 0004
Create Date: 2027-02-02

Where reading needs a key (``SLEDYNE_READ_REQUIRES_KEY``), a key reads only what its owner may see
(``archive.visibility``): a ``private`` model or study is its owner's, a ``shared`` one every key's.

* ``models.visibility``, ``studies.visibility``: ``private`` or ``shared``, NOT NULL. Existing rows
  become ``shared`` (the server default): until now every key read everything, and an upgrade must not
  hide what users could read yesterday. New rows get what their upload or submission asked for.
* ``model_readers`` (model id, owner): an owner who uploads a model's content after its owner did holds
  that content, so may read the model and name it in studies, whatever its visibility. Its rows go
  with their model (ON DELETE CASCADE).

Plain ADD COLUMN with a constant default needs no table rebuild on SQLite, so ``sqlite_sequence``
(ids never reused, 0002) is untouched. Written out in full (no import of ``archive.tables``).
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

TABLES = ("models", "studies")


def upgrade() -> None:
    for table in TABLES:
        op.add_column(table, sa.Column("visibility", sa.String(length=16), server_default="shared", nullable=False))
    op.create_table(
        "model_readers",
        sa.Column("model_id", sa.Integer(), nullable=False),
        sa.Column("owner", sa.String(length=200), nullable=False),
        sa.ForeignKeyConstraint(
            ["model_id"], ["models.id"], name="fk_model_readers_model_id_models", ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("model_id", "owner", name="pk_model_readers"),
    )


def downgrade() -> None:
    op.drop_table("model_readers")
    for table in TABLES:
        # Plain DROP COLUMN (SQLite >= 3.35 and PostgreSQL): no rebuild, so AUTOINCREMENT and
        # sqlite_sequence stay as they are.
        op.execute(f"ALTER TABLE {table} DROP COLUMN visibility")
