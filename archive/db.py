"""Database engines and migrations for the archive: SQLite by default, PostgreSQL when configured.

SQLite is shared by several worker processes, which shapes its connection setup:

* WAL journal: readers (the API, the viewer) never block the one writer, nor it them;
* ``busy_timeout``: a writer that finds the database locked waits instead of failing at once;
* ``synchronous=FULL``: a committed run survives a power cut as well as a crash — the array file it
  points to was fsynced too; the cost is one fsync per commit, small against a ride simulation;
* foreign keys on (SQLite leaves them off per connection);
* write transactions start with ``BEGIN IMMEDIATE``. A deferred transaction that reads and then writes
  upgrades its lock at the first write, and in WAL mode that upgrade fails at once with "database is
  locked" (no busy wait) if another process committed in between. Taking the write lock up front makes
  every writer queue on ``busy_timeout`` instead. Read-only sessions keep a plain ``BEGIN``.

``postgresql://`` URLs are routed to psycopg 3 (the driver installed with the archive). Migrations are
Alembic revisions in ``archive/migrations``; :func:`upgrade` runs them from code, serialized between
processes (SQLite's write lock, a PostgreSQL advisory lock), so every process may call it on start.
"""

from __future__ import annotations

import threading
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url

MIGRATIONS = Path(__file__).parent / "migrations"
WRITE = {"archive_write": True}  # execution option: this connection's transactions write
# Alembic runs a migration through module-level state (``alembic.context``), so two threads of one
# process migrating at once trip over each other (a worker's two recovery threads open their archives
# together: "'NoneType' object has no attribute 'run_migrations'", KeyError 'script'). Between
# processes the database's own lock serializes them; within one, this lock does.
_UPGRADING = threading.Lock()


def normalize_url(url: str) -> str:
    """``postgresql://`` and ``postgres://`` → ``postgresql+psycopg://``; anything else unchanged."""
    parsed = make_url(url)
    if parsed.drivername in ("postgresql", "postgres"):
        parsed = parsed.set(drivername="postgresql+psycopg")
    return parsed.render_as_string(hide_password=False)


def make_engine(url: str, *, sqlite_busy_timeout_s: float = 60.0) -> Engine:
    url = normalize_url(url)
    parsed = make_url(url)
    if parsed.get_backend_name() != "sqlite":
        return _server_engine(url)

    if parsed.database and parsed.database != ":memory:":
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(url, connect_args={"timeout": sqlite_busy_timeout_s})
    busy_ms = int(sqlite_busy_timeout_s * 1000)

    @event.listens_for(engine, "connect")
    def _configure(dbapi_connection, _record):
        # Let SQLAlchemy's "begin" event below issue BEGIN, not the sqlite3 module's implicit one.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={busy_ms}")
        cursor.execute("PRAGMA synchronous=FULL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _begin(connection):
        immediate = connection.get_execution_options().get("archive_write", False)
        connection.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")

    return engine


# A pooled connection idle longer than this is pinged before use (see _server_engine).
PING_IDLE_AFTER_S = 10.0


def _server_engine(url: str) -> Engine:
    """A database server's engine whose pooled connections are checked before use only when they
    have been idle: a worker idle for hours finds its connection dropped by the server (or a
    firewall) otherwise, and a server restart leaves every pooled connection dead. SQLAlchemy's
    ``pool_pre_ping`` pings at every checkout — a round trip of 13 in a submission's 60 and 3 of a
    status poll's 14 on PostgreSQL — though a connection back in the pool milliseconds ago is as good
    as it was; here one that was used within ``PING_IDLE_AFTER_S`` is trusted. (A connection broken
    within that window fails its statement, and SQLAlchemy then discards the whole pool, as it would
    have done after a failed ping.)"""
    import time

    from sqlalchemy import exc

    engine = create_engine(url)

    @event.listens_for(engine, "checkin")
    def _returned(_dbapi_connection, record):
        record.info["idle_since"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _check(dbapi_connection, record, _proxy):
        idle_since = record.info.get("idle_since")
        if idle_since is None or time.monotonic() - idle_since < PING_IDLE_AFTER_S:
            return  # new, or in use a moment ago
        try:
            with dbapi_connection.cursor() as cursor:
                cursor.execute("SELECT 1")
            dbapi_connection.rollback()
        except Exception as error:  # the driver's OperationalError or whatever a dead socket raises
            raise exc.DisconnectionError(str(error)) from error  # the pool retries on a new connection

    return engine


def alembic_config(url: str) -> Config:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.set_main_option("sqlalchemy.url", normalize_url(url).replace("%", "%%"))
    return config


def upgrade(url_or_engine: str | Engine, revision: str = "head") -> None:
    """Bring the database schema to ``revision`` (idempotent; safe from several processes at once)."""
    engine = url_or_engine if isinstance(url_or_engine, Engine) else make_engine(url_or_engine)
    config = alembic_config(engine.url.render_as_string(hide_password=False))
    with _UPGRADING, engine.execution_options(**WRITE).connect() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, revision)
    if engine is not url_or_engine:
        engine.dispose()


def head_revision() -> str:
    return ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()
