"""API keys: created with ``sledyne apikey create``, sent as ``X-API-Key``, stored only as hashes.

A key is ``sk_<prefix>_<secret>`` with 192 random bits of secret; the database keeps its SHA-256
and the prefix (to list and revoke keys by). A plain hash suffices: a key is random and long, so
no dictionary or brute-force attack on a leaked hash is feasible, and a slow password hash would
only slow every request. Keys are looked up by hash on every request (no cache): a revoked key stops working at once,
in every API process.

Scopes: ``write`` keys may upload, submit, cancel and delete (what they own) and read; ``read``
keys only read — which matters when the deployment makes reading key-protected too.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy import Engine, bindparam, select, update
from sqlalchemy.orm import Session

from api.tables import ApiKey, ensure
from archive.identity import sha256_hex

SCOPES = ("write", "read")
_LAST_USED_RESOLUTION = timedelta(minutes=1)  # record use at most this often (a write per request otherwise)


@dataclass(frozen=True)
class Caller:
    """Who is calling: the owner name their key was issued to and what it may do."""

    owner: str
    scope: str
    prefix: str

    @property
    def can_write(self) -> bool:
        return self.scope == "write"


@dataclass(frozen=True)
class KeyInfo:
    prefix: str
    owner: str
    scope: str
    created_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None


def create_key(engine: Engine, owner: str, scope: str = "write") -> tuple[str, KeyInfo]:
    """A new key for ``owner``: returns the key (shown once, never stored) and its record."""
    if scope not in SCOPES:
        raise ValueError(f"scope must be one of {', '.join(SCOPES)}")
    if not owner.strip() or len(owner) > 200:
        raise ValueError("owner: 1 to 200 characters")
    ensure(engine)
    prefix = secrets.token_hex(4)
    key = f"sk_{prefix}_{secrets.token_urlsafe(24)}"
    now = datetime.now(UTC)
    with Session(engine.execution_options(archive_write=True)) as s, s.begin():
        s.add(ApiKey(key_hash=sha256_hex(key.encode()), prefix=prefix, owner=owner, scope=scope, created_at=now))
    return key, KeyInfo(prefix, owner, scope, now, None, None)


# Built once (SQLAlchemy's statement construction costs more than SQLite's lookup itself).
_LIVE_KEY = select(ApiKey.owner, ApiKey.scope, ApiKey.prefix, ApiKey.last_used_at).where(
    ApiKey.key_hash == bindparam("digest"), ApiKey.revoked_at.is_(None)
)


def verify(engine: Engine, key: str) -> Caller | None:
    """The caller a presented key belongs to; None for an unknown or revoked key.

    Asked on every request, in every API process, with no cache: a revocation (a row update, from any
    process or ``sledyne apikey revoke``) refuses the key's very next request everywhere. It is one
    lookup by a unique index (0.1 ms on SQLite; docs/service.md), plus a write at most once a minute
    per key to record its use."""
    digest = sha256_hex(key.encode("utf-8", "replace"))
    with engine.connect() as connection:
        row = connection.execute(_LIVE_KEY, {"digest": digest}).one_or_none()
    if row is None:
        return None
    caller = Caller(row.owner, row.scope, row.prefix)
    now = datetime.now(UTC)
    if row.last_used_at is None or now - _utc(row.last_used_at) > _LAST_USED_RESOLUTION:
        with Session(engine.execution_options(archive_write=True)) as s, s.begin():
            s.execute(update(ApiKey).where(ApiKey.key_hash == digest).values(last_used_at=now))
    return caller


def _utc(value: datetime) -> datetime:
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)


def list_keys(engine: Engine) -> list[KeyInfo]:
    ensure(engine)
    with Session(engine) as s:
        rows = s.scalars(select(ApiKey).order_by(ApiKey.id))
        return [KeyInfo(r.prefix, r.owner, r.scope, r.created_at, r.last_used_at, r.revoked_at) for r in rows]


def revoke(engine: Engine, prefix: str) -> bool:
    """Revoke the key with this prefix (``sk_<prefix>_…``); False if there is none (or it was revoked)."""
    ensure(engine)
    prefix = prefix.removeprefix("sk_").split("_")[0]
    with Session(engine.execution_options(archive_write=True)) as s, s.begin():
        done = s.execute(
            update(ApiKey)
            .where(ApiKey.prefix == prefix, ApiKey.revoked_at.is_(None))
            .values(revoked_at=datetime.now(UTC))
        ).rowcount
    return bool(done)
