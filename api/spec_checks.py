"""What a study submitted over HTTP may name, and how big it may be.

A client must never depend on the server's file system: the sled is named by the content hash of an
uploaded model (``model: archive:<sha256>`` for a structural model or deck, ``modal_model:
archive:<sha256>`` or an inline modal model), a measured rail profile comes as inline ``rows``, never
as a ``path``. This holds for the base ride and for every value an axis gives those fields, so the
checks run on every expanded case. Before expansion, the case and chunk counts are bounded (a grid
of a few axes can multiply to millions of cases).

After the references, what only the model can tell is checked as a worker would find it
(``check_sleds``: each distinct sled analysed once — its slippers' grids, its modes), then stated
physical ranges in the model's units (``check_physical``: speed, rail heights, via ``solver.units``)
and the study's cost against the ``SLEDYNE_MAX_*`` limits of ``api.settings`` (``check_cost``: steps
of a ride, a chunk's rails, a ride's history, steps × DOF × realizations of the study). Each refusal
is a 422 naming the field (the axis, when an axis sets it) and the limit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from api.problems import FieldError, invalid, invalid_field
from api.settings import ApiSettings
from archive.references import MODEL_FIELDS, MODEL_REF, MODEL_REF_PATTERN, referenced_hash
from archive.store import Archive, NotFoundError
from archive.visibility import sees_model
from solver.ride.spec import RideSpec
from solver.study.spec import StudySpec


def check_size(spec: StudySpec, settings: ApiSettings) -> None:
    """422 when the study would expand to more cases or chunks than the service accepts."""
    n_cases = math.prod(len(a.values) for a in spec.grid)
    for group in spec.zip:
        if group:
            n_cases *= len(group[0].values)
    if n_cases > settings.max_cases:
        raise invalid_field("grid", f"the axes make {n_cases} cases; at most {settings.max_cases} are accepted")
    n_runs = n_cases * math.ceil(spec.realizations / spec.chunk)
    if n_runs > settings.max_runs:
        raise invalid_field(
            "chunk",
            f"{n_cases} cases × {spec.realizations} realizations in chunks of {spec.chunk} make {n_runs} chunks; "
            f"at most {settings.max_runs} are accepted (raise chunk)",
        )


def check_references(
    archive: Archive, case_documents: list[dict], axis_of: dict[str, str], *, reader: str | None = None
) -> None:
    """422 for any case that names a server file or a model the archive does not hold — or holds
    out of ``reader``'s sight (``archive.visibility``; None: every model), said the same way.

    ``axis_of`` maps a ride field to the axis that sets it (to name the axis rather than the base)."""
    errors: list[FieldError] = []
    known: dict[str, str | None] = {}
    for index, doc in enumerate(case_documents):
        for name in MODEL_FIELDS:
            value = doc.get(name)
            if not isinstance(value, str):
                continue
            where = axis_of.get(name, f"base.{name}")
            problem = known.get(value, "")
            if problem == "":
                problem = known[value] = _reference_problem(archive, value, name, reader)
            if problem:
                errors.append(FieldError(field=where, pointer=_pointer(where), detail=f"case {index}: {problem}"))
        if doc.get("reduced_model") is not None:
            where = axis_of.get("reduced_model", "base.reduced_model")
            errors.append(FieldError(field=where, pointer=_pointer(where), detail=(
                f"case {index}: a reduced model from outside (DMIG or JSON) is ridden by the command line "
                "(sledyne ride); the service takes FE models (upload the deck and name it as model)")))  # fmt: skip
        profile = doc.get("profile")
        if isinstance(profile, dict) and profile.get("path") is not None:
            where = axis_of.get("profile", "base.profile.path")
            errors.append(
                FieldError(
                    field=where,
                    pointer=_pointer(where),
                    detail=f"case {index}: a measured profile comes as inline rows over HTTP, not a server path",
                )
            )
        if len(errors) >= 10:
            break
    if errors:
        unique: dict[tuple[str, str], FieldError] = {}
        for e in errors:  # one error per field and problem, naming the first case that has it
            unique.setdefault((e.field, e.detail.split(": ", 1)[-1]), e)
        raise invalid(list(unique.values()), title="Invalid study spec")


def _reference_problem(archive: Archive, value: str, name: str, reader: str | None) -> str | None:
    if not MODEL_REF_PATTERN.match(value):
        return (
            f"{value!r} is not an archived model; upload the model (POST /api/v1/models) and name it "
            f"as {MODEL_REF}<its sha256>"
        )
    try:
        record = archive.get_model(referenced_hash(value))
    except NotFoundError:
        record = None
    if record is None or not sees_model(archive, record, reader):
        return f"no uploaded model {referenced_hash(value)}"
    from api.documents import model_kind
    from archive.identity import parse_document

    kind = (
        "structural"
        if record.format == "bdf"
        else model_kind(record.format, parse_document(record.document, record.format))
    )
    wanted = "modal" if name == "modal_model" else "structural"
    if kind != wanted:
        return (
            f"model {record.content_hash} is a {kind} model; name it as {'modal_model' if kind == 'modal' else 'model'}"
        )
    return None


def axis_fields(spec: StudySpec) -> dict[str, str]:
    """Ride fields set by an axis → the axis's location in the spec (grid.0, zip.1.0)."""
    out = {}
    for i, axis in enumerate(spec.grid):
        for path in axis.paths:
            out.setdefault(path.split(".")[0], f"grid.{i}.values")
    for g, group in enumerate(spec.zip):
        for i, axis in enumerate(group):
            for path in axis.paths:
                out.setdefault(path.split(".")[0], f"zip.{g}.{i}.values")
    return out


