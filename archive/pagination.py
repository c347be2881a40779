"""Cursor pagination of the archive's listings: pages in id order, cursors bound to their listing.

A cursor is the last id of a page and a fingerprint of the listing and its filters, base64url
JSON: stable under inserts (unlike an offset), and refused (``ValueError``) when handed to another
listing or filter, so a client cannot page one query with another's position.
"""

from __future__ import annotations

import base64
import binascii
import json
from collections.abc import Callable
from typing import Any

from archive.identity import content_hash
from archive.records import Page, RunStatus, StudyStatus

MAX_LIMIT = 1000


def page(
    read: Callable, stmt, id_column, to_record, listing: str, filters: dict, cursor: str | None, limit: int
) -> Page:
    """One page of ``stmt`` after ``cursor``, ``limit`` rows, read in a ``read()`` session."""
    if not 1 <= limit <= MAX_LIMIT:
        raise ValueError(f"limit must be 1 … {MAX_LIMIT}")
    fingerprint = content_hash({"listing": listing, "filters": {k: _plain(v) for k, v in filters.items()}})[:16]
    if cursor is not None:
        stmt = stmt.where(id_column > decode_cursor(cursor, fingerprint))
    with read() as s:
        rows = list(s.scalars(stmt.order_by(id_column).limit(limit + 1)))
    more = len(rows) > limit
    rows = rows[:limit]
    next_cursor = encode_cursor(rows[-1].id, fingerprint) if more else None
    return Page([to_record(r) for r in rows], next_cursor)


def _plain(value: Any) -> Any:
    return value.value if isinstance(value, RunStatus | StudyStatus) else value


def encode_cursor(after_id: int, fingerprint: str) -> str:
    raw = json.dumps({"a": after_id, "f": fingerprint}, separators=(",", ":")).encode()
    return base64.urlsafe_b64encode(raw).decode().rstrip("=")


def decode_cursor(cursor: str, fingerprint: str) -> int:
    try:
        data = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        after, found = int(data["a"]), data["f"]
    except (ValueError, KeyError, TypeError, binascii.Error):
        raise ValueError("not a cursor of this archive") from None
    if found != fingerprint:
        raise ValueError("the cursor belongs to a different listing or filter")
    return after
