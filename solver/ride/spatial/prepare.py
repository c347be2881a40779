"""From a ride spec to the 3-D ride (``formulation: complete``): reduction, slipper laws, rails, profile.

The FE model is reduced at the slippers (``solver.fe.craig_bampton``) once per file version and
boundary, since a study rides the same sled case after case. Each slipper gets the vertical gap law
of the spec (common values, the damping model, then its overrides) and, with ``slippers.lateral``,
a lateral one; it rides the rail ``slippers.rails`` names, else F1/A1 right and F2/A2 left, else the
side its grid is on (y < 0 right: x forward, z up). Quasi-steady aero loads (``aero``) are handed to
the ride as the planar ride's tables (``QuasiSteadyLoads``: x_L per time, heights above the
railhead). Every value assumed rather than given is said in the notes (docs/design.md §12).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.rail.profile import RAIL_OF_SLIPPER, RailProfile
from solver.ride.damping import appendix_a
from solver.ride.equations import Velocity
from solver.ride.errors import RideInputError
from solver.ride.spatial.equations import AERO_NOTE
from solver.ride.spatial.system import (
    FORE_AFT,
    LEFT_RAIL,
    MONORAIL,
    RIGHT_RAIL,
    SlipperLaw,
    SpatialSystem,
    spatial_system,
)
from solver.ride.spec import CoefficientDampingSpec, RideSpec, spec_profile, spec_velocity
from solver.units import unit_system

DEFAULT_MODES = 20  # fixed-interface modes: every sprung frequency < 250 Hz of the bundled sled within 0.1 %
SAME_LINE = 1e-6  # slippers on one railhead: lateral positions equal to this fraction of the sled's size


@dataclass
class PreparedSpatialRide:
    spec: RideSpec
    system: SpatialSystem
    profile: RailProfile
    velocity: Velocity
    structural_model: object
    slipper_grids: dict[str, int]
    notes: list[str] = field(default_factory=list)

    def ride_kwargs(self) -> dict:
        s = self.spec
        return dict(
            velocity=self.velocity,
            duration=s.duration,
            gravity=s.gravity,
            aero=s.aero.loads() if s.aero is not None else None,
            steps_per_station=s.integrator.steps_per_station,
            integrator=s.integrator,  # converged mode's options reach ``simulate`` (studies too)
            initial=s.initial,
            divergence_bound=s.divergence_bound,
        )


def prepare_spatial(
    spec: RideSpec, base_dir: str | Path = ".", *, first_realization: int | None = None, heights_buffer=None
):
    """Everything the 3-D ``simulate`` needs, validated; errors name the spec field (``heights_buffer``:
    as ``solver.ride.spec.prepare``'s)."""
    system, model, notes = spatial_sled(spec, base_dir)
    velocity = spec_velocity(spec)
    stations = [c.station for c in system.contacts]
    ahead = max(stations) - min(stations)
    profile = spec_profile(spec, velocity, unit_system(system.units), ahead, first_realization, heights_buffer)
    _check_profile_rails(system, profile)
    notes = notes + list(profile.notes) + ([AERO_NOTE] if spec.aero is not None else [])
    return PreparedSpatialRide(spec, system, profile, velocity, model, dict(spec.slippers.grids), notes)


def spatial_sled(spec: RideSpec, base_dir: str | Path = ".") -> tuple[SpatialSystem, object | None, list[str]]:
    """The sled's 3-D equations on its slippers (no rail yet): (system, FE model or None, notes)."""
    grids = dict(spec.slippers.grids)
    n_modes = DEFAULT_MODES if spec.modes is None else int(spec.modes)
    laws, law_notes = _provisional_laws(spec, grids)
    if spec.reduced_model is not None:
        reduced = _outside_reduction(_file(spec.reduced_model, base_dir, "reduced_model"), _boundary(laws))
        cb, model = reduced.model, None
        xyz = {n: np.asarray(reduced.grid_xyz[g], float) for n, g in grids.items()}
        size = _size(np.array(list(reduced.grid_xyz.values())))
        notes = [f"reduced model {spec.reduced_model}: no FE model, so no grid recovery or strain energy"]
        if spec.modes is not None:
            raise RideInputError("modes", "a reduced model from outside keeps the modes it was reduced with")
    else:
        path = _file(spec.model, base_dir, "model")
        model = _model(str(path))
        for name, grid in grids.items():
            if grid not in model.grid_index:
                raise RideInputError(f"slippers.grids.{name}", f"grid {grid} is not in the model")
        xyz = {n: model.xyz[model.grid_index[g]] for n, g in grids.items()}
        size = _size(model.xyz)
        cb = _reduction(str(path), _boundary(laws), n_modes)
        notes = [] if spec.modes is not None else [f"{DEFAULT_MODES} fixed-interface modes (the default)"]
    rails = slipper_rails(spec, xyz, size)
    laws = [dataclasses.replace(law, rail=rails[law.name]) for law in laws]
    stations = {n: float(p[0]) for n, p in xyz.items()}
    laws, damping_notes = _damped(spec, laws, cb, stations)
    system = spatial_system(cb, laws, stations, modal_damping=spec.modal_damping)
    _check_mass(system)
    return system, model, notes + law_notes + damping_notes


def _check_mass(system: SpatialSystem) -> None:
    """The reduced mass matrix must be positive definite: a slipper DOF whose constraint mode moves
    no mass (a rotation of a grid without rotary inertia, at the end of a massless member) cannot
    be integrated."""
    lam, vec = np.linalg.eigh(system.mass)
    if lam[0] > 1e-10 * lam[-1]:
        return
    worst = [system.coordinates[i] for i in np.argsort(-np.abs(vec[:, 0]))[:2]]
    raise RideInputError(
        "model",
        f"the reduced sled has no mass in the motion of {' and '.join(worst)} (mass eigenvalue {lam[0]:.3g} against "
        f"{lam[-1]:.3g}): give the slipper grid its mass and rotary inertia (CONM2) or the members there mass",
    )


def _file(name: str, base_dir: str | Path, field_name: str) -> Path:
    path = Path(name) if Path(name).is_absolute() else Path(base_dir) / name
    if not path.exists():
        raise RideInputError(field_name, f"no such file: {path}")
    return path.resolve()


def _outside_reduction(path: Path, boundary: tuple):
    """A Craig–Bampton model from a DMIG punch or the reduced-model JSON (``solver.fe.reduced_model``)."""
    from solver.fe.errors import ModelError
    from solver.fe.reduced_model import read_reduced_json, reduced_from_dmig

    try:
        if path.suffix.lower() == ".json":
            reduced = read_reduced_json(path)
            if {(b.grid, b.component) for b in reduced.model.boundary} != {(b.grid, b.component) for b in boundary}:
                raise RideInputError("reduced_model", f"its boundary {[b.label for b in reduced.model.boundary]} is "
                                     f"not the slippers' {[b.label for b in boundary]}")  # fmt: skip
            return reduced
        return reduced_from_dmig(path, boundary)
    except ModelError as exc:
        raise RideInputError("reduced_model", str(exc)) from None


def _check_profile_rails(system: SpatialSystem, profile: RailProfile) -> None:
    """Every vertical contact finds its track (its slipper's, or its rail's)."""
    for s in system.slippers:
        if s.name not in profile.tracks and s.rail not in profile.tracks:
            raise RideInputError(
                "profile",
                f"slipper {s.name} rides the {s.rail!r} rail but the profile has tracks {list(profile.tracks)}",
            )


def _model(path: str):
    """The FE model, once per file content (``solver.fe.model_cache``: shared by a study's threads)."""
    from solver.fe.errors import ModelError
    from solver.fe.model_cache import fe_model

    try:
        return fe_model(path)
    except ModelError as exc:
        raise RideInputError("model", str(exc)) from None


def _reduction(path: str, boundary: tuple, n_modes: int):
    """The Craig–Bampton model, once per file content, boundary and mode count."""
    from solver.fe.craig_bampton import reduce_at_slippers
    from solver.fe.errors import ModelError
    from solver.fe.model_cache import analysed

    try:
        return analysed(
            path, ("craig-bampton", boundary, n_modes), lambda p: reduce_at_slippers(_model(p), boundary, n_modes)
        )
    except ModelError as exc:
        raise RideInputError(_field_of(str(exc)), str(exc)) from None


def _field_of(message: str) -> str:
    """The spec field a reduction's error is about: a held side direction is the lateral data's, a held
    roll the pad's, too few modes the mode count's."""
    if "modes could be extracted" in message:
        return "modes"
    if "component 2 is constrained" in message:
        return "slippers.lateral"
    if "component 4 is constrained" in message:
        return "slippers.pad_width"
    return "slippers"


def _boundary(laws: list[SlipperLaw]) -> tuple:
    from solver.fe.craig_bampton import BoundaryDof

    return tuple(BoundaryDof(s.name, s.grid, int(c)) for s in laws for c in s.components)


def _size(xyz: np.ndarray) -> float:
    span = xyz.max(axis=0) - xyz.min(axis=0)
    return float(np.linalg.norm(span)) or 1.0


def slipper_rails(spec: RideSpec, xyz: dict[str, np.ndarray], size: float) -> dict[str, str]:
    """The rail of every slipper, checked against the profile's rails and the slippers' positions."""
    given = spec.slippers.rails or {}
    monorail = getattr(spec.profile, "rails", "dual") == "monorail"
    rails = {}
    for name, p in xyz.items():
        if monorail:
            if given.get(name, MONORAIL) != MONORAIL:
                raise RideInputError(f"slippers.rails.{name}", "the profile is a monorail (profile.rails)")
            rails[name] = MONORAIL
        elif name in given:
            if given[name] == MONORAIL:
                raise RideInputError(f"slippers.rails.{name}", "the profile has two rails (profile.rails: dual)")
            rails[name] = given[name]
        else:
            rails[name] = RAIL_OF_SLIPPER.get(name) or (RIGHT_RAIL if p[1] < 0 else LEFT_RAIL)
    _check_rail_lines(rails, xyz, size, monorail)
    return rails


def _check_rail_lines(rails: dict[str, str], xyz: dict[str, np.ndarray], size: float, monorail: bool) -> None:
    """A railhead is one line: its slippers share a lateral position; two rails lie right then left."""
    lateral = {}
    for rail in sorted(set(rails.values())):
        ys = {n: float(xyz[n][1]) for n, r in rails.items() if r == rail}
        if max(ys.values()) - min(ys.values()) > SAME_LINE * size:
            raise RideInputError(
                "slippers.rails",
                f"the slippers on the {rail} rail are at different lateral positions y = {ys}: "
                + ("a monorail sled's slippers grip one railhead" if monorail else "give each the rail it rides"),
            )
        lateral[rail] = float(np.mean(list(ys.values())))
    if not monorail and len(lateral) == 1:
        raise RideInputError(
            "slippers.rails",
            f"every slipper rides the {next(iter(lateral))} rail of a dual-rail profile; a sled on one railhead "
            "rides a monorail profile (profile.rails: monorail)",
        )
    if not monorail and not lateral[RIGHT_RAIL] < lateral[LEFT_RAIL]:
        raise RideInputError(
            "slippers.rails",
            f"the right rail's slippers (y = {lateral[RIGHT_RAIL]:g}) must be on the −y side of the left rail's "
            f"(y = {lateral[LEFT_RAIL]:g}): x forward, z up",
        )


def _provisional_laws(spec: RideSpec, grids: dict[str, int]):
    """Stiffness, gaps and pad of each slipper (its rail and damping come after the reduction: the
    positions and Appendix A's rigid mass come with it)."""
    sl, notes = spec.slippers, []
    lat = sl.lateral
    laws = []
    for name, grid in grids.items():
        ov = sl.overrides.get(name)

        def pick(attr, common, ov=ov):
            value = getattr(ov, attr) if ov is not None else None
            return common if value is None else value

        laws.append(SlipperLaw(
            name, grid, pick("stiffness", sl.stiffness), pick("gap", sl.gap), 0.0,
            pick("lateral_stiffness", lat.stiffness if lat else 0.0), pick("lateral_gap", lat.gap if lat else 0.0),
            0.0, pick("pad_width", sl.pad_width), friction=pick("friction", sl.friction),
        ))  # fmt: skip
    if lat is None and not any(s.lateral_stiffness for s in laws):
        notes.append("no slipper holds the sled sideways (slippers.lateral): sway and yaw are free")
    if any(s.friction for s in laws):
        mu = ", ".join(f"{s.name} {s.friction:g}" for s in laws)
        notes.append(f"Coulomb friction μ ({mu}): −μ|F| along x at each slipper grid for every contact force F; "
                     "the static start balances the loads without it")  # fmt: skip
    return laws, notes


def _damped(spec: RideSpec, laws: list[SlipperLaw], cb, stations: dict[str, float]):
    """Each law with its dashpots: the damping model's c_s, overrides, and c_y (default c_s, assumed)."""
    sl, notes = spec.slippers, []
    c = _vertical_damping(spec, laws, cb, stations)
    out = []
    for law in laws:
        ov = sl.overrides.get(law.name)
        cv = ov.damping if ov is not None and ov.damping is not None else c[law.name]
        cy = ov.lateral_damping if ov is not None and ov.lateral_damping is not None else None
        if cy is None and law.lateral_stiffness > 0:
            cy = sl.lateral.damping if sl.lateral is not None and sl.lateral.damping is not None else cv
            if sl.lateral is None or sl.lateral.damping is None:
                notes.append(f"slipper {law.name}: lateral damping c_y = c_s = {cv:.6g} (ASSUMED: none given)")
        out.append(dataclasses.replace(law, vertical_damping=cv, lateral_damping=cy or 0.0))
    return out, notes


def _vertical_damping(spec: RideSpec, laws: list[SlipperLaw], cb, stations: dict[str, float]) -> dict[str, float]:
    """c_s of every slipper: given coefficients, or Appendix A from the rigid sled's mass and pitch inertia."""
    d = spec.slippers.damping
    x_cg = _x_cg(cb, stations)
    forward = {s.name: stations[s.name] > x_cg for s in laws}
    if isinstance(d, CoefficientDampingSpec):
        return {s.name: d.forward if forward[s.name] else d.aft for s in laws}
    fwd = [s for s in laws if forward[s.name]]
    aft = [s for s in laws if not forward[s.name]]
    if not fwd or not aft:
        raise RideInputError(
            "slippers.damping", "Appendix A needs slippers ahead of and behind the cg; give coefficients"
        )
    M, R = cb.mass, _ride_rigid(cb)
    coef = appendix_a(
        mass=float(R[:, 2] @ M @ R[:, 2]),
        inertia=float(R[:, 4] @ M @ R[:, 4]),  # Σm[(x − x_cg)² + (z − z_cg)²] (+ rotary), as the ride pitches
        k_forward=float(np.mean([s.vertical_stiffness for s in fwd])),
        k_aft=float(np.mean([s.vertical_stiffness for s in aft])),
        lever_forward=float(np.mean([stations[s.name] for s in fwd])) - x_cg,
        lever_aft=x_cg - float(np.mean([stations[s.name] for s in aft])),
        xi_bounce=d.bounce_ratio,
        xi_pitch=d.pitch_ratio,
    )
    return {s.name: coef.forward if forward[s.name] else coef.aft for s in laws}


def _ride_rigid(cb) -> np.ndarray:
    """``cb.rigid_coordinates`` in the coordinates the ride integrates: the fore-aft rigid coordinate
    (prescribed, ``spatial_system``) set to zero. Its motion is mass-orthogonal to the others, so a
    rigid rotation keeps its fore-aft part only through the other coordinates: a unit pitch is the
    pitch about the height of the cg of the mass moving fore-aft, whatever point the rotation was
    written about (the slipper line's inertia Σm[(x − x_cg)² + z²] would be the sled held fore-aft)."""
    R = np.array(cb.rigid_coordinates, float)
    names = iter(cb.rigid_motions)
    for j, rigid in enumerate(cb.rigid):
        if rigid and next(names) == FORE_AFT:
            R[cb.n_boundary + j] = 0.0
    return R


def _x_cg(cb, stations: dict[str, float]) -> float:
    """x of the cg: a unit pitch about it moves a slipper's z by −(x − x_cg) (rotation about +y)."""
    labels = [b.label for b in cb.boundary]
    b = next(i for i, lab in enumerate(labels) if lab.endswith(".z"))
    return stations[cb.boundary[b].slipper] + float(cb.rigid_coordinates[b, 4])