def _pointer(field: str) -> str:
    from api.problems import pointer

    return pointer(field.split("."))


# --- what needs the model: its grids and modes, the sled's units and degrees of freedom ------------


@dataclass(frozen=True)
class Sled:
    """What the cost estimate needs of a case's sled, known once its model has been analysed."""

    units: str
    dof: int  # degrees of freedom of the ride's equations
    slippers: int


def _where(spec: StudySpec, field: str) -> str:
    """The spec location of a ride field: the axis that sets it (or a part of it), else the base."""
    parts = field.split(".")
    for prefix, axes in [("grid", [(str(i), a) for i, a in enumerate(spec.grid)])] + [
        ("zip", [(f"{g}.{i}", a) for i, a in enumerate(group)]) for g, group in enumerate(spec.zip)
    ]:
        for index, axis in axes:
            for path in axis.paths:
                p = path.split(".")
                n = min(len(p), len(parts))
                if all(a == b or a == "*" or b == "*" for a, b in zip(p[:n], parts[:n], strict=True)):
                    return f"{prefix}.{index}.values" if prefix == "grid" else f"zip.{index}.values"
    return f"base.{field}"


def _error(spec: StudySpec, field: str, detail: str, case: int | None = None) -> FieldError:
    where = _where(spec, field)
    prefix = f"case {case}: " if case is not None and where != f"base.{field}" else ""
    return FieldError(field=where, pointer=_pointer(where), detail=prefix + detail)


def _raise(errors: list[FieldError]) -> None:
    if errors:
        unique = {(e.field, e.detail.split(": ", 1)[-1]): e for e in errors}
        raise invalid(list(unique.values()), title="Invalid study spec")


def _requested_modes(ride: RideSpec) -> int | None:
    if ride.modes is None:
        return None
    return ride.modes if isinstance(ride.modes, int) else max(ride.modes)


def check_unit_free_bounds(spec: StudySpec, rides: list[RideSpec], settings: ApiSettings) -> None:
    """Bounds that need no model: the modes asked for, the quasi-steady loads (model force unit)."""
    errors: list[FieldError] = []
    for index, ride in enumerate(rides):
        n = _requested_modes(ride)
        if n is not None and n > settings.max_modes:
            errors.append(_error(spec, "modes", f"{n} modes asked for; at most {settings.max_modes} are accepted "
                                 "(SLEDYNE_MAX_MODES)", index))  # fmt: skip
        if ride.aero is not None:
            for name in ("thrust", "drag", "lift"):
                values = getattr(ride.aero, name) or []
                big = [v for v in values if abs(v) > settings.max_load]
                if big:
                    errors.append(_error(spec, f"aero.{name}", f"|{name}| = {abs(big[0]):.3g} is beyond "
                                         f"{settings.max_load:.3g} in the model's force unit (SLEDYNE_MAX_LOAD)",
                                         index))  # fmt: skip
        if len(errors) >= 10:
            break
    _raise(errors)


