"""Which equations ride a spec: ``formulation: thesis`` (the planar 1980 ride) or ``complete`` (3-D).

``prepare_ride`` and ``run`` are the one place that chooses; everything downstream is handed the
prepared ride of its formulation (``PreparedRide`` or ``PreparedSpatialRide``) and asks it.
"""

from __future__ import annotations

from pathlib import Path

from solver.ride.spec import RideSpec, prepare


def is_spatial(prepared) -> bool:
    return prepared.spec.resolved_formulation == "complete"


def prepare_ride(
    spec: RideSpec | dict, base_dir: str | Path = ".", *, first_realization: int | None = None, heights_buffer=None
):
    """The prepared ride of the spec's formulation (errors name the field); ``heights_buffer``: a
    ``solver.rail.profile.HeightsBuffer`` to build the rails in, lent by a worker riding chunk after chunk."""
    spec = spec if isinstance(spec, RideSpec) else RideSpec.model_validate(spec)
    if spec.resolved_formulation == "complete":
        from solver.ride.spatial.prepare import prepare_spatial

        return prepare_spatial(spec, base_dir, first_realization=first_realization, heights_buffer=heights_buffer)
    return prepare(spec, base_dir, first_realization=first_realization, heights_buffer=heights_buffer)


def run(spec: RideSpec | dict, base_dir: str | Path = ".", *, history: bool = True, threads: int | None = None):
    """Ride a spec: (prepared, one ride with histories) for one realization, else (prepared, ensemble).

    A single ride's history is recorded at every step (full rate); ``solver.ride.decimate`` thins
    it to the spec's ``history.every`` where it is written or drawn. The planar ride returns a ``RideResult`` or an ``EnsembleResult``; the 3-D ride a
    ``(SpatialEnsembleResult, SpatialHistory | None)`` pair or a ``SpatialEnsembleResult``."""
    prep = prepare_ride(spec, base_dir)
    kw = prep.ride_kwargs()
    single = prep.spec.realizations == 1
    every = 1 if history and single else 0
    if is_spatial(prep):
        from solver.ride.spatial.ride import ride, simulate

        if single:  # always with histories: the cg's motion is summarized from them
            return prep, ride(prep.system, prep.profile, history_every=1, **kw)
        return prep, simulate(prep.system, prep.profile, threads=threads, **kw)[0]
    from solver.ride.driver import ride, simulate

    if single:
        return prep, ride(prep.system, prep.profile, history_every=every, **kw)
    return prep, simulate(prep.system, prep.profile, threads=threads, **kw)[0]
