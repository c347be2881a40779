"""``sledyne schema NAME``: the JSON Schema of an input document."""

from __future__ import annotations

import importlib
import json
import sys

from cli.main import UserError

# name -> "module:class": each document type registers here once it exists.
SCHEMAS = {
    "model": "solver.fe.model:StructuralModel",
    "modal-model": "solver.modal_model:ModalModel",
    "ride": "solver.ride.spec:RideSpec",
    "profile": "solver.rail.spec:ProfileSpec",
    "study": "solver.study.spec:StudySpec",
}


def register(sub) -> None:
    p = sub.add_parser("schema", help="print the JSON Schema of an input document")
    p.add_argument("name", help=f"one of: {', '.join(SCHEMAS)}")
    p.set_defaults(run=run)


def _load(name: str) -> type | None:
    module, cls = SCHEMAS[name].split(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except ModuleNotFoundError as exc:
        if exc.name is None or not module.startswith(exc.name):
            raise  # a broken import inside an existing module is a bug, not an absent document
        return None


def available() -> dict[str, type]:
    loaded = {name: _load(name) for name in SCHEMAS}
    return {name: cls for name, cls in loaded.items() if cls is not None}


def run(args) -> int:
    cls = _load(args.name) if args.name in SCHEMAS else None
    if cls is None:
        raise UserError(f"unknown schema {args.name!r}; available: {', '.join(available())}")
    schema = cls.model_json_schema() if hasattr(cls, "model_json_schema") else cls.json_schema()
    json.dump(schema, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0
