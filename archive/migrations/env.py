"""Alembic environment for the archive; run through ``archive.db.upgrade`` (or ``alembic`` with the
config of ``archive.db.alembic_config``). One migration run at a time: SQLite's ``BEGIN IMMEDIATE`` (the
connection comes from ``archive.db`` with its write option) and a transaction-scoped PostgreSQL advisory
lock make concurrent upgrades from several starting workers queue rather than race.
"""

from alembic import context
from sqlalchemy import text

from archive.db import make_engine
from archive.tables import Base

# Any fixed 64-bit number, the same in every process: the key of the PostgreSQL migration lock.
MIGRATION_LOCK_KEY = 0x51ED_7E00_A4C1_1FE0 & 0x7FFF_FFFF_FFFF_FFFF


def run_migrations(connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=Base.metadata,
        # SQLite can run DDL inside a transaction; saying so makes the whole upgrade one transaction.
        transactional_ddl=True,
        # SQLite alters tables by copy-and-move; batch mode writes revisions that work on both.
        render_as_batch=True,
        compare_type=True,
    )
    sqlite = connection.dialect.name == "sqlite"
    if sqlite:
        _sqlite_foreign_keys(connection, on=False)
    try:
        with context.begin_transaction():
            if connection.dialect.name == "postgresql":
                connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": MIGRATION_LOCK_KEY})
            context.run_migrations()
            if sqlite:
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                if broken:
                    raise RuntimeError(f"the migration broke foreign keys: {broken[:5]}")
    finally:
        if sqlite:
            _sqlite_foreign_keys(connection, on=True)


def _sqlite_foreign_keys(connection, *, on: bool) -> None:
    """Foreign keys off (or back on) for a SQLite migration. A revision that rebuilds a table (batch
    mode: copy, drop, rename) must not have the drop cascade to, or be refused by, the rows that
    reference it; the check before commit makes sure the rebuilt tables still hold together. The pragma
    is a no-op inside a transaction, so it goes to the driver's connection before SQLAlchemy begins one
    (and after it ends)."""
    if connection.in_transaction():
        if not on:
            raise RuntimeError("SQLite migrations need a connection outside a transaction (foreign keys off)")
        return
    connection.connection.dbapi_connection.execute(f"PRAGMA foreign_keys={'ON' if on else 'OFF'}")


def run_online() -> None:
    connection = context.config.attributes.get("connection")
    if connection is not None:
        run_migrations(connection)
        return
    engine = make_engine(context.config.get_main_option("sqlalchemy.url"))
    try:
        with engine.execution_options(archive_write=True).connect() as connection:
            run_migrations(connection)
    finally:
        engine.dispose()


if context.is_offline_mode():
    raise SystemExit("the archive's migrations run online only (archive.db.upgrade)")
run_online()
