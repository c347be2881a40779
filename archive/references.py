"""``archive:<sha256>``: how a ride document names a model the archive holds.

A document that travels between machines (a run's inputs, a study spec sent over HTTP) names its
sled by content hash, never by a path on someone's disk; ``archive.materialize`` turns the name
back into a local file. The prefix, its pattern and the ride fields that may carry one are here,
once, for the archive, the API and the viewer.
"""

from __future__ import annotations

import re

MODEL_REF = "archive:"
MODEL_REF_PATTERN = re.compile(rf"^{MODEL_REF}[0-9a-f]{{64}}$")
MODEL_FIELDS = ("model", "modal_model")  # the ride fields that name a sled model


def model_ref(content_hash: str) -> str:
    """The name a ride document gives the archived model of this content hash."""
    return MODEL_REF + content_hash


def is_model_ref(value: object) -> bool:
    return isinstance(value, str) and value.startswith(MODEL_REF)


def referenced_hash(ref: str) -> str:
    """The content hash an ``archive:<hash>`` name refers to."""
    return ref[len(MODEL_REF) :]
