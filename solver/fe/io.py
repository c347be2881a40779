"""``load_model``: a structural model from a file, NASTRAN deck or native YAML/JSON, by extension.

The model-format table lives here, once: a file's format by its suffix (``model_format``) and the
suffix a stored document of a format is written back under (``FORMAT_SUFFIX``). The CLI, the API,
the archive and the viewer all read it, so every one of them accepts the same files.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import yaml
from pydantic import ValidationError

from solver.fe.bdf import read_bdf
from solver.fe.errors import ModelError
from solver.fe.model import StructuralModel

DECK_SUFFIXES = (".bdf", ".dat", ".inp", ".nas", ".blk", ".bulk")
NATIVE_SUFFIXES = (".yaml", ".yml", ".json")
# Suffix → the format a model document is stored as ("bdf" is every NASTRAN bulk-data deck).
MODEL_FORMATS = dict.fromkeys(DECK_SUFFIXES, "bdf") | {".yaml": "yaml", ".yml": "yaml", ".json": "json"}
# Format → the suffix its document is written to a file under, for the readers that go by suffix.
FORMAT_SUFFIX = {"bdf": ".bdf", "yaml": ".yaml", "json": ".json"}


def model_format(filename: str | os.PathLike) -> str | None:
    """The format of a model file by its suffix (``bdf``, ``yaml``, ``json``); None when unknown."""
    return MODEL_FORMATS.get(Path(filename).suffix.lower())


def load_model(path: str | os.PathLike, *, skip_unsupported: bool = False) -> StructuralModel:
    """Read a model; deck cards sledyne does not support are an error unless ``skip_unsupported``."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in DECK_SUFFIXES:
        return read_bdf(path, skip_unsupported=skip_unsupported)
    if suffix in NATIVE_SUFFIXES:
        return _native(path, suffix)
    known = " ".join(DECK_SUFFIXES + NATIVE_SUFFIXES)
    raise ModelError(f"{path.name}: unknown model file extension {suffix or '(none)'!r}; known: {known}")


def _native(path: Path, suffix: str) -> StructuralModel:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"cannot read {path}: {exc}") from None
    try:
        data = json.loads(text) if suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ModelError(f"{path.name} is not valid {suffix.lstrip('.').upper()}: {exc}") from None
    try:
        return StructuralModel.model_validate(data)
    except ValidationError as exc:
        raise ModelError(f"{path.name}: {validation_message(exc)}") from None


def validation_message(exc: ValidationError, limit: int = 10) -> str:
    """Each problem as ``field.path: reason`` (e.g. ``shells.3.pid: Input should be a valid integer``)."""
    problems = []
    for error in exc.errors()[:limit]:
        where = ".".join(str(p) for p in error["loc"]) or "model"
        problems.append(f"{where}: {error['msg'].removeprefix('Value error, ')}")
    more = len(exc.errors()) - limit
    return "; ".join(problems) + (f"; … {more} more" if more > 0 else "")