def check_sleds(archive: Archive, spec: StudySpec, rides: list[RideSpec], case_documents: list[dict]) -> list[Sled]:
    """Analyse each distinct sled of the study as a worker would (its model read, its slippers'
    grids looked up, its modes extracted), so that a grid the model does not have or more modes
    than it can give is a 422 now, naming the field, not a failed study later."""
    from archive.materialize import ride_document

    sleds: list[Sled] = []
    known: dict[str, Sled | FieldError] = {}
    errors: list[FieldError] = []
    for index, (ride, doc) in enumerate(zip(rides, case_documents, strict=True)):
        key = _sled_key(ride, doc)
        if key not in known:
            try:
                local = RideSpec.model_validate(ride_document(archive, doc))
                known[key] = _analyse(local)
            except _SledError as exc:
                known[key] = _error(spec, exc.field, exc.reason, index)
        got = known[key]
        if isinstance(got, FieldError):
            errors.append(got)
            if len(errors) >= 10:
                break
        else:
            sleds.append(got)
    _raise(errors)
    return sleds


class _SledError(Exception):
    def __init__(self, field: str, reason: str):
        super().__init__(f"{field}: {reason}")
        self.field, self.reason = field, reason


def _sled_key(ride: RideSpec, doc: dict) -> str:
    from solver.study.expand import canonical_json

    part = {k: doc.get(k) for k in ("formulation", "model", "modal_model", "modes")}
    part["resolved"] = ride.resolved_formulation
    part["slippers"] = {k: v for k, v in doc.get("slippers", {}).items() if k not in ("damping", "overrides")}
    return canonical_json(part)


def _analyse(ride: RideSpec) -> Sled:
    from solver.fe.errors import ModelError
    from solver.ride.errors import RideInputError

    grids = dict(ride.slippers.grids or {})
    try:
        if ride.modal_model is not None:
            from solver.ride.equations import retained
            from solver.ride.spec import load_modal

            modal, _, _ = load_modal(ride, ".")
            return Sled(modal.units, 2 + len(retained(modal, ride.modes)), len(modal.slippers))
        model = _structural_model(ride.model)
        for name, grid in grids.items():
            if grid not in model.grid_index:
                raise _SledError(f"slippers.grids.{name}", f"grid {grid} is not in the model (slipper {name})")
        complete = ride.resolved_formulation == "complete"
        _check_mode_capacity(ride, grids, complete)
        if complete:
            from solver.ride.spatial.prepare import spatial_sled

            system, _, _ = spatial_sled(ride)
            return Sled(system.units, len(system.coordinates), len(grids))
        from solver.ride.equations import retained
        from solver.ride.spec import load_modal

        modal, _, _ = load_modal(ride, ".")
        return Sled(modal.units, 2 + len(retained(modal, ride.modes)), len(modal.slippers))
    except RideInputError as exc:
        raise _SledError(exc.field, exc.reason) from None
    except ModelError as exc:
        raise _SledError("model", str(exc)) from None
    except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:  # ARPACK's, scipy's
        raise _SledError("modes", f"the model's modes could not be extracted: {exc}") from None


def _structural_model(path: str):
    """The FE model, read once per content in this process (shared with the rides: ``solver.fe.model_cache``)."""
    from solver.fe.model_cache import fe_model

    return fe_model(Path(path).resolve())


@functools.lru_cache(maxsize=64)
def _mass_capacity(path: str, mtime_ns: int, held: tuple[tuple[int, str], ...]) -> int:
    """Free degrees of freedom with mass of the model (file and version) held at ``held``'s grids.
    Cached: it is the same answer for every case and every submission on the same archived model, and
    assembling the model for it was half a submission's time (70 ms a case under the profiler)."""
    from solver.fe.assembly import assemble
    from solver.fe.constraints import build_constraints

    model = _structural_model(path)
    system = assemble(model)
    cons = build_constraints(model, system.K, system.M, spc_set=model.case.spc, extra=dict(held))
    mass = cons.reduce(system.M)
    return min(mass.shape[0], int(np.count_nonzero(mass.diagonal() > 0)))


