"""Reading request bodies: size limits (413), JSON and YAML documents (422 when they do not parse),
and uploaded sled models (a NASTRAN deck, a native structural model, or a modal model).

Bodies are read in pieces and refused as soon as they pass their limit, whatever Content-Length
claims. YAML is read without aliases: a few hundred bytes of nested aliases expand to gigabytes
once written out as the canonical JSON a document is identified by (the "billion laughs").
"""

from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from fastapi import Request

from api.problems import FieldError, Problem, invalid, invalid_field, too_large, validation_errors
from solver.fe.io import FORMAT_SUFFIX

JSON_TYPES = ("application/json",)
YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml")
DECK_TYPES = ("text/plain", "application/octet-stream", "application/x-nastran", "text/x-nastran")


def media_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


async def read_body(request: Request, limit: int, what: str) -> bytes:
    """The whole body, or 413 as soon as it is known to pass ``limit`` bytes."""
    declared = request.headers.get("content-length")
    if declared and declared.isdigit() and int(declared) > limit:
        raise too_large(limit, what)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise too_large(limit, what)
        chunks.append(chunk)
    body = b"".join(chunks)
    request._body = body  # starlette reads a buffered body from here (multipart forms)
    return body


def decode(body: bytes, field: str = "body") -> str:
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise invalid_field(field, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None


class _NoAliasLoader(yaml.SafeLoader):
    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "YAML aliases (*name) are not accepted", event.start_mark)
        return super().compose_node(parent, index)


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def parse_document(text: str, fmt: str) -> Any:
    """A JSON or YAML document's value; 422 if it does not parse or holds NaN/infinity."""
    try:
        if fmt == "json":
            value = json.loads(text, parse_constant=_refuse_constant)
        else:
            value = yaml.load(text, Loader=_NoAliasLoader)
    except (ValueError, yaml.YAMLError, RecursionError) as exc:
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise invalid_field("body", f"not a valid {fmt.upper()} document: {message}") from None
    _check_finite(value, [])
    return value


def _check_finite(value: Any, path: list) -> None:
    stack = [(value, path)]
    while stack:
        v, p = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            raise invalid(
                [
                    FieldError(
                        field=".".join(map(str, p)) or "body",
                        pointer=_ptr(p),
                        detail=f"{v} is not a number JSON can hold",
                    )
                ]
            )
        if isinstance(v, dict):
            stack += [(x, [*p, k]) for k, x in v.items()]
        elif isinstance(v, list):
            stack += [(x, [*p, i]) for i, x in enumerate(v)]


def _ptr(p: list) -> str:
    from api.problems import pointer

    return pointer(p)


def document_format(request: Request, query_format: str | None) -> str:
    """json or yaml, from ``?format=`` or the Content-Type (JSON when none is given)."""
    if query_format:
        return query_format
    kind = media_type(request)
    if kind in YAML_TYPES:
        return "yaml"
    if kind in JSON_TYPES or not kind or kind.endswith("+json"):
        return "json"
    raise Problem(
        415,
        "Unsupported media type",
        f"send {JSON_TYPES[0]} or {YAML_TYPES[0]}, not {kind}",
        kind="unsupported-media-type",
    )


# --- uploaded models -----------------------------------------------------------------------------


@dataclass(frozen=True)
class UploadedModel:
    text: str
    format: str  # bdf, json, yaml
    kind: str  # structural or modal
    title: str | None
    units: str


def model_kind(fmt: str, value: Any) -> str:
    """A JSON/YAML model is a modal model when it carries modal data, else a structural model."""
    if fmt != "bdf" and isinstance(value, dict) and "frequencies_hz" in value:
        return "modal"
    return "structural"


def read_model(text: str, fmt: str, filename: str | None) -> UploadedModel:
    """Parse and validate an uploaded model (422 naming the card and line, or the field)."""
    from pydantic import ValidationError

    from solver.fe.errors import ModelError
    from solver.fe.io import load_model
    from solver.modal_model import ModalModel

    if fmt in ("json", "yaml"):
        value = parse_document(text, fmt)
        if not isinstance(value, dict):
            raise invalid_field("body", f"a {fmt.upper()} model is a mapping, not a {type(value).__name__}")
        if model_kind(fmt, value) == "modal":
            try:
                modal = ModalModel.model_validate(value)
            except ValidationError as exc:
                raise invalid(validation_errors(exc), title="Invalid modal model") from None
            return UploadedModel(text, fmt, "modal", filename, modal.units)
    # The readers take files: the upload goes to a private temporary one (never a path the client names).
    with tempfile.TemporaryDirectory(prefix="sledyne-upload-") as tmp:
        path = Path(tmp) / f"model{FORMAT_SUFFIX[fmt]}"
        path.write_text(text, encoding="utf-8")
        try:
            model = load_model(path)
        except ModelError as exc:
            raise invalid_field("body", str(exc).replace(str(path), "the model"), title="Invalid model") from None
        except (ValueError, TypeError, KeyError, IndexError, RecursionError) as exc:  # a reader's stray error
            raise invalid_field("body", f"the model could not be read: {exc}", title="Invalid model") from None
    if not model.grids:
        raise invalid_field("body", "the model has no grids", title="Invalid model")
    return UploadedModel(text, fmt, "structural", model.title or filename, model.units)
