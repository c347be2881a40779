"""Canonical documents and content hashes: what makes two inputs "the same".

A run's identity is the SHA-256 of its inputs in canonical JSON (sorted keys, no whitespace, floats in
Python's shortest round-trip form, no NaN), so re-running the same case finds the stored run instead of
making a new one, and the hash doubles as the idempotency key of the task that computes it. Documents
(models, specs) are stored verbatim, as the user wrote them, but hashed by content: for JSON and YAML the
parsed document in canonical JSON (whitespace, key order and comments do not change the identity), for
any other format (a NASTRAN deck) the UTF-8 bytes of the text. ``json_safe`` makes results JSON
(numpy unwrapped, NaN as null), the one rule the archive's rows and the API's answers share.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import yaml

STRUCTURED_FORMATS = ("json", "yaml")


def canonical_json(value: Any) -> str:
    """Sorted keys, no whitespace, UTF-8 kept as is; NaN and infinity refused (JSON has neither)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def content_hash(value: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of a JSON-able value."""
    return sha256_hex(canonical_json(value).encode())


def study_identity(spec_hash: str, owner: str | None) -> str:
    """A study's identity: its owner and its spec's content hash. One owner's same spec is one study;
    another owner's is a study of their own (sharing the runs underneath, which are content-addressed).
    Migration 0003 holds a frozen copy of this formula: change neither without the other."""
    return content_hash({"owner": owner, "spec": spec_hash})


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def document_text(document: str | bytes | Mapping[str, Any]) -> str:
    """The verbatim text to store: text as given, bytes decoded as UTF-8, a mapping as canonical JSON."""
    if isinstance(document, Mapping):
        return canonical_json(document)
    if isinstance(document, bytes):
        try:
            return document.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ValueError(f"documents are stored as UTF-8 text; this one is not ({exc})") from None
    if isinstance(document, str):
        return document
    raise TypeError(f"a document is text, bytes or a mapping, not {type(document).__name__}")


def parse_document(text: str, format: str) -> Any:
    """The value of a JSON or YAML document (``ValueError`` naming the format when it does not parse)."""
    try:
        if format == "json":
            return json.loads(text)
        if format == "yaml":
            return yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"not a valid {format.upper()} document: {exc}") from None
    raise ValueError(f"{format!r} is not a structured format ({', '.join(STRUCTURED_FORMATS)})")


def document_hash(text: str, format: str) -> str:
    """Content hash of a stored document: canonical JSON of its value, or its bytes for other formats."""
    if format in STRUCTURED_FORMATS:
        return content_hash(parse_document(text, format))
    return sha256_hex(text.encode("utf-8"))


def json_safe(value: Any, where: str = "value", *, nonfinite_as_null: bool = True) -> Any:
    """Plain JSON values, numpy scalars and arrays unwrapped. NaN and ±inf are written as None in
    results (a diverged run's peak), refused in inputs (``nonfinite_as_null=False``)."""
    kw = {"nonfinite_as_null": nonfinite_as_null}
    if isinstance(value, Mapping):
        return {str(k): json_safe(v, f"{where}.{k}", **kw) for k, v in value.items()}
    if isinstance(value, list | tuple):
        # A finite float is taken as it is, without a call or its location's string: a study's tables
        # hold ~10⁵ of them (the exceedance curves), and formatting "where" for each took seconds.
        return [
            v if type(v) is float and v - v == 0.0 else json_safe(v, f"{where}[{i}]", **kw) for i, v in enumerate(value)
        ]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist(), where, **kw)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        if nonfinite_as_null:
            return None
        raise ValueError(f"{where}: {value} is not a JSON number")
    if value is None or isinstance(value, bool | int | str):
        return value
    raise TypeError(f"{where}: {type(value).__name__} is not a JSON value")
