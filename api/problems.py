"""RFC 9457 problem details: every error the API returns, and the handlers that make them, in one place.

A problem is ``application/problem+json`` with ``type`` (a URI naming the kind of problem; plain
HTTP errors use ``about:blank``), ``title``, ``status``, ``detail``, ``instance`` (the request path)
and extension members. Invalid input is a 422 whose ``errors`` list each offending field with its
dotted path and its JSON pointer into the request body (``/base/slippers/stiffness``), so a client
can point at the line of its spec. Anything unexpected is a 500 problem, logged with its traceback;
bad input never gets there (the fuzz test holds the API to that).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from archive.store import NotFoundError

log = logging.getLogger(__name__)

MEDIA_TYPE = "application/problem+json"
PROBLEM_TYPE = "urn:sledyne:problem:"  # + a name below; stable, documented in docs/service.md


class FieldError(BaseModel):
    field: str  # dotted path: base.slippers.stiffness, or the parameter's name
    pointer: str | None = None  # JSON pointer into the request body
    detail: str


class ProblemDocument(BaseModel):
    """The body of every error response (extension members vary by problem type)."""

    model_config = ConfigDict(extra="allow")
    type: str = "about:blank"
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None
    errors: list[FieldError] | None = None


class Problem(Exception):  # noqa: N818 - RFC 9457 calls it a problem
    """Raise to answer with a problem document."""

    def __init__(
        self,
        status: int,
        title: str,
        detail: str | None = None,
        *,
        kind: str | None = None,
        headers: Mapping[str, str] | None = None,
        **extensions: Any,
    ):
        super().__init__(detail or title)
        self.status, self.title, self.detail = status, title, detail
        self.type = PROBLEM_TYPE + kind if kind else "about:blank"
        self.headers = dict(headers or {})
        self.extensions = extensions

    def document(self, instance: str | None = None) -> dict:
        doc = {"type": self.type, "title": self.title, "status": self.status}
        if self.detail:
            doc["detail"] = self.detail
        if instance:
            doc["instance"] = instance
        doc.update(self.extensions)
        return doc


def problem_response(problem: Problem, request: Request | None = None) -> JSONResponse:
    instance = request.url.path if request is not None else None
    return JSONResponse(
        problem.document(instance), status_code=problem.status, headers=problem.headers, media_type=MEDIA_TYPE
    )


# --- the common problems -----------------------------------------------------------------------------


def not_found(what: str) -> Problem:
    return Problem(404, "Not found", what, kind="not-found")


def conflict(title: str, detail: str, **ext) -> Problem:
    return Problem(409, title, detail, kind="conflict", **ext)


def invalid(errors: Sequence[FieldError], detail: str | None = None, *, title: str = "Invalid input") -> Problem:
    """422 listing the offending fields."""
    detail = detail or "; ".join(f"{e.field}: {e.detail}" for e in errors[:5])
    return Problem(422, title, detail, kind="invalid-input", errors=[e.model_dump(exclude_none=True) for e in errors])


def invalid_field(field: str, detail: str, *, title: str = "Invalid input") -> Problem:
    return invalid([FieldError(field=field, pointer=pointer(field.split(".")), detail=detail)], title=title)


def too_large(limit: int, what: str) -> Problem:
    return Problem(413, "Content too large", f"{what} is limited to {limit} bytes", kind="too-large", limit=limit)


def pointer(path: Iterable[Any]) -> str:
    """JSON pointer (RFC 6901) of a location in the body."""
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in path)


def validation_errors(exc: ValidationError, prefix: Sequence[Any] = ()) -> list[FieldError]:
    """A pydantic error list as field errors; ``prefix`` is where the validated document sits."""
    out = []
    for error in exc.errors(include_url=False):
        loc = [*prefix, *error["loc"]]
        out.append(
            FieldError(
                field=".".join(str(p) for p in loc) or "body",
                pointer=pointer(loc),
                detail=str(error["msg"]).removeprefix("Value error, "),
            )
        )
    return out


# --- handlers --------------------------------------------------------------------------------------


def _request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = []
    for error in exc.errors():
        where, *loc = error["loc"] or ("body",)
        if where == "body":
            errors.append(
                FieldError(field=".".join(map(str, loc)) or "body", pointer=pointer(loc), detail=error["msg"])
            )
        else:  # a query, path or header parameter
            errors.append(
                FieldError(field=".".join(map(str, loc)) or where, detail=f"{where} parameter: {error['msg']}")
            )
    return problem_response(invalid(errors), request)


def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    from http import HTTPStatus

    try:
        title = HTTPStatus(exc.status_code).phrase
    except ValueError:
        title = "Error"
    detail = exc.detail if isinstance(exc.detail, str) and exc.detail != title else None
    return problem_response(Problem(exc.status_code, title, detail, headers=getattr(exc, "headers", None)), request)


def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    problem = Problem(500, "Internal server error", "the error was logged; the request may be retried", kind="internal")
    return problem_response(problem, request)


def install(app: FastAPI) -> None:
    """Every error path of the app answers with a problem document."""
    app.add_exception_handler(Problem, lambda request, exc: problem_response(exc, request))
    app.add_exception_handler(RequestValidationError, _request_validation)
    app.add_exception_handler(StarletteHTTPException, _http)
    app.add_exception_handler(NotFoundError, lambda request, exc: problem_response(not_found(str(exc)), request))
    app.add_exception_handler(Exception, _unexpected)


PROBLEM_RESPONSES = {
    status: {"model": ProblemDocument, "content": {MEDIA_TYPE: {}}, "description": description}
    for status, description in (
        (401, "no or an unknown API key"),
        (403, "the key may not do this"),
        (404, "no such resource"),
        (406, "the resource is not available in the format asked for"),
        (409, "the resource is not in a state that allows this"),
        (413, "the request body is too large"),
        (415, "unsupported content type"),
        (422, "invalid input (the offending fields are listed)"),
        (429, "the owner's submission rate or quota is used up (Retry-After: seconds to wait)"),
    )
}


def responses(*statuses: int) -> dict:
    """OpenAPI ``responses`` entries for these problem statuses."""
    return {s: PROBLEM_RESPONSES[s] for s in statuses}
