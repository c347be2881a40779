"""Ids are never reused: SQLite tables get AUTOINCREMENT keys.

Revision ID: 0002
Revises: 0001
Create Date: 2027-01-10

Without AUTOINCREMENT SQLite gives a new row the largest rowid + 1, so deleting the newest model and
uploading another hands the deleted model's id to a different sled, and a stored ``/models/6`` then
silently means something else. With it, ``sqlite_sequence`` remembers the largest id ever given.

SQLite cannot add AUTOINCREMENT to a table in place: each table is rebuilt (batch mode: create a copy,
copy the rows with their ids, drop the old, rename), which seeds ``sqlite_sequence`` with the largest id
now present. An id deleted *before* this migration, above every remaining one, may still be given once
more; none is after. The rebuild drops and renames referenced tables, so ``archive/migrations/env.py``
runs SQLite migrations with foreign keys off (dropping ``studies`` would otherwise cascade to its cases)
and checks them (``PRAGMA foreign_key_check``) before committing.

PostgreSQL needs nothing: its ``SERIAL`` keys draw from sequences, which never hand out a number twice.
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Parents before children, so that each rebuilt table's foreign keys name tables already rebuilt.
TABLES = ("models", "runs", "studies", "artifacts", "cases", "study_runs")


def _rebuild(autoincrement: bool) -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    for table in TABLES:
        with op.batch_alter_table(table, recreate="always", table_kwargs={"sqlite_autoincrement": autoincrement}):
            pass


def upgrade() -> None:
    _rebuild(True)


def downgrade() -> None:
    _rebuild(False)
