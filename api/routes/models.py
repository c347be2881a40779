"""Sled models: upload (a NASTRAN deck, a native structural model, or a modal model), list, get, the
document as uploaded, delete (its owner), and its modes.

Models are stored once per content hash: uploading a document the archive already holds returns the
existing model (200 instead of 201), whoever uploaded it first stays its owner, with the visibility
it was given (``api.visibility``); another owner who uploads the same content may read it from then
on. A model is named in a study spec by ``archive:<content hash>`` (the ``ref`` of the response).
"""

from __future__ import annotations

import re
from pathlib import PurePath
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile

from api.deps import ArchiveDep, Reader, SettingsDep, Writer
from api.documents import DECK_TYPES, YAML_TYPES, decode, media_type, read_body, read_model
from api.modes import modal_model_modes, modes
from api.negotiation import IMMUTABLE, choose, immutable, json_bytes
from api.pagination import Cursor, Limit, fetch, link_next
from api.problems import Problem, conflict, invalid_field, not_found, responses
from api.schemas import ModelLinks, Page, SledModel
from api.settings import API_PREFIX
from api.visibility import (
    CHANGE_BODY,
    OwnerQuery,
    VisibilityQuery,
    owner_filter,
    reader_of,
    sees_model,
    visibility_change,
)
from api.visibility import DEFAULT as DEFAULT_VISIBILITY
from archive import visibility as visibility_rules
from archive.identity import document_hash
from archive.records import ModelRecord
from archive.references import model_ref
from archive.store import Archive, ModelInUseError, NotFoundError
from solver.fe.io import model_format

router = APIRouter(prefix="/models", tags=["models"])

ModelId = Annotated[
    str,
    Path(pattern=r"^([0-9]{1,18}|[0-9a-f]{64})$", description="the model's id or its content hash (sha256)"),
]
DOCUMENT_TYPES = {"bdf": "text/plain; charset=utf-8", "json": "application/json", "yaml": "application/yaml"}
_UPLOAD_BODY = {
    "required": True,
    "description": (
        "The model: a NASTRAN deck (text/plain or application/octet-stream), a native model or a modal "
        "model (application/json, application/yaml), or a multipart form with the file in `file`."
    ),
    "content": {
        "text/plain": {"schema": {"type": "string"}},
        "application/json": {"schema": {"type": "object"}},
        "application/yaml": {"schema": {"type": "string"}},
        "multipart/form-data": {
            "schema": {
                "type": "object",
                "properties": {"file": {"type": "string", "format": "binary"}, "title": {"type": "string"}},
                "required": ["file"],
            }
        },
    },
}


def resolve(archive: Archive, model_id: str, settings=None, caller=None) -> ModelRecord:
    """The model by id or hash; 404 also for one ``caller`` may not see (with ``settings``)."""
    try:
        # An id has at most 18 digits (ModelId); 64 characters are a content hash, even all digits.
        record = archive.get_model(int(model_id) if len(model_id) <= 18 else model_id)
    except NotFoundError:
        record = None
    if record is None or (settings is not None and not sees_model(archive, settings, caller, record)):
        raise not_found(f"no model {model_id}")
    return record


def kind_of(record: ModelRecord) -> str:
    from api.documents import model_kind
    from archive.identity import parse_document

    if record.format == "bdf":
        return "structural"
    return _cached_kind(record.content_hash, record.format, record.document, model_kind, parse_document)


_KINDS: dict[str, str] = {}


def _cached_kind(digest, fmt, document, model_kind, parse_document) -> str:
    kind = _KINDS.get(digest)
    if kind is None:
        kind = _KINDS[digest] = model_kind(fmt, parse_document(document, fmt))
    return kind


def as_resource(record: ModelRecord) -> SledModel:
    base = f"{API_PREFIX}/models/{record.content_hash}"
    return SledModel(
        id=record.id,
        content_hash=record.content_hash,
        ref=model_ref(record.content_hash),
        kind=kind_of(record),
        format=record.format,
        title=record.title,
        units=record.units,
        owner=record.owner,
        visibility=record.visibility,
        size=len(record.document.encode()),
        created_at=record.created_at,
        links=ModelLinks(self=base, document=f"{base}/document", modes=f"{base}/modes"),
    )


