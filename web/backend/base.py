"""What both viewer backends answer in, and the pieces of their answers they share.

The records (models, studies, a study's per-realization results, what it takes to ride one
realization again, a submitted study's job) are all a panel sees, so no panel knows which backend
it talks to. The archive keeps a study's peaks, not its histories: any realization re-ridden
alone is bit-identical (tests/test_study_ensemble.py), so ``RideInputs`` is all a chart needs.
``ModelCache`` and ``SlipperGridMemo`` are the two backends' common bookkeeping, written once.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from solver.fe.model import StructuralModel

# The study states a job reports (the API's job resource uses the same words, docs/design.md §10).
FINISHED = ("succeeded", "failed", "canceled")


class BackendError(RuntimeError):
    """A request the backend refused or could not answer; the message is shown to the engineer as is."""


@dataclass(frozen=True)
class ModelEntry:
    key: str  # "example:<file>" or "archive:<content hash>"
    title: str
    origin: str  # "bundled example", "archive", "uploaded"
    slipper_grids: dict[str, int] | None = None  # name -> grid, from a study or ride that used the model
    units: str | None = None


@dataclass(frozen=True)
class StudyEntry:
    id: int
    title: str
    status: str
    n_cases: int
    n_runs: int

    @property
    def label(self) -> str:
        return f"{self.id}: {self.title} ({self.n_cases} cases, {self.status})"


@dataclass
class CaseResult:
    """One case of a study: its swept values and per-realization arrays (solver.study.ensemble.ARRAYS)."""

    index: int
    parameters: dict
    arrays: dict[str, np.ndarray]

    @property
    def realizations(self) -> int:
        return len(self.arrays.get("status", ()))

    @property
    def label(self) -> str:
        """'case 2: k = 960000, profile = sledyne' (a profile by its kind, numbers compactly)."""
        from solver.study.tables import label

        values = ", ".join(f"{k} = {label(v)}" for k, v in self.parameters.items())
        return f"case {self.index}: {values}" if values else f"case {self.index}"


@dataclass
class StudyData:
    id: int
    title: str
    spec: dict  # the study spec document (solver.study.spec.StudySpec as JSON)
    cases: list[CaseResult]
    slippers: list[str]
    dof_names: list[str]
    units: str
    entropy: int | None = None
    failures: list[str] = field(default_factory=list)

    @property
    def axis_names(self) -> list[str]:
        return sorted({k for c in self.cases for k in c.parameters})


@dataclass(frozen=True)
class RideInputs:
    """Everything needed to ride realization ``realization`` of case ``case`` again, alone."""

    study_id: int
    case: int
    realization: int
    document: dict  # the case's ride spec, its model a local file
    entropy: int
    spawn_key: int  # the realization's SeedSequence spawn key (prepare's first_realization)
    base_dir: Path = Path(".")


@dataclass(frozen=True)
class JobState:
    id: str
    status: str  # queued | running | succeeded | failed | canceled
    done: int
    total: int
    study_id: int | None = None
    error: str | None = None

    @property
    def finished(self) -> bool:
        return self.status in FINISHED

    @property
    def percent(self) -> float:
        return 100.0 * self.done / self.total if self.total else (100.0 if self.finished else 0.0)


class Backend(Protocol):
    def describe(self) -> str: ...
    def list_models(self) -> list[ModelEntry]: ...
    def load_model(self, key: str) -> StructuralModel: ...
    def add_model(self, filename: str, content: bytes) -> ModelEntry: ...
    def list_studies(self) -> list[StudyEntry]: ...
    def study_data(self, study_id: int) -> StudyData: ...
    def ride_inputs(self, study_id: int, case: int, realization: int) -> RideInputs: ...
    def submit_study(self, spec: dict, model_key: str) -> JobState: ...
    def job(self, job_id: str) -> JobState: ...
    def close(self) -> None: ...


class ModelCache:
    """Models by key, each read once per viewer: every browser that opens a sled shares it (and the
    modes computed on it). A deck the reader refuses is a ``BackendError`` in the reader's words."""

    def __init__(self):
        self._models: dict[str, StructuralModel] = {}
        self._lock = threading.Lock()

    def load(self, key: str, file_of: Callable[[str], Path]) -> StructuralModel:
        """The model of ``key``, read from ``file_of(key)`` the first time it is asked for."""
        with self._lock:
            if key in self._models:
                return self._models[key]
        from solver.fe.errors import ModelError
        from solver.fe.io import load_model

        try:
            model = load_model(file_of(key))
        except ModelError as exc:
            raise BackendError(str(exc)) from None
        self.keep(key, model)
        return model

    def keep(self, key: str, model: StructuralModel) -> None:
        """Remember a model read elsewhere (an upload, checked as it was stored)."""
        with self._lock:
            self._models[key] = model


class SlipperGridMemo:
    """Model key → the slipper grids the first study that rode it named: what the model pickers
    fill in. Each study is read once, as its inputs never change."""

    def __init__(self):
        self._by_study: dict[int, tuple[str, dict[str, int]] | None] = {}

    def by_model(
        self, study_ids: Iterable[int], ride_of: Callable[[int], dict], *, prefix: str = ""
    ) -> dict[str, dict[str, int]]:
        """``ride_of(study_id)``: a ride document of the study; ``prefix``: what its model must start with."""
        out: dict[str, dict[str, int]] = {}
        for study_id in study_ids:
            if study_id not in self._by_study:
                self._by_study[study_id] = ridden_on(ride_of(study_id), prefix=prefix)
            hit = self._by_study[study_id]
            if hit is not None:
                out.setdefault(*hit)
        return out


def ridden_on(ride: dict, *, prefix: str = "") -> tuple[str, dict[str, int]] | None:
    """A ride document's model and slipper grids, when it names both (and the model starts with ``prefix``)."""
    model, grids = ride.get("model"), (ride.get("slippers") or {}).get("grids")
    if isinstance(model, str) and model.startswith(prefix) and isinstance(grids, dict):
        return model, {k: int(v) for k, v in grids.items()}
    return None


def failure_text(case, first_realization, error) -> str:
    """One failed run, as the study's status lists it."""
    return f"case {case}, realizations from {first_realization}: {error_text(error)}"


def error_text(error) -> str:
    """A run's stored error (a problem document or a plain message) as one line."""
    if isinstance(error, dict):
        return str(error.get("message") or error.get("detail") or error)
    return str(error)
