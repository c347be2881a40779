"""The records the archive hands out: frozen snapshots of rows, safe to keep after the session closes.

Callers never see ORM objects, so nothing lazy-loads behind their back and nothing they hold can be
written by accident. Times are timezone-aware UTC.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any, Generic, TypeVar

from archive.identity import canonical_json, content_hash
from archive.inputs import run_inputs

T = TypeVar("T")


class RunStatus(enum.StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"


class StudyStatus(enum.StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"  # finished, and at least one run failed
    CANCELED = "canceled"


@dataclass(frozen=True)
class RunKey:
    """What a study asks to be computed: one realization of one case.

    ``inputs`` maps names to JSON documents, each given as JSON text (stored verbatim) or as a JSON-able
    value (stored as canonical JSON). Large shared documents (the sled model) belong in the archive once,
    by :meth:`Archive.put_model`, and in ``inputs`` by their content hash. The run's identity is the
    content hash of the parsed inputs and the seed (:attr:`content_hash`); case index and realization
    only say where the run sits in a study, so two studies that ask for the same computation share one run.
    """

    case_index: int
    realization: int
    inputs: Mapping[str, Any]
    seed_entropy: int | None = None  # numpy SeedSequence entropy
    spawn_key: tuple[int, ...] = ()  # numpy SeedSequence spawn key

    def documents(self) -> dict[str, str]:
        """The input documents as stored: JSON text verbatim, other values as canonical JSON."""
        return {name: value if isinstance(value, str) else canonical_json(value) for name, value in self.inputs.items()}

    def identity(self) -> dict[str, Any]:
        values = run_inputs(self.documents())
        seed = {
            "entropy": None if self.seed_entropy is None else str(int(self.seed_entropy)),
            "spawn_key": [int(k) for k in self.spawn_key],
        }
        return {"inputs": values, "seed": seed}

    @property
    def content_hash(self) -> str:
        return content_hash(self.identity())


@dataclass(frozen=True)
class ModelRecord:
    id: int
    content_hash: str
    format: str
    title: str | None
    units: str | None
    document: str = field(repr=False)
    created_at: datetime
    owner: str | None
    visibility: str = "shared"  # private | shared (archive.visibility)


@dataclass(frozen=True)
class StudyRecord:
    id: int
    content_hash: str
    title: str | None
    spec: str = field(repr=False)
    spec_format: str
    status: StudyStatus
    n_cases: int
    n_runs: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    error: Any
    owner: str | None
    visibility: str = "shared"  # private | shared (archive.visibility)


@dataclass(frozen=True)
class CaseRecord:
    id: int
    study_id: int
    index: int
    parameters: Any
    content_hash: str


@dataclass(frozen=True)
class RunRecord:
    id: int
    content_hash: str
    status: RunStatus
    attempt: int
    worker: str | None
    seed_entropy: int | None
    spawn_key: tuple[int, ...]
    inputs: Mapping[str, str] = field(repr=False)  # the input documents verbatim
    summary: Any = field(repr=False)
    provenance: Any = field(repr=False)  # software versions, host, timing, what the worker added
    error: Any
    arrays_hash: str | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None


@dataclass(frozen=True)
class StudyRun:
    """A run as a member of a study: which case and realization it computes there."""

    study_id: int
    case_index: int
    realization: int
    run: RunRecord


@dataclass(frozen=True)
class ArtifactRecord:
    id: int
    content_hash: str
    kind: str
    path: str  # relative to the store of its kind (array or table directory)
    size: int
    media_type: str
    run_id: int | None
    model_id: int | None
    study_id: int | None
    created_at: datetime


@dataclass(frozen=True)
class Page(Generic[T]):
    """One page of a listing; pass ``next_cursor`` back for the next (None: this was the last)."""

    items: Sequence[T]
    next_cursor: str | None
