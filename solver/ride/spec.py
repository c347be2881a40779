"""``RideSpec``: one ride (or a batch of rail realizations of it), validated at the boundary.

A spec names the sled (an FE model to solve, or a modal model from another tool), the slippers,
the run (speed, duration, gravity, quasi-steady loads), the rail profile (``solver.rail.spec``)
and the integrator. Every number is in the model's consistent units (docs/design.md §3): for the
in-lbf-s examples, stiffness lbf/in, gap in, speed in/s, damping lbf·s/in. ``prepare`` turns a
spec into the objects the driver rides; ``run`` rides it.

Paths are resolved against ``base_dir`` (the spec file's folder for ``sledyne ride``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from solver.modal_model import ModalModel
from solver.rail.spec import ProfileSpec
from solver.ride.damping import appendix_a, realized_damping_ratios
from solver.ride.equations import QuasiSteadyLoads, RideSystem, Velocity, build_system
from solver.ride.errors import RideInputError
from solver.ride.integrators.converged import ConvergedOptions
from solver.ride.integrators.sledyne import SledyneOptions

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")


class AppendixADampingSpec(_Spec):
    """Slipper dashpots from target damping ratios, Appendix A eqs. (20)-(23)."""

    kind: Literal["appendix_a"] = "appendix_a"
    bounce_ratio: Annotated[float, Field(ge=0, lt=1)] = Field(0.03, description="ξ_z (thesis: 0.03)")
    pitch_ratio: Annotated[float, Field(ge=0, lt=1)] = Field(0.03, description="ξ_θ (thesis: 0.03)")


class CoefficientDampingSpec(_Spec):
    """Slipper dashpots given directly (force per velocity, model units)."""

    kind: Literal["coefficients"] = "coefficients"
    forward: NonNegative = Field(description="c_F of each forward slipper")
    aft: NonNegative = Field(description="c_A of each aft slipper")


class LateralSpec(_Spec):
    """Side faces gripping the railhead (the complete formulation): the gap law of §5 sideways."""

    stiffness: Positive = Field(description="k_y of each slipper's side faces")
    gap: NonNegative = Field(description="ε_y, the total side clearance (ε_y/2 each side of the railhead)")
    damping: NonNegative | None = Field(
        None, description="c_y, in contact only; default: the slipper's vertical c_s (reported as assumed)"
    )


class SlipperOverride(_Spec):
    stiffness: Positive | None = None
    gap: NonNegative | None = None
    damping: NonNegative | None = Field(None, description="c_s, overrides the damping model for this slipper")
    lateral_stiffness: NonNegative | None = Field(None, description="k_y of this slipper; 0: it does not hold sideways")
    lateral_gap: NonNegative | None = Field(None, description="ε_y of this slipper")
    lateral_damping: NonNegative | None = Field(None, description="c_y of this slipper")
    pad_width: NonNegative | None = Field(None, description="b_s of this slipper")
    friction: NonNegative | None = Field(None, description="μ of this slipper")

    def lateral_fields(self) -> list[str]:
        """The fields only the complete formulation has."""
        names = ("lateral_stiffness", "lateral_gap", "lateral_damping", "pad_width", "friction")
        return [n for n in names if getattr(self, n) is not None]


class SlippersSpec(_Spec):
    stiffness: Positive = Field(description="k of every slipper (thesis baseline 9.6e5 lbf/in)")
    gap: NonNegative = Field(description="ε, the full slipper gap (thesis 0.125 in); the half-gap ε/2 enters δ̄")
    damping: Annotated[AppendixADampingSpec | CoefficientDampingSpec, Field(discriminator="kind")] = Field(
        default_factory=AppendixADampingSpec
    )
    grids: dict[str, int] | None = Field(
        None,
        description=(
            "FE grid of each slipper support point (needed with `model`); the thesis formulation's slippers "
            "are F1, F2 (forward right, left) and A1, A2 (aft), the complete formulation takes any names"
        ),
    )
    lateral: LateralSpec | None = Field(None, description="side faces (complete formulation); none: vertical only")
    pad_width: NonNegative = Field(
        0.0, description="b_s across the railhead (complete formulation): the pad resists roll, k b_s²/4"
    )
    friction: NonNegative = Field(
        0.0,
        description=(
            "μ, Coulomb friction of the slipper faces on the railhead (complete formulation): −μ|F| along x at "
            "each slipper grid, for every contact force F"
        ),
    )
    rails: dict[str, str] | None = Field(
        None,
        description=(
            "the rail each slipper rides (complete formulation): 'right' or 'left' on a dual-rail profile, 'rail' "
            "on a monorail; default F1, A1 right and F2, A2 left, else by the sign of the slipper's y"
        ),
    )
    overrides: dict[str, SlipperOverride] = Field(default_factory=dict)
    no_sign_change: bool = Field(
        False,
        description="forbid the damper from turning the contact force round (docs/design.md §5; off for thesis fidelity)",
    )


class VelocityTableSpec(_Spec):
    times: list[NonNegative] = Field(min_length=1)
    values: list[Positive] = Field(min_length=1, description="v (model length/s), linear between times")

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.times) != len(self.values):
            raise ValueError(f"times has {len(self.times)} entries but values has {len(self.values)}")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError("times must increase")
        return self


class AeroSpec(_Spec):
    """Quasi-steady loads (docs/design.md §5, the lost Fig. 5): time tables and heights above the railhead."""

    times: list[NonNegative] = Field(default_factory=lambda: [0.0], min_length=1)
    thrust: list[Finite] | None = Field(None, description="T (forward), at height thrust_height")
    drag: list[Finite] | None = Field(None, description="D (aft), at height drag_height")
    lift: list[Finite] | None = Field(None, description="L (up), at station lift_station")
    lift_station: Finite | list[Finite] = Field(0.0, description="x_L, constant or per time")
    thrust_height: Finite = Field(0.0, description="h_T above the railhead")
    drag_height: Finite = Field(0.0, description="h_D above the railhead")
    cg_height: Finite = Field(0.0, description="h_cg above the railhead")

    @model_validator(mode="after")
    def _lengths(self):
        n = len(self.times)
        for name in ("thrust", "drag", "lift"):
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise ValueError(f"{name} has {len(v)} entries for {n} times")
        if isinstance(self.lift_station, list) and len(self.lift_station) != n:
            raise ValueError(f"lift_station has {len(self.lift_station)} entries for {n} times")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError("times must increase")
        return self

    def loads(self) -> QuasiSteadyLoads:
        n = len(self.times)

        def col(v):
            return np.zeros(n) if v is None else np.asarray(v, dtype=float)

        xl = np.full(n, self.lift_station) if not isinstance(self.lift_station, list) else np.asarray(self.lift_station)
        return QuasiSteadyLoads(
            np.asarray(self.times, float), col(self.thrust), col(self.drag), col(self.lift), xl,
            self.thrust_height, self.drag_height, self.cg_height,
        )  # fmt: skip


IntegratorSpec = Annotated[SledyneOptions | ConvergedOptions, Field(discriminator="method")]
# What SLEDYNE mode's options once carried besides its own (every document written before each
# integrator declared its options has them): they never changed a SLEDYNE ride, so they are
# checked as they always were and dropped.
_CONVERGED_ONLY = ("tolerance", "max_refinements")


def _integrator_document(value):
    """The integrator's document with its ``method`` (``sledyne`` when absent, as always)."""
    if not isinstance(value, dict):
        return value
    doc = {"method": "sledyne"} | value
    if doc["method"] == "sledyne":
        legacy = {k: doc.pop(k) for k in _CONVERGED_ONLY if k in doc}
        ConvergedOptions(**legacy)
    return doc


