"""A run's input documents, decoded.

The archive keeps each input (``ride``, ``chunk``) as the JSON text it was given: the text is the
run's identity and is served verbatim. Whoever needs the values reads them through here.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any


def decode_input(name: str, text: str) -> Any:
    """One input document's value (``ValueError`` naming the input when it is not JSON text)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"run input {name!r} is not JSON text: {exc}") from None


def run_inputs(inputs: Mapping[str, str]) -> dict[str, Any]:
    """Every input document of a run (``RunRecord.inputs``) decoded."""
    return {name: decode_input(name, text) for name, text in inputs.items()}


def run_input(inputs: Mapping[str, str], name: str, default: Any = None) -> Any:
    """One input document decoded; ``default`` when the run has no input of that name."""
    return decode_input(name, inputs[name]) if name in inputs else default


def readable_inputs(inputs: Mapping[str, str]) -> dict[str, Any]:
    """Every input decoded where it is JSON, kept as text where it is not (for showing a run)."""
    out = {}
    for name, text in inputs.items():
        try:
            out[name] = json.loads(text)
        except json.JSONDecodeError:
            out[name] = text
    return out
