"""What routes are injected with: settings, the archive, the Celery client, and the caller.

The archive and the Celery client are opened once per application (``api.main``'s lifespan) and
kept on ``app.state``. Authentication is an ``X-API-Key`` header (an OpenAPI ``apiKey`` scheme; keys
in query strings end up in logs, so there are none): writing always needs a ``write`` key; reading
needs a key only when ``SLEDYNE_READ_REQUIRES_KEY`` is set. A key that is presented is always
checked, so a wrong key is a 401 even where none is needed. 401 means no or an unknown key, 403 a
key that may not do this.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request, Security
from fastapi.security import APIKeyHeader
from starlette.concurrency import run_in_threadpool

from api import keys
from api.problems import Problem
from api.settings import ApiSettings
from archive.store import Archive

API_KEY_HEADER = "X-API-Key"
_api_key = APIKeyHeader(name=API_KEY_HEADER, auto_error=False, description="an API key from `sledyne apikey create`")
_CHALLENGE = {"WWW-Authenticate": f'ApiKey header="{API_KEY_HEADER}"'}


# The dependencies are coroutines: FastAPI runs a plain ``def`` dependency in its thread pool, a
# thread hop per dependency per request that cost a status poll more than its database queries.
# Nothing here blocks except a key's database check (on every request: revocation is immediate),
# which goes to the pool itself.


async def get_settings(request: Request) -> ApiSettings:
    return request.app.state.settings


async def get_archive(request: Request) -> Archive:
    return request.app.state.archive


async def get_celery(request: Request):
    return request.app.state.celery


async def _presented(request: Request, key: str | None) -> keys.Caller | None:
    if not key:
        return None
    # Verified on every request, never cached: a revoked key is refused at once by every API process.
    caller = await run_in_threadpool(keys.verify, request.app.state.archive.engine, key)
    if caller is None:
        raise Problem(401, "Unauthorized", "unknown or revoked API key", kind="unauthorized", headers=_CHALLENGE)
    return caller


async def reader(request: Request, key: Annotated[str | None, Security(_api_key)] = None) -> keys.Caller | None:
    """The caller of a read: None (anonymous) where reading is open."""
    caller = await _presented(request, key)
    if caller is None and request.app.state.settings.read_requires_key:
        raise Problem(
            401, "Unauthorized", f"reading needs an API key ({API_KEY_HEADER})", kind="unauthorized", headers=_CHALLENGE
        )
    return caller


async def writer(request: Request, key: Annotated[str | None, Security(_api_key)] = None) -> keys.Caller:
    """The caller of a write: a valid key with the write scope."""
    caller = await _presented(request, key)
    if caller is None:
        raise Problem(
            401, "Unauthorized", f"this needs an API key ({API_KEY_HEADER})", kind="unauthorized", headers=_CHALLENGE
        )
    if not caller.can_write:
        raise Problem(403, "Forbidden", f"key sk_{caller.prefix}_… may only read", kind="forbidden")
    return caller


async def submitter(request: Request, caller: Annotated[keys.Caller, Depends(writer)]) -> keys.Caller:
    """The caller of a submission (new work for the queue): a writer within its owner's submission
    rate (``api.fairness.SubmitRate``: 429 with ``Retry-After`` beyond), counted before the body is read."""
    await run_in_threadpool(request.app.state.submit_rate.check, caller.owner)
    return caller


SettingsDep = Annotated[ApiSettings, Depends(get_settings)]
ArchiveDep = Annotated[Archive, Depends(get_archive)]
CeleryDep = Annotated[object, Depends(get_celery)]
Reader = Annotated[keys.Caller | None, Depends(reader)]
Writer = Annotated[keys.Caller, Depends(writer)]
Submitter = Annotated[keys.Caller, Depends(submitter)]

# Database ids are 64-bit signed integers; a larger one names nothing (404 rather than an overflow).
ResourceId = Annotated[int, Path(ge=0, le=2**63 - 1, description="the resource's id")]
