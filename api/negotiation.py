"""Content negotiation (``?format=`` wins over ``Accept``) and immutable downloads.

Results are immutable once made (content-addressed artifacts), so their responses carry a strong
ETag — the artifact's SHA-256 plus the format it is rendered in — and ``Cache-Control: immutable``;
a request whose ``If-None-Match`` matches gets 304 without a body.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence

from fastapi import Request
from fastapi.responses import Response

from api.problems import Problem
from archive.identity import json_safe

MEDIA_TYPES = {
    "json": "application/json",
    "csv": "text/csv; charset=utf-8",
    "parquet": "application/vnd.apache.parquet",
    "text": "text/plain; charset=utf-8",
    "hdf5": "application/x-hdf5",
    "bdf": "text/plain; charset=utf-8",  # NASTRAN bulk data
}
IMMUTABLE = "public, max-age=31536000, immutable"


def choose(request: Request, offered: Sequence[str], query_format: str | None) -> str:
    """The format to answer in: ``?format=`` if given, else the best ``Accept`` match, else the first."""
    if query_format:
        if query_format not in offered:
            raise Problem(
                422, "Invalid input", f"format must be one of {', '.join(offered)}", kind="invalid-input",
                errors=[{"field": "format", "detail": f"query parameter: one of {', '.join(offered)}"}],
            )  # fmt: skip
        return query_format
    accept = request.headers.get("accept", "")
    if not accept.strip():
        return offered[0]
    best, best_q = None, 0.0
    for position, item in enumerate(accept.split(",")):
        parts = [p.strip() for p in item.split(";")]
        kind = parts[0].lower()
        q = 1.0
        for p in parts[1:]:
            if p.startswith("q="):
                try:
                    q = float(p[2:])
                except ValueError:
                    q = 0.0
        for fmt in offered:
            media = MEDIA_TYPES[fmt].split(";")[0]
            if kind in (media, "*/*") or (kind.endswith("/*") and media.startswith(kind[:-1])):
                score = q - position * 1e-6 - (0.5e-6 if kind == "*/*" else 0)
                if q > 0 and score > best_q:
                    best, best_q = (offered[0] if kind == "*/*" else fmt), score
                break
    if best is None:
        raise Problem(
            406, "Not acceptable", f"available as {', '.join(MEDIA_TYPES[f].split(';')[0] for f in offered)}",
            kind="not-acceptable",
        )  # fmt: skip
    return best


def immutable(
    request: Request, etag: str, fmt: str, render: Callable[[], bytes], *, filename: str | None = None
) -> Response:
    """A response for immutable content: 304 when the client has it, else ``render()``'s bytes."""
    tag = f'"{etag}"'
    headers = {"ETag": tag, "Cache-Control": IMMUTABLE, "Vary": "Accept"}
    if filename:
        headers["Content-Disposition"] = f'attachment; filename="{filename}"'
    if tag in [t.strip() for t in request.headers.get("if-none-match", "").split(",")]:
        return Response(status_code=304, headers=headers)
    return Response(render(), media_type=MEDIA_TYPES[fmt], headers=headers)


def json_bytes(value) -> bytes:
    """Compact JSON, NaN and ±inf written as null (JSON has neither; ``archive.identity.json_safe``)."""
    return json.dumps(json_safe(value, "response"), separators=(",", ":"), allow_nan=False).encode()
