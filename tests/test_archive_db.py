"""Schema and connections: migrations on an empty database, revision = ORM, SQLite settings, settings."""

from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from archive_backends import start_worker
from sqlalchemy import inspect, text

from archive import Archive, ArchiveSettings, db
from archive.tables import Base

TABLES = {
    "models",
    "studies",
    "cases",
    "runs",
    "study_runs",
    "artifacts",
    "inference_jobs",
    "model_readers",
    "alembic_version",
}


def test_upgrade_creates_the_schema_on_an_empty_database(settings):
    engine = db.make_engine(settings.database_url)
    try:
        assert db.current_revision(engine) is None
        db.upgrade(settings.database_url)
        assert set(inspect(engine).get_table_names()) == TABLES
        assert db.current_revision(engine) == db.head_revision() == "0005"
        db.upgrade(engine)  # at head already: nothing to do, no error
        assert db.current_revision(engine) == "0005"
    finally:
        engine.dispose()


def test_the_migrations_build_exactly_the_orm_tables(settings):
    """Alembic's autogenerate finds nothing to change between the migrated database and archive.tables:
    the hand-written revision and the ORM describe one schema (types, nullability, indexes, constraints)."""
    engine = db.make_engine(settings.database_url)
    try:
        db.upgrade(engine)
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()


def test_concurrent_first_starts_migrate_once(settings):
    """Three processes open an empty archive at the same moment (workers starting together): all of
    them come up at the head revision; the migration lock makes the others wait, not fail."""
    procs = [start_worker(settings, "open") for _ in range(3)]
    outputs = [p.communicate(timeout=120) for p in procs]
    for p, (out, err) in zip(procs, outputs, strict=True):
        assert p.returncode == 0, err
        assert out.strip() == "0005"


def test_sqlite_connections_are_set_up_for_several_writers(tmp_path):
    engine = db.make_engine(f"sqlite:///{tmp_path}/a.sqlite3", sqlite_busy_timeout_s=12.5)
    try:
        with engine.connect() as c:
            assert c.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
            assert c.exec_driver_sql("PRAGMA busy_timeout").scalar() == 12500
            assert c.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
            assert c.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    finally:
        engine.dispose()


def test_write_transactions_take_the_sqlite_write_lock_up_front(tmp_path):
    """A write session holds the database's write lock from BEGIN: a second writer cannot start (it
    waits for busy_timeout, here 0.2 s, then gives up), while a reader still reads (WAL)."""
    from sqlalchemy.exc import OperationalError

    url = f"sqlite:///{tmp_path}/a.sqlite3"
    first = db.make_engine(url)
    second = db.make_engine(url, sqlite_busy_timeout_s=0.2)
    try:
        with first.connect() as c:
            c.exec_driver_sql("CREATE TABLE t (x INTEGER)")
            c.commit()
        with first.execution_options(**db.WRITE).connect() as writer:
            writer.begin()
            with (
                pytest.raises(OperationalError, match="locked"),
                second.execution_options(**db.WRITE).connect() as other,
            ):
                other.begin()
            with second.connect() as reader:
                assert reader.execute(text("SELECT count(*) FROM t")).scalar() == 0
    finally:
        first.dispose()
        second.dispose()


def test_settings_defaults_and_environment(monkeypatch, tmp_path):
    for name in ("SLEDYNE_DATA_DIR", "SLEDYNE_DATABASE_URL", "SLEDYNE_ARRAY_DIR", "SLEDYNE_TABLE_DIR"):
        monkeypatch.delenv(name, raising=False)
    default = ArchiveSettings()
    assert default.data_dir == Path("sledyne-data")
    assert default.database_url == "sqlite:///sledyne-data/archive.sqlite3"
    assert (default.array_dir, default.table_dir) == (Path("sledyne-data/arrays"), Path("sledyne-data/tables"))
    monkeypatch.setenv("SLEDYNE_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("SLEDYNE_ARRAY_DIR", str(tmp_path / "shared-arrays"))
    s = ArchiveSettings()
    assert s.database_url == f"sqlite:///{tmp_path}/archive.sqlite3"
    assert s.array_dir == tmp_path / "shared-arrays"
    assert s.table_dir == tmp_path / "tables"
    with Archive.open(ArchiveSettings(data_dir=tmp_path / "fresh", array_dir=None)) as archive:
        assert (tmp_path / "fresh" / "archive.sqlite3").is_file()
        assert archive.arrays.root == tmp_path / "fresh" / "arrays"
        assert archive.arrays.root.is_dir()
    monkeypatch.setenv("SLEDYNE_DATABASE_URL", "postgresql://u@db.example/sledyne")
    assert ArchiveSettings().database_url == "postgresql://u@db.example/sledyne"


def test_postgres_urls_use_psycopg_3():
    assert db.normalize_url("postgresql://u:p@h:5432/d") == "postgresql+psycopg://u:p@h:5432/d"
    assert db.normalize_url("postgres://h/d") == "postgresql+psycopg://h/d"
    assert db.normalize_url("postgresql+psycopg://h/d") == "postgresql+psycopg://h/d"
    assert db.normalize_url("sqlite:///x.sqlite3") == "sqlite:///x.sqlite3"