@router.post(
    "",
    status_code=201,
    response_model=SledModel,
    responses={
        200: {"model": SledModel, "description": "the archive already held this model"},
        **responses(401, 403, 413, 415, 422),
    },
    openapi_extra={"requestBody": _UPLOAD_BODY},
)
async def upload_model(
    request: Request,
    response: Response,
    caller: Writer,
    archive: ArchiveDep,
    settings: SettingsDep,
    format: Annotated[
        Literal["bdf", "json", "yaml"] | None, Query(description="default: from the file name or Content-Type")
    ] = None,
    title: Annotated[str | None, Query(max_length=200)] = None,
    visibility: VisibilityQuery = DEFAULT_VISIBILITY,
) -> SledModel:
    """Upload a sled model (size-limited); it is read and validated before it is stored. A model the
    archive holds already keeps its owner and visibility; you may read it from then on."""
    body = await read_body(request, settings.max_model_bytes, "a model upload")
    kind = media_type(request)
    filename = None
    if kind == "multipart/form-data":
        try:
            form = await request.form(max_files=1, max_fields=4, max_part_size=settings.max_model_bytes)
        except Exception as exc:  # malformed multipart bodies: starlette's and python-multipart's errors
            raise invalid_field("body", f"not a valid multipart form: {getattr(exc, 'detail', exc)}") from None
        upload = form.get("file")
        if not isinstance(upload, UploadFile):
            raise invalid_field("file", "the multipart form needs the model in a file field named 'file'")
        data = await upload.read()
        filename = PurePath(upload.filename or "model").name
        fmt = format or model_format(filename) or "bdf"
        form_title = form.get("title")
        title = title or (form_title if isinstance(form_title, str) else None)
    elif kind in DECK_TYPES or kind in YAML_TYPES or kind in ("application/json", ""):
        data = body
        fmt = format or ("json" if kind == "application/json" else "yaml" if kind in YAML_TYPES else "bdf")
    else:
        raise Problem(
            415,
            "Unsupported media type",
            f"a model is sent as a deck, JSON, YAML or multipart form, not {kind}",
            kind="unsupported-media-type",
        )
    if not data.strip():
        raise invalid_field("body", "the model is empty")
    text = decode(data)
    uploaded = await run_in_threadpool(read_model, text, fmt, filename)
    title = (title or uploaded.title or "")[:200] or None

    def store():
        digest = document_hash(text, fmt)
        try:
            known = archive.get_model(digest)
        except NotFoundError:
            stored = archive.put_model(
                text, fmt, title=title, units=uploaded.units, owner=caller.owner, visibility=visibility
            )
            if stored.owner == caller.owner:
                return stored, True
            known = stored  # another owner's upload of the same content won the race
        if known.owner != caller.owner:
            visibility_rules.add_model_reader(archive, known.id, caller.owner)  # holding it, they may read it
        return known, False

    record, created = await run_in_threadpool(store)
    response.status_code = 201 if created else 200
    response.headers["Location"] = f"{API_PREFIX}/models/{record.content_hash}"
    return as_resource(record)


@router.get("", response_model=Page[SledModel], responses=responses(401, 422))
def list_models(
    request: Request,
    response: Response,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    owner: OwnerQuery = None,
    cursor: Cursor = None,
    limit: Limit = 100,
):
    """The models you may see, of ``owner`` if given (``me``: yours)."""
    page = fetch(
        archive.list_models,
        reader=reader_of(settings, caller),
        owner=owner_filter(owner, caller),
        cursor=cursor,
        limit=limit,
    )
    link_next(request, response, page.next_cursor)
    return Page[SledModel](items=[as_resource(r) for r in page.items], next_cursor=page.next_cursor)


@router.get("/{model_id}", response_model=SledModel, responses=responses(401, 404, 422))
def get_model(caller: Reader, archive: ArchiveDep, settings: SettingsDep, model_id: ModelId) -> SledModel:
    return as_resource(resolve(archive, model_id, settings, caller))


@router.patch(
    "/{model_id}",
    response_model=SledModel,
    responses=responses(401, 403, 404, 413, 422),
    openapi_extra={"requestBody": CHANGE_BODY},
)
def change_model(
    caller: Writer,  # first: a missing key is a 401 before the body is read
    visibility: Annotated[str, Depends(visibility_change)],
    archive: ArchiveDep,
    settings: SettingsDep,
    model_id: ModelId,
) -> SledModel:
    """Change who may read the model: ``{"visibility": "private" | "shared"}``; its owner only (403).
    Studies already submitted that name it keep riding it."""
    record = resolve(archive, model_id, settings, caller)
    if record.owner != caller.owner:
        raise Problem(403, "Forbidden", "only the model's owner may change it", kind="forbidden")
    try:
        visibility_rules.set_model_visibility(archive, record.id, visibility)
    except NotFoundError:  # deleted meanwhile
        raise not_found(f"no model {model_id}") from None
    return as_resource(archive.get_model(record.id))


