"""Visibility over HTTP: who may read which model, study and run (``archive.visibility``).

A model or study is uploaded or submitted ``private`` (the default) or ``shared``
(``?visibility=shared``) and its owner may change that later (``PATCH``). Where reading needs a key
(``SLEDYNE_READ_REQUIRES_KEY``), a key reads only what its owner may see: its own, the shared ones,
those made without an owner (the CLI, the local viewer), and models whose content it uploaded too.
Anything else answers 404, as an id that does not exist does (no hint that it does), and is left
out of every listing. Where reading is open to anonymous callers, visibility hides nothing — from
anyone — so reading stays as it was.

Listings also take ``?owner=NAME`` (``me``: the caller's own, which needs a key).
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Query, Request

from api.deps import Reader, ResourceId
from api.keys import Caller
from api.problems import invalid_field, not_found
from api.settings import ApiSettings
from archive import visibility as rules
from archive.records import ModelRecord, StudyRecord
from archive.store import Archive, NotFoundError

Visibility = Literal["private", "shared"]
DEFAULT: Visibility = "private"
VisibilityQuery = Annotated[
    Visibility,
    Query(description="private: your keys only (where reading needs a key); shared: every key"),
]
OwnerQuery = Annotated[
    str | None,
    Query(min_length=1, max_length=200, description="only this owner's; 'me': your own (needs a key)"),
]
ME = "me"


def reader_of(settings: ApiSettings, caller: Caller | None) -> str | None:
    """The owner whose view a read gets, or None for everything (reading open to anyone)."""
    if not settings.read_requires_key or caller is None:
        return None
    return caller.owner


def owner_filter(owner: str | None, caller: Caller | None) -> str | None:
    if owner != ME:
        return owner
    if caller is None:
        raise invalid_field("owner", "owner=me is the caller's own: send an API key (X-API-Key)")
    return caller.owner


def visible_study(archive: Archive, settings: ApiSettings, caller: Caller | None, study_id: int) -> StudyRecord:
    """The study, or 404 — for an id that does not exist and for a study the caller may not see."""
    try:
        study = archive.get_study(study_id)
    except NotFoundError:
        study = None
    return seen_study(settings, caller, study, study_id)


def seen_study(settings: ApiSettings, caller: Caller | None, study: StudyRecord | None, study_id: int) -> StudyRecord:
    """``study`` (the record read for ``study_id``, None when there is none), or 404 as ``visible_study``."""
    if study is None or not rules.sees_study(study, reader_of(settings, caller)):
        raise not_found(f"no study {study_id}")
    return study


def sees_model(archive: Archive, settings: ApiSettings, caller: Caller | None, model: ModelRecord) -> bool:
    return rules.sees_model(archive, model, reader_of(settings, caller))


def check_run(archive: Archive, settings: ApiSettings, caller: Caller | None, run_id: int) -> None:
    if not rules.sees_run(archive, run_id, reader_of(settings, caller)):
        raise not_found(f"no run {run_id}")


def study_in_path_visible(request: Request, caller: Reader, study_id: ResourceId) -> None:
    """A router dependency: the ``{study_id}`` of the path is a study the caller may see (404 otherwise)."""
    visible_study(request.app.state.archive, request.app.state.settings, caller, study_id)


# The PATCH body, read here rather than by FastAPI: a body that is not JSON is then a 422 naming
# ``body`` (FastAPI answers an undecodable body with a bare 400), as everywhere else in this API.
CHANGE_BODY = {
    "required": True,
    "description": 'who may read it: {"visibility": "private"} or {"visibility": "shared"}',
    "content": {
        "application/json": {
            "schema": {
                "type": "object",
                "properties": {"visibility": {"type": "string", "enum": ["private", "shared"]}},
                "required": ["visibility"],
                "additionalProperties": False,
            }
        }
    },
}
_MAX_CHANGE_BYTES = 4096


async def visibility_change(request: Request) -> str:
    """The visibility a PATCH asks for (422 naming ``body`` or ``visibility`` otherwise)."""
    import json

    from pydantic import ValidationError

    from api.documents import decode, read_body
    from api.problems import invalid, validation_errors
    from api.schemas import VisibilityChange

    text = decode(await read_body(request, _MAX_CHANGE_BYTES, "a visibility change"))
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise invalid_field("body", f"not JSON: {exc}") from None
    try:
        return VisibilityChange.model_validate(value).visibility
    except ValidationError as exc:
        raise invalid(validation_errors(exc)) from None
