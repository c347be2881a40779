"""Health: whether the API can reach its database and its broker (for load balancers and compose)."""

from __future__ import annotations

import functools

from fastapi import APIRouter, Response
from sqlalchemy import text

from api.deps import ArchiveDep, SettingsDep
from api.schemas import Health
from archive.queue import queue_length

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health, responses={503: {"model": Health, "description": "no database"}})
def get_health(response: Response, archive: ArchiveDep, settings: SettingsDep) -> Health:
    """200 while the database answers (``degraded`` without the broker: studies wait until it is back)."""
    try:
        with archive.engine.connect() as connection:
            connection.execute(text("SELECT 1"))
        database = True
    except Exception:
        database = False
    broker = queue_length(settings) is not None
    if not database:
        response.status_code = 503
    return Health(
        status="ok" if database and broker else "degraded", database=database, broker=broker, version=_version()
    )


@functools.cache
def _version() -> str:
    """The installed distribution's version (read once: the metadata lookup scans site-packages)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sledyne")
    except PackageNotFoundError:
        return "unknown"
