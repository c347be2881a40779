"""One realization of a study, ridden again alone: the one ``replay`` the API and the viewer share.

A study's chunks keep only peak arrays (thousands of rides × tens of thousands of steps of history
would be most of the archive and almost never looked at). Any single realization can be re-ridden
alone with bit-identical numbers — its rails come from the study's entropy and the realization's
own spawn key (tests/test_study_*) — so its histories and inertial load cases are made when asked
for: ``locate`` finds the run that rode it and the case's ride document, ``replay`` rides it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from archive.inputs import run_input
from archive.records import RunRecord
from archive.store import Archive


@dataclass(frozen=True)
class Realization:
    """Where a realization sits in the archive and what it takes to ride it again."""

    study_id: int
    case: int
    realization: int
    run: RunRecord  # the run whose chunk holds the realization (look at its status before trusting it)
    spawn: int  # the realization's SeedSequence spawn key (last entry)
    ride: dict  # the case's ride document (model by archive reference)

    @property
    def entropy(self) -> int:
        return int(self.run.seed_entropy)


@dataclass(frozen=True)
class Replayed:
    prepared: object  # solver.ride.spec.PreparedRide, or spatial.prepare.PreparedSpatialRide (complete)
    result: object  # solver.ride.results.RideResult, or spatial.results.SpatialRide; .history when asked for


def locate(archive: Archive, study_id: int, case: int, realization: int) -> Realization | None:
    """The run of ``study_id`` whose chunk rode this realization of this case; None when it has none."""
    for member in archive.study_runs(study_id):
        if member.case_index != case:
            continue
        chunk = run_input(member.run.inputs, "chunk")
        first, count = chunk["first_realization"], chunk["count"]
        if first <= realization < first + count:
            ride = run_input(member.run.inputs, "ride")
            return Realization(study_id, case, realization, member.run, chunk["spawn_offset"] + realization, ride)
    return None


def replay(document: dict, entropy: int, spawn: int, *, history_every: int, base_dir: str | Path = ".") -> Replayed:
    """Ride realization ``spawn`` of the study seeded by ``entropy`` alone. ``document`` is the case's
    ride document with its model as a local file (``archive.materialize.ride_document``); a
    diverging ride raises ``solver.ride.errors.RideDivergenceError``."""
    from solver.ride.formulation import is_spatial, prepare_ride
    from solver.ride.spec import RideSpec

    spec = RideSpec.model_validate(dict(document, realizations=1, seed=entropy))
    prepared = prepare_ride(spec, base_dir, first_realization=spawn)
    if is_spatial(prepared):
        from solver.ride.spatial.results import SpatialRide
        from solver.ride.spatial.ride import ride as ride_3d

        ens, history = ride_3d(prepared.system, prepared.profile, history_every=history_every, **prepared.ride_kwargs())
        return Replayed(prepared, SpatialRide(prepared.system, ens, history))
    from solver.ride.driver import ride

    result = ride(prepared.system, prepared.profile, history_every=history_every, **prepared.ride_kwargs())
    return Replayed(prepared, result)


def prepare_realizations(document: dict, entropy: int, first_spawn: int, count: int, base_dir: str | Path = "."):
    """The case's ride prepared for ``count`` consecutive realizations from spawn key ``first_spawn``
    (a study chunk's): realization i has the rails ``replay(document, entropy, first_spawn + i)`` rides."""
    from solver.ride.formulation import prepare_ride
    from solver.ride.spec import RideSpec

    spec = RideSpec.model_validate(dict(document, realizations=count, seed=entropy))
    return prepare_ride(spec, base_dir, first_realization=first_spawn)
