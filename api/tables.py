"""The API's own tables, beside the archive's in the same database: API keys and idempotency keys.

They are the API's business, not the archive's, so they have their own metadata and are created by
the API (``ensure``, idempotent, safe from several processes starting at once) rather than by the
archive's Alembic revisions; the archive's migrations neither know nor touch them.

    api_keys          an API key's SHA-256 (never the key), its display prefix, owner, scope, times
    idempotency_keys  (owner, Idempotency-Key) → the request's content hash and the study it made
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Engine, Integer, MetaData, String, UniqueConstraint, inspect
from sqlalchemy.exc import DatabaseError
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from archive.tables import HASH, UTCDateTime


class ApiBase(DeclarativeBase):
    metadata = MetaData(naming_convention={"uq": "uq_%(table_name)s_%(column_0_name)s", "pk": "pk_%(table_name)s"})


class ApiKey(ApiBase):
    __tablename__ = "api_keys"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    key_hash: Mapped[str] = mapped_column(HASH, unique=True)
    prefix: Mapped[str] = mapped_column(String(16), unique=True)
    owner: Mapped[str] = mapped_column(String(200))
    scope: Mapped[str] = mapped_column(String(16))  # "write" (read and write) or "read"
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    last_used_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class IdempotencyKey(ApiBase):
    __tablename__ = "idempotency_keys"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    owner: Mapped[str] = mapped_column(String(200))
    key: Mapped[str] = mapped_column(String(255))
    request_hash: Mapped[str] = mapped_column(HASH)
    study_id: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    # One remembered request per (owner, key): a repeated Idempotency-Key finds the first.
    __table_args__ = (UniqueConstraint("owner", "key", name="uq_idempotency_keys_owner_key"),)


def ensure(engine: Engine) -> None:
    """Create the tables that are missing. Two processes racing to create one make the loser's
    CREATE fail; it then finds the table there, which is all it wanted."""
    for _ in range(3):
        try:
            ApiBase.metadata.create_all(engine.execution_options(archive_write=True), checkfirst=True)
            return
        except DatabaseError:
            if set(ApiBase.metadata.tables) <= set(inspect(engine).get_table_names()):
                return
    ApiBase.metadata.create_all(engine, checkfirst=True)
