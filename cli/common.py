"""Helpers shared by the subcommands: a model file's arguments, loading it with user-facing errors,
JSON output."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from cli.main import UserError


def add_model_command(sub, name: str, summary: str, run, option: str, **option_kw) -> None:
    """A subcommand on one model file: ``MODEL``, its own ``option``, ``--json``, ``--skip-unsupported``."""
    p = sub.add_parser(name, help=summary)
    p.add_argument("model", help="a .bdf/.dat/.inp/.nas deck or a native .yaml/.json model")
    p.add_argument(option, **option_kw)
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.add_argument(
        "--skip-unsupported", action="store_true", help="skip unsupported cards (reported) instead of failing"
    )
    p.set_defaults(run=run)


def load_structural_model(path: str, *, skip_unsupported: bool = False):
    from solver.fe.errors import ModelError
    from solver.fe.io import load_model

    if not Path(path).exists():
        raise UserError(f"no such file: {path}")
    try:
        return load_model(path, skip_unsupported=skip_unsupported)
    except ModelError as exc:
        raise UserError(str(exc)) from None


def print_json(obj) -> None:
    # json.dumps, not json.dump: only the one-shot encoder is the compiled one (a study's tables, with
    # ~10⁵ numbers, took 1.8 s through json.dump's pure-Python chunks).
    sys.stdout.write(json.dumps(obj, indent=None, separators=(",", ":"), allow_nan=False))
    sys.stdout.write("\n")


def model_notes(model) -> list[str]:
    """What the user should know about how the model was read."""
    notes = []
    if not model.units_declared:
        notes.append(f"units: {model.units} (assumed: the model does not declare its units)")
    for card in model.skipped_cards[:10]:
        notes.append(f"skipped {card.card} at line {card.line}: {card.reason}")
    if len(model.skipped_cards) > 10:
        notes.append(f"… {len(model.skipped_cards) - 10} more skipped cards")
    return notes


def finite_json(obj):
    """JSON without NaN/inf (they become null)."""
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return finite_json(obj.tolist())
    return obj


def peak_statistics(peaks: np.ndarray, ok: np.ndarray, names: list[str]) -> dict[str, dict]:
    """Per slipper: mean, std, p50, p95 and max of its peaks (R, S) over the rides that succeeded."""
    out = {}
    for s, name in enumerate(names):
        v = peaks[ok, s]
        out[name] = {
            "mean": float(v.mean()) if v.size else None,
            "std": float(v.std(ddof=1)) if v.size > 1 else None,
            "max": float(v.max()) if v.size else None,
            "p50": float(np.percentile(v, 50)) if v.size else None,
            "p95": float(np.percentile(v, 95)) if v.size else None,
        }
    return out


def history_note(path: str, rows: int, every: int) -> dict:
    """What ``--history`` wrote: the file, its rows and how they were decimated (``solver.ride.decimate``)."""
    how = "every step" if every <= 1 else f"min–max decimated to buckets of {every} steps (every extreme kept)"
    return {"file": path, "rows": rows, "every": every, "note": f"{rows} rows in {path}, {how}"}


def load_document(path: str, model, what: str):
    """(``model`` validated from the YAML/JSON file at ``path``, the file's folder); a missing file, bad
    YAML or an invalid document is one clear ``UserError`` naming the fields (``what``: "ride spec" …)."""
    import yaml
    from pydantic import ValidationError

    p = Path(path)
    if not p.is_file():
        raise UserError(f"no such file: {path}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise UserError(f"{path}: not YAML/JSON: {exc}") from None
    try:
        return model.model_validate(data), p.parent
    except ValidationError as exc:
        lines = [f"{'.'.join(str(x) for x in e['loc']) or '(spec)'}: {e['msg']}" for e in exc.errors()[:10]]
        raise UserError(f"{path}: invalid {what}:\n  " + "\n  ".join(lines)) from None