def _check_mode_capacity(ride: RideSpec, grids: dict[str, int], complete: bool) -> None:
    """More modes than the sled has free, massive degrees of freedom on its slippers is an error
    the eigensolver reports obscurely (ARPACK -9999); name the field instead."""
    from solver.fe.modal_model import slipper_constraints

    if complete:
        from solver.fe.craig_bampton import MAX_UNRESTRAINED_RIGID, _held
        from solver.ride.spatial.prepare import DEFAULT_MODES, _boundary, _provisional_laws

        laws, _ = _provisional_laws(ride, grids)
        held, asked = _held(_boundary(laws)), (ride.modes if ride.modes is not None else DEFAULT_MODES)
        wanted, extra = asked + MAX_UNRESTRAINED_RIGID, f" (and up to {MAX_UNRESTRAINED_RIGID} rigid motions)"
    else:
        held, asked = slipper_constraints(grids), _requested_modes(ride) or 6
        wanted, extra = asked, ""
    p = Path(ride.model)
    capacity = _mass_capacity(str(p.resolve()), p.stat().st_mtime_ns, tuple(sorted(held.items())))
    if wanted >= capacity:
        raise _SledError("modes", f"{asked} modes asked for{extra}, but the model held at its slippers has "
                         f"{capacity} free degrees of freedom with mass: ask for fewer than {capacity - wanted + asked}")  # fmt: skip


# --- the study's cost ------------------------------------------------------------------------------

_THESIS_SPEED_FT_S = 2000.0  # the thesis ride (v = 2000 ft/s, t_f = 2.001 s, 10 steps a station): the
_THESIS_DURATION_S = 2.001  # reference that picks which field of an over-long ride to name
_THESIS_STEPS_PER_STATION = 10.0


@dataclass(frozen=True)
class RideCost:
    steps: int  # integration steps of one ride, all refinement levels
    stations: int
    tracks: int
    factors: dict[str, float]  # ride field → how far past the thesis ride it drives the steps


def ride_cost(ride: RideSpec, units: str) -> RideCost:
    """Integration steps and profile stations of one ride, from the spec as the solver sizes them
    (eqs. 42-43 and h = Δ / (steps_per_station · v_max)); the forward slippers' lead is left out."""
    from solver.rail.spec import run_grid
    from solver.ride.spec import VelocityTableSpec, spec_velocity
    from solver.units import unit_system

    u = unit_system(units)
    velocity = spec_velocity(ride)
    v_max = velocity.maximum
    travel = float(velocity.position(ride.duration) - velocity.position(0.0)) + ride.start_position
    table = isinstance(ride.velocity, VelocityTableSpec) or ride.start_position
    grid = run_grid(
        velocity=None if table else ride.velocity, duration=None if table else ride.duration, units=u,
        slipper_offset_forward=0.0, stations=None, travel=travel if table else None,
        spacing=getattr(ride.profile, "spacing", None),
    )  # fmt: skip
    sps = ride.integrator.steps_per_station
    h = grid.spacing / (sps * v_max)
    steps = max(1, math.ceil(ride.duration / h - 1e-9))
    levels = 1
    if ride.integrator.method == "converged":
        levels = 2 ** (ride.integrator.max_refinements + 1) - 1  # every level's step halved
    thesis_speed = _THESIS_SPEED_FT_S * u.length_per_foot
    default_spacing = u.length_per_foot / 1.2
    factors = {
        "duration": ride.duration / _THESIS_DURATION_S,
        "velocity": v_max / thesis_speed,
        "integrator.steps_per_station": sps / _THESIS_STEPS_PER_STATION,
        "profile.spacing": default_spacing / grid.spacing if getattr(ride.profile, "spacing", None) else 0.0,
        "integrator.max_refinements": float(levels),
    }
    return RideCost(steps * levels, grid.n_stations, _tracks(ride.profile), factors)


def _tracks(profile) -> int:
    if profile.kind == "montecarlo":
        return len(profile.tracks)
    rails = 1 if profile.rails == "monorail" else 2
    aligned = profile.kind == "measured" or getattr(profile, "alignment", None) is not None
    return rails * (2 if aligned else 1)


def _driver(cost: RideCost) -> str:
    """The field that drives the steps the most past the thesis ride's."""
    return max(cost.factors, key=lambda k: cost.factors[k])