class HistorySpec(_Spec):
    every: Annotated[int, Field(ge=1)] = Field(
        10,
        description="integration steps per bucket of the written history: 1 = every step (full rate); N > 1 = "
        "each bucket of N steps kept as its minimum and maximum in every column (min–max decimation: "
        "the history's extremes are the ride's, bit for bit; 10 = one bucket per profile station)",
    )


class InertialSpec(_Spec):
    enabled: bool = Field(True, description="eq. (41) loads, static analysis and strain energy for each slipper's peak")


FORMULATIONS = ("thesis", "complete")


class RideSpec(_Spec):
    """One ride of a sled over a rough rail (thesis §II-V). Units: the model's."""

    formulation: Literal["thesis", "complete"] | None = Field(
        None,
        description=(
            "'thesis': the planar 1980 equations (bounce, pitch, modes on four vertical slippers); 'complete': "
            "the 3-D ride of a Craig-Bampton reduction at the slippers (sway, roll, yaw, lateral slipper loads). "
            "Default: complete for an FE `model`, thesis for a planar `modal_model`"
        ),
    )

    model: str | None = Field(
        None, description="structural model: a NASTRAN deck or native YAML/JSON (needs slippers.grids)"
    )
    modal_model: str | ModalModel | None = Field(
        None, description="a modal-model JSON file (or object) instead of `model`"
    )
    reduced_model: str | None = Field(
        None,
        description=(
            "a reduced sled from outside (complete formulation): a NASTRAN Craig-Bampton reduction punched as DMIG "
            "KAAX/MAAX (.pch, .bdf, .dmig) or the reduced-model JSON (docs/reduced-models.md); slippers.grids "
            "names its boundary grids"
        ),
    )
    modes: Annotated[int, Field(ge=0)] | list[Annotated[int, Field(ge=1)]] | None = Field(
        None,
        description="retained modes: the first k, or 1-based numbers; default 6 for a model, all for a modal model",
    )
    modal_damping: Annotated[float, Field(ge=0, lt=1)] | list[Annotated[float, Field(ge=0, lt=1)]] = Field(
        0.02, description="ξ_j of the elastic modes (C_jj = 2ξ_jω_jM_jj, eq. 39)"
    )
    slippers: SlippersSpec
    velocity: Positive | VelocityTableSpec = Field(description="downtrack speed (model length/s), constant or a table")
    duration: Positive = Field(description="t_f, s")
    start_position: NonNegative = Field(0.0, description="X̄(0), the aft slipper's track position")
    gravity: bool = True
    gravity_on_modes: bool = Field(False, description="beyond eq. (40): the weight's generalized force on the modes")
    aero: AeroSpec | None = None
    profile: ProfileSpec
    seed: Annotated[int, Field(ge=0)] | None = Field(None, description="overrides the profile's seed")
    realizations: Annotated[int, Field(ge=1)] = Field(1, description="rail realizations (an ensemble when > 1)")
    integrator: IntegratorSpec = Field(default_factory=SledyneOptions)
    initial: Literal["static", "rest"] = Field("static", description="at rest on the slippers, or at the gaps' centres")
    divergence_bound: Positive | None = Field(
        None, description="largest slipper deflection or modal displacement; default 1 ft"
    )
    history: HistorySpec = Field(default_factory=HistorySpec)
    inertial: InertialSpec = Field(default_factory=InertialSpec)

    @model_validator(mode="after")
    def _one_sled(self):
        sleds = [n for n in ("model", "modal_model", "reduced_model") if getattr(self, n) is not None]
        if len(sleds) != 1:
            raise ValueError("give exactly one of `model` (an FE model), `modal_model` and `reduced_model`")
        if self.modal_model is None and not self.slippers.grids:
            raise ValueError(f"slippers.grids: {sleds[0]} needs the grid of each slipper support point")
        if self.resolved_formulation == "complete":
            _check_complete(self)
        else:
            _check_thesis(self)
        return self

    @property
    def resolved_formulation(self) -> str:
        if self.formulation is not None:
            return self.formulation
        if self.reduced_model is not None:
            return "complete"
        return DEFAULT_FORMULATION if self.model is not None else "thesis"

    @field_validator("integrator", mode="before")
    @classmethod
    def _integrator(cls, v):
        return _integrator_document(v)

    @field_validator("modes")
    @classmethod
    def _unique(cls, v):
        if isinstance(v, list) and len(set(v)) != len(v):
            raise ValueError(f"mode numbers repeat: {v}")
        return v


