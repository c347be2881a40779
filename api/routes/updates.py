"""Model updates (``sledyne update`` as a job): submit ``{model, targets}`` (202 + Location), poll
its job, fetch its report and the updated deck, cancel it, list them (routes: ``job_routes``).

The document is ``model`` — an uploaded structural model, ``archive:<sha256>`` or its id — and
``targets``, the targets file of ``sledyne update --targets`` (``UpdateSpec``), and optionally a
``name``. Validated before anything is stored, with the solver's own checks on the archived model
(``solver.fe.update.check_targets``): a parameter naming a card, id or field the model lacks, bounds
that do not hold the start, a target shape at a grid the model lacks, a ``mode`` beyond those
computed, each a 422 naming the field (``targets.parameters.1``, ``targets.modes.0.shape``).
"""

from __future__ import annotations

import re

from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, ConfigDict, ValidationError

from api.deps import ArchiveDep, Reader, ResourceId, SettingsDep
from api.problems import invalid, invalid_field, responses
from api.problems import validation_errors as pydantic_errors
from api.routes.calibrations import Kind, finished_text, get_job_record, job_routes, model_reference
from api.settings import ApiSettings
from api.spec_checks import check_references
from api.visibility import reader_of
from archive.store import Archive

TITLE = "Invalid model update"


class UpdateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    model: str | int
    targets: dict
    name: str | None = None


def validate_update(
    archive: Archive, settings: ApiSettings, document: dict, reader: str | None
) -> tuple[dict, str | None, int]:
    from archive.inference_run import structural_model
    from solver.fe.errors import ModelError
    from solver.fe.update import UpdateSpec, check_targets

    try:
        request = UpdateRequest.model_validate(document)
    except ValidationError as exc:
        raise invalid(pydantic_errors(exc), title=TITLE) from None
    ref = model_reference(archive, request.model, "model", reader)
    check_references(archive, [{"model": ref}], {"model": "model"}, reader=reader)
    try:
        spec = UpdateSpec.model_validate(request.targets)
    except ValidationError as exc:
        raise invalid(pydantic_errors(exc, ["targets"]), title=TITLE) from None
    if spec.n_modes is not None and spec.n_modes > settings.max_modes:
        raise invalid_field(
            "targets.n_modes", f"{spec.n_modes} modes; at most {settings.max_modes} (SLEDYNE_MAX_MODES)"
        )
    try:
        model = structural_model(archive, ref)
    except ModelError as exc:
        raise invalid_field("model", str(exc), title=TITLE) from None
    try:
        check_targets(model, spec)
    except ModelError as exc:
        raise invalid_field(_target_field(spec, str(exc)), str(exc), title=TITLE) from None
    stored = {"model": ref, "targets": request.targets} | ({"name": request.name} if request.name else {})
    return stored, request.name, 0


def _target_field(spec, message: str) -> str:
    """The targets field a solver message names: ``modes.N…`` as it says, a parameter by its label."""
    found = re.match(r"modes\.(\d+)(\.\w+)?", message)
    if found:
        return "targets." + found.group(0)
    for i, p in enumerate(spec.parameters):
        if f"{p.card.upper()} {p.id} {p.field.upper()}" in message:
            return f"targets.parameters.{i}" + (".bounds" if "bounds" in message else "")
    return "targets"


UPDATE = Kind("update", "updates", "update", validate_update, has_deck=True)
router = APIRouter(prefix="/updates", tags=["updates"])
job_routes(router, UPDATE)


@router.get(
    "/{job_id}/deck",
    response_class=Response,
    responses={200: {"description": "the updated model, NASTRAN bulk data (as `sledyne update --out` writes it)",
                     "content": {"text/plain": {"schema": {"type": "string"}}}},
               304: {"description": "not modified"}, **responses(401, 404, 409, 422)},
)  # fmt: skip
def get_update_deck(
    request: Request, caller: Reader, archive: ArchiveDep, settings: SettingsDep, job_id: ResourceId
) -> Response:
    """The updated deck (409 until the update has succeeded)."""
    job = get_job_record(archive, UPDATE, job_id, reader_of(settings, caller))
    disposition = {"Content-Disposition": f'attachment; filename="update-{job_id}.bdf"'}
    return finished_text(request, job, job.output, "text/plain", **disposition)
