"""``StudySpec``: a sweep of rides — a base ride, axes over its parameters, and realizations.

A study is what engineers actually run (thesis §V and conclusions 3-5): the base ride spec
(``solver.ride.spec.RideSpec``), axes over any of its parameters by dotted path (see
``solver.study.expand``), combined as a grid and/or zipped groups, and a number of Monte Carlo
realizations per case.

Seeds: one recorded entropy for the whole study. Realization r of case c draws its rails from
``SeedSequence(entropy, spawn_key=(r,))`` with ``seeds: common`` (the default: every case rides
the same rails, so differences between cases are the parameters', not the dice's — a paired
comparison, the remedy for the thesis's conclusion 4) or from ``spawn_key=(c·R + r,)`` with
``seeds: independent``. Either way any single realization can be re-run alone and gives the
same numbers.

Work is planned in *chunks* of realizations of one case, so a Monte Carlo ensemble goes through
the compiled batch kernel, and the queue and archive see a few chunks, not thousands of rides.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from solver.ride.spec import RideSpec
from solver.study.expand import Axis, Case, expand

# Realizations per chunk: 16 batches of the kernel's 16 lanes (solver.ride.driver.BATCH_LANES), ~0.45 s
# of one core on the thesis sled. A count that is not a multiple of 16 pads its last batch with idle
# lanes: 100 rode as 112, 12 % of the kernel's time lost; and each chunk costs ~30 ms of archive work.
DEFAULT_CHUNK = 256


class AxisSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str | None = Field(None, description="column name in the tables (default: the first path)")
    path: str | list[str] = Field(
        description="dotted path(s) into the ride spec; several paths are tied (at least one)"
    )
    values: list[Any] = Field(min_length=1, description="the values the path(s) take in turn")

    @field_validator("path")
    @classmethod
    def _some_path(cls, v: str | list[str]) -> str | list[str]:
        paths = [v] if isinstance(v, str) else v
        if not paths:
            raise ValueError("give at least one dotted path (an axis sets one or more paths)")
        if any(not p for p in paths):
            raise ValueError("a path is a dotted path into the ride spec, not an empty string")
        return v

    @property
    def paths(self) -> tuple[str, ...]:
        return (self.path,) if isinstance(self.path, str) else tuple(self.path)

    def axis(self) -> Axis:
        return Axis(self.name or self.paths[0], self.paths, tuple(self.values))


class StudySpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="a short name for the study")
    description: str = ""
    base: RideSpec = Field(description="the ride every case starts from")
    grid: list[AxisSpec] = Field(default_factory=list, description="axes combined as a cartesian product")
    zip: list[Annotated[list[AxisSpec], Field(min_length=1)]] = Field(
        default_factory=list, description="groups of axes that advance together (each at least one axis)"
    )
    realizations: Annotated[int, Field(ge=1, le=1_000_000)] = Field(1, description="rail realizations per case")
    seed: Annotated[int, Field(ge=0)] | None = Field(
        None, description="the study's entropy (drawn and recorded if omitted)"
    )
    seeds: Literal["common", "independent"] = Field(
        "common", description="common: every case rides the same rails; independent: fresh rails per case"
    )
    chunk: Annotated[int, Field(ge=1)] = Field(DEFAULT_CHUNK, description="realizations per unit of work")
    tables: Literal["generic", "thesis"] = Field(
        "generic", description="thesis: print Tables 2a/2b/3 as the thesis did"
    )

    def axes(self) -> tuple[list[Axis], list[list[Axis]]]:
        grid = [a.axis() for a in self.grid]
        zipped = [[a.axis() for a in group] for group in self.zip]
        names = [a.name for a in grid] + [a.name for g in zipped for a in g]
        duplicate = {n for n in names if names.count(n) > 1}
        if duplicate:
            raise ValueError(f"axis names must be unique: {', '.join(sorted(duplicate))}")
        return grid, zipped


@dataclass(frozen=True)
class Chunk:
    case: int
    first_realization: int  # realization index within the case
    count: int
    spawn_offset: int  # spawn_key of realization r is (spawn_offset + r,)

    @property
    def realizations(self) -> range:
        return range(self.first_realization, self.first_realization + self.count)


@dataclass(frozen=True)
class StudyPlan:
    spec: StudySpec
    entropy: int
    cases: list[Case]
    chunks: list[Chunk]

    @property
    def n_rides(self) -> int:
        return len(self.cases) * self.spec.realizations


def base_document(spec: StudySpec) -> dict:
    """The base ride as a complete JSON document (every default filled in), one realization."""
    doc = spec.base.model_dump(mode="json")
    doc["realizations"] = 1
    doc["seed"] = None
    return doc


def plan(spec: StudySpec, *, entropy: int | None = None) -> StudyPlan:
    """Cases (validated) and chunks; deterministic given the spec and its entropy."""
    grid, zipped = spec.axes()
    cases = expand(base_document(spec), grid, zipped, validate=RideSpec.model_validate)
    root = entropy if entropy is not None else spec.seed if spec.seed is not None else secrets.randbits(64)
    chunks = []
    R = spec.realizations
    for case in cases:
        offset = case.index * R if spec.seeds == "independent" else 0
        for first in range(0, R, spec.chunk):
            chunks.append(Chunk(case.index, first, min(spec.chunk, R - first), offset))
    return StudyPlan(spec, int(root), cases, chunks)