DEFAULT_FORMULATION = "complete"  # for an FE model; a planar modal model rides the thesis formulation
THESIS_SLIPPERS = ("F1", "F2", "A1", "A2")


def _check_thesis(spec: RideSpec) -> None:
    """The planar equations' limits, named by field (the complete formulation lifts them)."""
    if spec.reduced_model is not None:
        raise ValueError("reduced_model: a Craig-Bampton reduction rides the complete formulation")
    sl = spec.slippers
    planar = "the thesis formulation is planar (vertical slippers only); use formulation: complete"
    if sl.lateral is not None:
        raise ValueError(f"slippers.lateral: {planar}")
    if sl.pad_width:
        raise ValueError(f"slippers.pad_width: {planar}")
    if sl.friction:
        raise ValueError(f"slippers.friction: {planar}")
    if sl.rails is not None:
        raise ValueError(f"slippers.rails: {planar}")
    for name, ov in sl.overrides.items():
        if ov.lateral_fields():
            raise ValueError(f"slippers.overrides.{name}.{ov.lateral_fields()[0]}: {planar}")
    for where, names in (("slippers.grids", sl.grids or {}), ("slippers.overrides", sl.overrides)):
        odd = sorted(set(names) - set(THESIS_SLIPPERS))
        if odd:
            raise ValueError(f"{where}: the thesis formulation's slippers are {list(THESIS_SLIPPERS)}, not {odd}")


