"""``Idempotency-Key`` for study submissions (draft-ietf-httpapi-idempotency-key-header).

A key is scoped to its caller. The first request with a key records the content hash of its spec and
the study it made; a retry with the same key and the same spec gets that study again; the same key
with a different spec is a 422 (a client bug: one key, two intents). Two requests racing with one key
both resolve to one row (a unique constraint), and since submission is idempotent by spec content
anyway, both get the same study.
"""

from __future__ import annotations

from datetime import UTC, datetime

from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from api.problems import invalid_field
from api.tables import IdempotencyKey, ensure
from archive.store import Archive


def _row(archive: Archive, owner: str, key: str) -> IdempotencyKey | None:
    with Session(archive.engine) as s:
        return s.scalars(
            select(IdempotencyKey).where(IdempotencyKey.owner == owner, IdempotencyKey.key == key)
        ).one_or_none()


def prior_study(archive: Archive, owner: str, key: str, request_hash: str) -> int | None:
    """The study an earlier request with this key made (None if the key is new)."""
    row = _row(archive, owner, key)
    if row is None:
        return None
    if row.request_hash != request_hash:
        raise invalid_field(
            "Idempotency-Key", "this key was used with a different study spec", title="Idempotency-Key reused"
        )
    return row.study_id


def remember(archive: Archive, owner: str, key: str, request_hash: str, study_id: int) -> int:
    """Record the key's study; returns the study the key stands for (the first writer's)."""
    try:
        with Session(archive.engine.execution_options(archive_write=True)) as s, s.begin():
            s.add(
                IdempotencyKey(
                    owner=owner, key=key, request_hash=request_hash, study_id=study_id, created_at=datetime.now(UTC)
                )
            )
        return study_id
    except IntegrityError:
        found = prior_study(archive, owner, key, request_hash)
        return study_id if found is None else found


def forget_study(archive: Archive, study_id: int) -> None:
    """Drop the keys that stand for a deleted study: reused, they make a new study."""
    with Session(archive.engine.execution_options(archive_write=True)) as s, s.begin():
        s.execute(delete(IdempotencyKey).where(IdempotencyKey.study_id == study_id))


__all__ = ["ensure", "forget_study", "prior_study", "remember"]
