"""Response bodies that are not solver inputs (those — ``StudySpec``, ``RideSpec``, ``ModalModel`` —
are the solver's own pydantic models, reused as request bodies)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field

T = TypeVar("T")

JobStatus = Literal["queued", "running", "succeeded", "failed", "canceled"]


class Page(BaseModel, Generic[T]):
    """One page of a listing; pass ``next_cursor`` as ``cursor`` for the next (null: the last page).
    The same link is in the ``Link: <…>; rel="next"`` header."""

    items: list[T]
    next_cursor: str | None = None


class ModelLinks(BaseModel):
    self: str
    document: str
    modes: str


class SledModel(BaseModel):
    id: int
    content_hash: str
    ref: str = Field(
        description='name the model in a study spec with this: model (or modal_model) = "archive:<sha256>"'
    )
    kind: Literal["structural", "modal"]
    format: Literal["bdf", "json", "yaml"]
    title: str | None
    units: str | None
    owner: str | None
    visibility: Literal["private", "shared"] = Field(
        description="private: its owner's keys only, shared: every key (where reading needs a key)"
    )
    size: int = Field(description="bytes of the document as uploaded")
    created_at: datetime
    links: ModelLinks


class Progress(BaseModel):
    done: int = Field(description="rides (realizations of cases) computed")
    total: int
    unit: Literal["rides"] = "rides"
    rate_per_s: float | None = Field(None, description="rides per second since the study started")
    runs: dict[str, int] = Field(description="runs (chunks of rides) by status")


class JobLinks(BaseModel):
    self: str
    study: str
    runs: str
    cases: str
    cancel: str | None = None
    tables: str | None = None
    statistics: str | None = None
    realizations: str | None = None


class Job(BaseModel):
    id: int
    kind: Literal["study"] = "study"
    status: JobStatus
    stage: Literal["reduce"] | None = Field(None, description="reduce: every run is done, the tables are being made")
    name: str | None
    owner: str | None
    progress: Progress
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    error: dict[str, Any] | None = Field(None, description="why the job failed, as a problem document")
    links: JobLinks


class Study(BaseModel):
    id: int
    content_hash: str
    name: str | None
    status: JobStatus
    owner: str | None
    visibility: Literal["private", "shared"] = Field(
        description="private: its owner's keys only, shared: every key (where reading needs a key)"
    )
    n_cases: int
    n_runs: int
    realizations: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    spec: dict[str, Any] = Field(description="the study spec as submitted (models named by archive reference)")
    job: str


class VisibilityChange(BaseModel):
    """The body of ``PATCH /studies/{id}`` and ``PATCH /models/{id}``: who may read it."""

    model_config = ConfigDict(extra="forbid")
    visibility: Literal["private", "shared"]


class Case(BaseModel):
    index: int
    parameters: dict[str, Any]
    content_hash: str


class Run(BaseModel):
    id: int
    content_hash: str
    status: Literal["queued", "running", "succeeded", "failed", "canceled"]
    attempt: int
    worker: str | None
    case: int | None = None
    first_realization: int | None = None
    realizations: int | None = None
    seed_entropy: str | None = Field(
        None, description="the numpy SeedSequence entropy (decimal: it may exceed 64 bits)"
    )
    spawn_key: list[int]
    arrays_hash: str | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None
    error: dict[str, Any] | None
    arrays: str | None = Field(None, description="download of the run's arrays (HDF5), when it has them")


class RunDetail(Run):
    inputs: dict[str, Any] = Field(description="the run's input documents, verbatim (they are its identity)")
    summary: dict[str, Any] | None
    provenance: dict[str, Any] | None


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    database: bool
    broker: bool
    version: str