def _check_complete(spec: RideSpec) -> None:
    """What the complete formulation does not do (yet), refused at the boundary with the field named."""
    if spec.modal_model is not None:
        raise ValueError(
            "formulation: the complete formulation reduces an FE model at its slippers; a planar modal model "
            "carries no lateral or roll data (give `model`, or formulation: thesis)"
        )
    if isinstance(spec.modes, list):
        raise ValueError(
            "modes: the complete formulation keeps the first k fixed-interface modes; give a count (or formulation: thesis)"
        )
    if spec.gravity_on_modes:
        raise ValueError(
            "gravity_on_modes: the complete formulation always loads every coordinate with the weight (the option is formulation: thesis's)"
        )
    if spec.slippers.no_sign_change:
        raise ValueError("slippers.no_sign_change: not in the complete formulation yet (formulation: thesis has it)")
    for name in spec.slippers.overrides:
        if name not in spec.slippers.grids:
            raise ValueError(
                f"slippers.overrides.{name}: no such slipper (slippers.grids has {list(spec.slippers.grids)})"
            )
    rails = spec.slippers.rails or {}
    for name, rail in rails.items():
        if name not in spec.slippers.grids:
            raise ValueError(f"slippers.rails.{name}: no such slipper (slippers.grids has {list(spec.slippers.grids)})")
        if rail not in ("right", "left", "rail"):
            raise ValueError(f"slippers.rails.{name}: {rail!r} is not a rail ('right', 'left' or 'rail')")


# ---------------------------------------------------------------- from a spec to a ride


@dataclass
class PreparedRide:
    spec: RideSpec
    modal: ModalModel
    system: RideSystem
    profile: object  # RailProfile
    velocity: Velocity
    structural_model: object | None = None  # StructuralModel when the spec names one
    slipper_grids: dict[str, int] | None = None
    notes: list[str] = field(default_factory=list)

    def ride_kwargs(self) -> dict:
        s = self.spec
        return dict(
            velocity=self.velocity,
            duration=s.duration,
            integrator=s.integrator,
            initial=s.initial,
            divergence_bound=s.divergence_bound,
        )


def _path(p: str, base_dir: Path) -> Path:
    q = Path(p)
    return q if q.is_absolute() else base_dir / q


def load_modal(spec: RideSpec, base_dir: Path) -> tuple[ModalModel, object | None, dict | None]:
    """The modal model: built from the FE model (with the slipper restraints), or read."""
    if spec.modal_model is not None:
        if isinstance(spec.modal_model, ModalModel):
            return spec.modal_model, None, None
        path = _path(spec.modal_model, base_dir)
        if not path.exists():
            raise RideInputError("modal_model", f"no such file: {path}")
        try:
            return ModalModel.model_validate_json(path.read_text()), None, None
        except ValueError as exc:
            raise RideInputError("modal_model", f"{path}: {exc}") from None
    from solver.fe.errors import ModelError
    from solver.fe.model_cache import model_and_modes

    path = _path(spec.model, base_dir)
    if not path.exists():
        raise RideInputError("model", f"no such file: {path}")
    n = spec.modes if isinstance(spec.modes, int) else (max(spec.modes) if spec.modes else 6)
    grids = dict(spec.slippers.grids)
    try:
        model, modal = model_and_modes(path.resolve(), tuple(sorted(grids.items())), max(n, 1))
    except ModelError as exc:
        raise RideInputError("model", str(exc)) from None
    return modal, model, grids


def slipper_tables(spec: RideSpec, modal: ModalModel, mass: float, inertia: float, x_cg: float):
    """Per-slipper (k, ε, c) from the spec: common values, the damping model, then overrides."""
    names = [s.name for s in modal.slippers]
    for name in spec.slippers.overrides:
        if name not in names:
            raise RideInputError(f"slippers.overrides.{name}", f"the model has no slipper {name} (it has {names})")
    ov = spec.slippers.overrides
    k = {n: (ov[n].stiffness if n in ov and ov[n].stiffness is not None else spec.slippers.stiffness) for n in names}
    gap = {n: (ov[n].gap if n in ov and ov[n].gap is not None else spec.slippers.gap) for n in names}
    d = spec.slippers.damping
    fwd = [s for s in modal.slippers if s.name.startswith("F")]
    aft = [s for s in modal.slippers if s.name.startswith("A")]
    if isinstance(d, CoefficientDampingSpec):
        c = {s.name: (d.forward if s.name.startswith("F") else d.aft) for s in modal.slippers}
    else:
        if not fwd or not aft:
            raise RideInputError("slippers.damping", "Appendix A needs forward and aft slippers; give coefficients")
        coef = appendix_a(
            mass=mass,
            inertia=inertia,
            k_forward=float(np.mean([k[s.name] for s in fwd])),
            k_aft=float(np.mean([k[s.name] for s in aft])),
            lever_forward=float(np.mean([s.x for s in fwd])) - x_cg,
            lever_aft=x_cg - float(np.mean([s.x for s in aft])),
            xi_bounce=d.bounce_ratio,
            xi_pitch=d.pitch_ratio,
        )
        c = {s.name: (coef.forward if s.name.startswith("F") else coef.aft) for s in modal.slippers}
    for n in names:
        if n in ov and ov[n].damping is not None:
            c[n] = ov[n].damping
    return k, gap, c