@router.get(
    "/{model_id}/document",
    response_class=Response,
    responses={
        200: {"content": {t: {} for t in DOCUMENT_TYPES.values()}, "description": "the document as uploaded"},
        304: {"description": "not modified"},
        **responses(401, 404, 422),
    },
)
def get_model_document(
    request: Request, caller: Reader, archive: ArchiveDep, settings: SettingsDep, model_id: ModelId
) -> Response:
    """The model document exactly as uploaded (immutable: its content hash is the ETag)."""
    record = resolve(archive, model_id, settings, caller)
    tag = f'"{record.content_hash}"'
    headers = {"ETag": tag, "Cache-Control": IMMUTABLE}
    if tag in [t.strip() for t in request.headers.get("if-none-match", "").split(",")]:
        return Response(status_code=304, headers=headers)
    return Response(record.document.encode(), media_type=DOCUMENT_TYPES[record.format], headers=headers)


@router.delete("/{model_id}", status_code=204, response_class=Response, responses=responses(401, 403, 404, 409, 422))
def delete_model(caller: Writer, archive: ArchiveDep, settings: SettingsDep, model_id: ModelId) -> Response:
    """Delete a model you uploaded, unless a study's runs still name it (409)."""
    record = resolve(archive, model_id, settings, caller)
    if record.owner != caller.owner:
        raise Problem(403, "Forbidden", "only the model's owner may delete it", kind="forbidden")
    try:
        archive.delete_model(record.id)
    except ModelInUseError:
        raise conflict("Model in use", "runs of a study name this model; it is kept for their results") from None
    return Response(status_code=204)


_SLIPPERS = re.compile(
    r"^\s*(?:[A-Za-z][A-Za-z0-9]{0,7}\s*[:=]\s*\d{1,9}\s*)(?:,\s*[A-Za-z][A-Za-z0-9]{0,7}\s*[:=]\s*\d{1,9}\s*)*$"
)


@router.get(
    "/{model_id}/modes",
    responses={
        200: {"content": {"application/json": {}, "application/x-hdf5": {}}, "description": "the modes"},
        304: {"description": "not modified"},
        **responses(401, 404, 406, 422),
    },
)
def get_modes(
    request: Request,
    caller: Reader,
    archive: ArchiveDep,
    settings: SettingsDep,
    model_id: ModelId,
    count: Annotated[int | None, Query(ge=1, le=200, description="modes (default: the deck's METHOD, else 10)")] = None,
    slippers: Annotated[
        str | None,
        Query(
            max_length=200, description="restrain these grids in translation, as for the ride: F1:61,F2:63,A1:11,A2:13"
        ),
    ] = None,
    format: Annotated[Literal["json", "hdf5"] | None, Query()] = None,
):
    """Frequencies, generalized masses and mode shapes (computed once per model and parameters, then archived)."""
    record = resolve(archive, model_id, settings, caller)
    fmt = choose(request, ("json", "hdf5"), format)
    if kind_of(record) == "modal":
        if fmt == "hdf5":
            raise invalid_field("format", "a modal model's modes are its document; ask for json")
        doc = modal_model_modes(record)
        return immutable(request, f"{record.content_hash}-modes", "json", lambda: json_bytes(doc))
    grids = None
    if slippers:
        if not _SLIPPERS.match(slippers):
            raise invalid_field("slippers", "name:grid pairs separated by commas, e.g. F1:61,F2:63,A1:11,A2:13")
        grids = {k.strip(): int(v) for k, v in (p.replace("=", ":").split(":") for p in slippers.split(","))}
    doc, artifact = modes(archive, record, count, grids)
    if fmt == "hdf5":
        path = archive.artifact_path(artifact)
        return immutable(
            request, artifact.content_hash, "hdf5", path.read_bytes, filename=f"modes-{record.content_hash[:12]}.h5"
        )
    return immutable(request, f"{artifact.content_hash}-json", "json", lambda: json_bytes(doc))
