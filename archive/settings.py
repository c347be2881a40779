"""Where the archive lives and how its queue is reached: every field an environment variable with a default.

``ArchiveSettings`` — the archive itself:

    SLEDYNE_DATA_DIR              ./sledyne-data
    SLEDYNE_DATABASE_URL          sqlite:///<data dir>/archive.sqlite3   (postgresql://… for a server)
    SLEDYNE_ARRAY_DIR             <data dir>/arrays
    SLEDYNE_TABLE_DIR             <data dir>/tables
    SLEDYNE_SQLITE_BUSY_TIMEOUT_S 60

``QueueSettings`` — the archive's plus the study queue's, shared by the workers and the API that
publishes to them (``archive.queue``):

    SLEDYNE_BROKER_URL            redis://127.0.0.1:6379/0
    SLEDYNE_QUEUE                 sledyne
    SLEDYNE_VISIBILITY_TIMEOUT_S  7200    unacked messages are redelivered after this long
    SLEDYNE_TASK_BUDGET_S         300     a study task hands over to a fresh message after this long
    SLEDYNE_HEARTBEAT_S           5       a running run's heartbeat interval
    SLEDYNE_STALE_AFTER_S         60      a run with no heartbeat for this long is reaped
    SLEDYNE_MAX_ATTEMPTS          3       … and failed for good after this many attempts
    SLEDYNE_RECOVERY_INTERVAL_S   15      how often a worker reaps and re-dispatches lost work
    SLEDYNE_STUDY_PARALLELISM     16      study tasks published per study (workers it can occupy)
    SLEDYNE_SOLVER_THREADS        1       ride kernel threads per worker process

The API, the workers and the viewer read the same variables, so pointing them at one data directory
(or one database URL and one shared array directory) and one broker is all it takes to share them.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class ArchiveSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SLEDYNE_", extra="ignore")

    data_dir: Path = Path("./sledyne-data")
    database_url: str | None = None
    array_dir: Path | None = None
    table_dir: Path | None = None
    # Several worker processes write one SQLite file; a writer waits this long for the lock before
    # giving up. Completing a run holds the lock for milliseconds, so a minute is generous.
    sqlite_busy_timeout_s: float = 60.0

    @model_validator(mode="after")
    def _derive_paths(self) -> ArchiveSettings:
        if self.database_url is None:
            self.database_url = f"sqlite:///{(self.data_dir / 'archive.sqlite3').as_posix()}"
        if self.array_dir is None:
            self.array_dir = self.data_dir / "arrays"
        if self.table_dir is None:
            self.table_dir = self.data_dir / "tables"
        return self


class QueueSettings(ArchiveSettings):
    """The archive's settings plus the queue's (shared by the workers and the API that publishes)."""

    broker_url: str = "redis://127.0.0.1:6379/0"
    queue: str = "sledyne"
    visibility_timeout_s: float = Field(7200.0, gt=0)
    task_budget_s: float = Field(300.0, gt=0)
    heartbeat_s: float = Field(5.0, gt=0)
    stale_after_s: float = Field(60.0, gt=0)
    max_attempts: int = Field(3, ge=1)
    recovery_interval_s: float = Field(15.0, gt=0)
    study_parallelism: int = Field(16, ge=1)
    # Threads of the ride kernel in each worker process: 1, since a worker runs one process per core.
    solver_threads: int | None = Field(1, ge=1)