def check_physical(spec: StudySpec, rides: list[RideSpec], sleds: list[Sled], settings: ApiSettings) -> None:
    """Speeds and rail heights within stated physical bounds, in the model's units (``solver.units``)."""
    from solver.units import unit_system

    errors: list[FieldError] = []
    for index, (ride, sled) in enumerate(zip(rides, sleds, strict=True)):
        u = unit_system(sled.units)
        v_bound = settings.max_velocity_m_s / u.metres_per_length
        v = max(ride.velocity.values) if hasattr(ride.velocity, "values") else ride.velocity
        if v > v_bound:
            errors.append(_error(spec, "velocity", f"{v:.6g} {u.length}/s is beyond {v_bound:.6g} {u.length}/s "
                                 f"({settings.max_velocity_m_s:g} m/s, SLEDYNE_MAX_VELOCITY_M_S)", index))  # fmt: skip
        h_bound = settings.max_roughness_m / u.metres_per_length
        profile = ride.profile
        heights = []
        if getattr(profile, "vmax", None) is not None:
            heights.append(("profile.vmax", profile.vmax))
        if profile.kind == "measured" and profile.rows:
            heights.append(("profile.rows", max(abs(x) for row in profile.rows for x in row[1:])))
        for field, value in heights:
            if value > h_bound:
                errors.append(_error(spec, field, f"{value:.6g} {u.length} is beyond {h_bound:.6g} {u.length} "
                                     f"({settings.max_roughness_m:g} m, SLEDYNE_MAX_ROUGHNESS_M)", index))  # fmt: skip
        if len(errors) >= 10:
            break
    _raise(errors)


def check_cost(spec: StudySpec, rides: list[RideSpec], sleds: list[Sled], settings: ApiSettings) -> None:
    """422 when a ride, a chunk, a history or the whole study would take more than the service gives."""
    errors: list[FieldError] = []
    work = 0.0
    per_chunk = min(spec.chunk, spec.realizations)
    for index, (ride, sled) in enumerate(zip(rides, sleds, strict=True)):
        cost = ride_cost(ride, sled.units)
        if cost.steps > settings.max_ride_steps:
            errors.append(_error(spec, _driver(cost), (
                f"one ride takes {cost.steps:.4g} integration steps (t_f · steps_per_station · v_max / Δ"
                f"{' × refinement levels' if cost.factors['integrator.max_refinements'] > 1 else ''}); at most "
                f"{settings.max_ride_steps} are accepted (SLEDYNE_MAX_RIDE_STEPS)"), index))  # fmt: skip
            continue
        rails = cost.stations * cost.tracks * per_chunk * 8
        if rails > settings.max_chunk_bytes:
            field = "chunk" if per_chunk > 1 else _driver(cost)
            where = "chunk" if field == "chunk" else None
            detail = (f"a chunk's rails take {rails / 2**30:.3g} GiB ({cost.stations} stations × {cost.tracks} "
                      f"tracks × {per_chunk} realizations × 8 B); at most {settings.max_chunk_bytes / 2**30:.3g} GiB "
                      "(SLEDYNE_MAX_CHUNK_BYTES)")  # fmt: skip
            errors.append(FieldError(field=where, pointer=_pointer(where), detail=detail) if where
                          else _error(spec, field, detail, index))  # fmt: skip
            continue
        every = ride.history.every
        rows = math.ceil(cost.steps / every) * (2 if every > 1 else 1)
        history = rows * (1 + 3 * sled.dof + 4 * sled.slippers) * 8
        if history > settings.max_history_bytes:
            errors.append(_error(spec, "history.every", (
                f"one ride's history takes about {history / 2**30:.3g} GiB ({rows} rows of {sled.dof} degrees "
                f"of freedom and {sled.slippers} slippers); at most {settings.max_history_bytes / 2**30:.3g} GiB "
                "(SLEDYNE_MAX_HISTORY_BYTES): raise history.every"), index))  # fmt: skip
            continue
        work += float(cost.steps) * sled.dof * spec.realizations
        if len(errors) >= 10:
            break
    _raise(errors)
    if work > settings.max_study_work:
        raise invalid_field("realizations", (
            f"the study takes {work:.3g} steps × degrees of freedom × realizations over its {len(rides)} cases; "
            f"at most {settings.max_study_work:.3g} are accepted (SLEDYNE_MAX_STUDY_WORK): fewer realizations, "
            "cases or a shorter ride"), title="Invalid study spec")  # fmt: skip
