"""``sledyne update MODEL --targets FILE``: fit card-field factors to target modes (docs/model-updating.md)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cli.common import finite_json, load_structural_model, model_notes, print_json
from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("update", help="update a model's card fields so its modes match target modes")
    p.add_argument("model", help="a .bdf/.dat/.inp/.nas deck or a native .yaml/.json model")
    p.add_argument("--targets", required=True, help="YAML/JSON: modes (frequency_hz, shape, mode) and parameters")
    p.add_argument("--out", default=None, help="write the updated model as a NASTRAN deck here")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.add_argument(
        "--skip-unsupported", action="store_true", help="skip unsupported cards (reported) instead of failing"
    )
    p.set_defaults(run=run)


def _spec(path: str):
    import yaml
    from pydantic import ValidationError

    from solver.fe.io import validation_message
    from solver.fe.update import UpdateSpec

    file = Path(path)
    if not file.exists():
        raise UserError(f"no such file: {path}")
    try:
        text = file.read_text(encoding="utf-8")
        data = json.loads(text) if file.suffix.lower() == ".json" else yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError) as exc:
        raise UserError(f"cannot read the targets {path}: {exc}") from None
    try:
        return UpdateSpec.model_validate(data)
    except ValidationError as exc:
        raise UserError(f"{file.name}: {validation_message(exc)}") from None


def run(args) -> int:
    from solver.fe.bdf.writer import write_bdf
    from solver.fe.errors import ModelError
    from solver.fe.update import update_model

    spec = _spec(args.targets)
    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    try:
        result = update_model(model, spec)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    if args.out:
        write_bdf(result.model, args.out, solution="modes", title=f"{model.title or args.model} (updated)")
        result.notes.append(f"updated deck written to {args.out}")
    if args.json:
        print_json(finite_json(result.as_json()))
        return 0
    out = sys.stdout
    out.write(f"{model.title or args.model}: {len(spec.modes)} target modes, {len(spec.parameters)} parameters\n\n")
    out.write(f"{'parameter':<22} {'initial':>13} {'estimate':>13} {'factor':>9}\n")
    for p in result.parameters:
        label = f"{p['card']} {p['id']} {p['field']}"
        out.write(f"{label:<22} {p['initial']:>13.6g} {p['estimate']:>13.6g} {p['factor']:>9.5f}\n")
    out.write(f"\n{'target Hz':>10} {'mode':>5} {'initial Hz':>11} {'final Hz':>11} {'MAC init':>9} {'MAC final':>9}\n")
    for m in result.modes:
        mac0 = "" if m["mac_initial"] is None else f"{m['mac_initial']:.4f}"
        mac1 = "" if m["mac_final"] is None else f"{m['mac_final']:.4f}"
        out.write(
            f"{m['target_hz']:>10.6g} {m['mode']:>5} {m['initial_hz']:>11.6g} {m['final_hz']:>11.6g} "
            f"{mac0:>9} {mac1:>9}\n"
        )
    out.write(
        f"\n{'converged' if result.converged else 'NOT converged'} after {result.iterations} evaluations; "
        f"cost {result.cost_initial:.4e} → {result.cost_final:.4e}\n"
    )
    out.write("final modes: " + ", ".join(f"{m['frequency_hz']:.5g} Hz {m['kind']}" for m in result.final_modes) + "\n")
    for note in model_notes(model) + result.notes:
        out.write(f"note: {note}\n")
    return 0