def spec_velocity(spec: RideSpec) -> Velocity:
    """X̄(t) and v(t) of the run: constant, or the table's straight lines, from ``start_position``."""
    if isinstance(spec.velocity, VelocityTableSpec):
        return Velocity(np.asarray(spec.velocity.times, float), np.asarray(spec.velocity.values, float),
                        spec.start_position)  # fmt: skip
    return Velocity.constant(spec.velocity, spec.start_position)


def spec_profile(spec: RideSpec, velocity: Velocity, units, ahead: float, first_realization: int | None, buffer=None):
    """The rail profile the run needs (eqs. 42-43), ``ahead`` = ℓ the forward slippers' lead;
    ``buffer``: a ``HeightsBuffer`` to build its heights in (else a new array)."""
    from solver.rail.spec import build_profile

    travel = float(velocity.position(spec.duration) - velocity.position(0.0)) + spec.start_position
    try:
        if isinstance(spec.velocity, VelocityTableSpec) or spec.start_position:
            return build_profile(spec.profile, units=units, slipper_offset_forward=ahead, travel=travel,
                                 n_realizations=spec.realizations, seed=spec.seed,
                                 first_realization=first_realization, buffer=buffer)  # fmt: skip
        return build_profile(spec.profile, velocity=spec.velocity, duration=spec.duration, units=units,
                             slipper_offset_forward=ahead, n_realizations=spec.realizations, seed=spec.seed,
                             first_realization=first_realization, buffer=buffer)  # fmt: skip
    except ValueError as exc:
        raise RideInputError("profile", str(exc)) from None


def prepare(
    spec: RideSpec | dict, base_dir: str | Path = ".", *, first_realization: int | None = None, heights_buffer=None
) -> PreparedRide:
    """Everything ``simulate`` needs, validated (errors name the field).

    ``first_realization``: the profile's realizations are first … first + n − 1 of the seed's
    spawned children, so a study can ride one chunk of an ensemble at a time; ``heights_buffer``:
    a ``solver.rail.profile.HeightsBuffer`` the profile's heights are built in (a worker's)."""
    from solver.units import unit_system

    spec = spec if isinstance(spec, RideSpec) else RideSpec.model_validate(spec)
    if spec.resolved_formulation != "thesis":
        raise RideInputError("formulation", "the planar ride prepares formulation: thesis only (the complete "
                             "formulation is prepared by solver.ride.formulation.prepare_ride)")  # fmt: skip
    base_dir = Path(base_dir)
    modal, model, grids = load_modal(spec, base_dir)
    m = modal.m
    mass = float(m.sum())
    x_cg = float((m * modal.x).sum() / mass)
    inertia = float((m * (modal.x - x_cg) ** 2).sum())
    k, gap, c = slipper_tables(spec, modal, mass, inertia, x_cg)
    modes = spec.modes
    system = build_system(
        modal,
        slipper_stiffness=k,
        slipper_gap=gap,
        slipper_damping=c,
        modes=modes,
        modal_damping=spec.modal_damping,
        gravity=spec.gravity,
        loads=spec.aero.loads() if spec.aero else None,
        gravity_on_modes=spec.gravity_on_modes,
        no_sign_change=spec.slippers.no_sign_change,
    )
    velocity = spec_velocity(spec)
    ahead = max(s.offset for s in system.slippers)
    profile = spec_profile(spec, velocity, unit_system(modal.units), ahead, first_realization, heights_buffer)
    notes = list(profile.notes)
    levers = [s.lever for s in system.slippers]
    zb, zp = realized_damping_ratios(mass=mass, inertia=inertia, levers=levers,
                                     stiffness=[s.stiffness for s in system.slippers],
                                     damping=[s.damping for s in system.slippers])  # fmt: skip
    notes.append(
        f"slipper damping gives the rigid sled ζ = {zb:.4g} in bounce and {zp:.4g} in pitch (all slippers in contact)"
    )
    return PreparedRide(spec, modal, system, profile, velocity, model, grids, notes)
