"""``sledyne vtu``: VTU/PVD files for ParaView (``solver.fe.vtu``; docs/paraview.md).

- ``sledyne vtu mesh MODEL --out DIR``: the model's mesh alone (``mesh.vtu``);
- ``sledyne vtu modes MODEL --out DIR [--modes N]``: one VTU per mode and ``modes.pvd``;
- ``sledyne vtu static MODEL --out DIR [--load SID]``: the deck's LOAD set (``static.vtu``);
- ``sledyne vtu ride SPEC --out DIR [--frames N]``: a single 3-D ride's motion (``ride.pvd``) and each
  slipper's inertial load case at its resultant peak (``inertial_<slipper>.vtu``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from cli.common import load_structural_model, model_notes
from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("vtu", help="VTU/PVD files for ParaView: mesh, mode shapes, static case, a 3-D ride's motion")
    what = p.add_subparsers(dest="what", required=True, metavar="WHAT")

    def model_command(name: str, summary: str):
        q = what.add_parser(name, help=summary)
        q.add_argument("model", help="a .bdf/.dat/.inp/.nas deck or a native .yaml/.json model")
        q.add_argument("--out", required=True, metavar="DIR", help="folder to write into (created if missing)")
        q.add_argument(
            "--skip-unsupported", action="store_true", help="skip unsupported cards (reported) instead of failing"
        )
        q.set_defaults(run=run)
        return q

    model_command("mesh", "the model's mesh: grids, elements, ids")
    q = model_command("modes", "one VTU per mode shape and a PVD collection indexed by mode number")
    q.add_argument("--modes", type=int, default=None, help="number of modes (default: the deck's METHOD, else 10)")
    q.add_argument(
        "--normalization", choices=("max", "mass"), default=None, help="mode scaling (default: the deck's, else max)"
    )
    q = model_command("static", "the static load case: displacements, loads, element strain energies")
    q.add_argument("--load", type=int, default=None, help="load set id (default: case control LOAD =)")
    q = what.add_parser("ride", help="a single 3-D ride's motion as a PVD time series, and its inertial load cases")
    q.add_argument("spec", help="ride spec, YAML or JSON, formulation: complete, realizations: 1")
    q.add_argument("--out", required=True, metavar="DIR", help="folder to write into (created if missing)")
    q.add_argument("--frames", type=int, default=None, help="most frames, evenly spaced in the history (default 200)")
    q.add_argument("--no-inertial", action="store_true", help="skip the inertial load cases at the slippers' peaks")
    q.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a folder")
    written = {"mesh": _mesh, "modes": _modes, "static": _static, "ride": _ride}[args.what](args, out)
    for line in written:
        sys.stdout.write(line + "\n")
    return 0


def _mesh(args, out: Path) -> list[str]:
    from solver.fe.vtu import write_mesh

    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    out.mkdir(parents=True, exist_ok=True)
    path = write_mesh(out / "mesh.vtu", model)
    return [f"wrote {path}: {len(model.grids)} grids, {model.element_count()} elements (units {model.units})",
            *(f"note: {n}" for n in model_notes(model))]  # fmt: skip


def _modes(args, out: Path) -> list[str]:
    if args.modes is not None and args.modes < 1:
        raise UserError("--modes must be at least 1")
    from solver.fe.errors import ModelError
    from solver.fe.modal import solve_modes
    from solver.fe.vtu import write_modes

    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    try:
        result = solve_modes(model, args.modes, normalization=args.normalization)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    pvd = write_modes(out, model, result)
    how = "largest component 1" if result.normalization == "max" else "generalized mass 1"
    lines = [f"wrote {pvd}: {result.n_modes} modes, {result.frequencies_hz[0]:.6g} to "
             f"{result.frequencies_hz[-1]:.6g} Hz, normalization {result.normalization} ({how}); units {model.units}"]  # fmt: skip
    return lines + [f"note: {n}" for n in model_notes(model) + result.notes]


def _static(args, out: Path) -> list[str]:
    from solver.fe.errors import ModelError
    from solver.fe.static import nodal_loads, solve_static
    from solver.fe.vtu import write_static

    model = load_structural_model(args.model, skip_unsupported=args.skip_unsupported)
    sid = args.load if args.load is not None else model.case.load
    if sid is None:
        raise UserError(f"{args.model} has no static load case: give --load SID or a case control LOAD =")
    try:
        loads = nodal_loads(model, sid)
        result = solve_static(model, loads)
    except (ModelError, ValueError) as exc:
        raise UserError(str(exc)) from None
    fields = {"load_set": sid, "total_strain_energy": result.total_strain_energy}
    path = write_static(out / "static.vtu", model, result.displacements, loads, result.element_energy, fields)
    lines = [
        f"wrote {path}: load set {sid}, total strain energy {result.total_strain_energy:.6g} (units {model.units})"
    ]
    return lines + [f"note: {n}" for n in model_notes(model) + result.notes]


def _ride(args, out: Path) -> list[str]:
    from cli.ride import load_spec
    from solver.fe.vtu import DEFAULT_FRAMES, write_ride
    from solver.ride.errors import RideDivergenceError, RideInputError
    from solver.ride.formulation import is_spatial, prepare_ride
    from solver.ride.spatial.results import SpatialRide
    from solver.ride.spatial.ride import ride

    frames = DEFAULT_FRAMES if args.frames is None else args.frames
    if frames < 1:
        raise UserError("--frames must be at least 1")
    spec, base = load_spec(args.spec)
    if spec.realizations != 1:
        raise UserError(f"{args.spec}: a VTU ride is a single ride (realizations: 1, not {spec.realizations})")
    try:
        prep = prepare_ride(spec, base)
        if not is_spatial(prep):
            raise UserError(f"{args.spec}: the VTU ride is the 3-D ride (formulation: complete)")
        if prep.structural_model is None:
            raise UserError(f"{args.spec}: a reduced model from outside has no FE mesh to draw")
        ens, history = ride(prep.system, prep.profile, history_every=1, **prep.ride_kwargs())
    except (RideInputError, RideDivergenceError) as exc:
        raise UserError(str(exc)) from None
    model = prep.structural_model
    pvd = write_ride(out, model, SpatialRide(prep.system, ens, history), frames=frames)
    n = sum(1 for _ in out.glob("ride_*.vtu"))
    lines = [f"wrote {pvd}: {n} frames of {len(history.t)} history rows, t = {history.t[0]:.6g} to "
             f"{history.t[-1]:.6g} s (units {model.units})"]  # fmt: skip
    if ens.divergence[0]:
        lines.append(f"note: {ens.divergence[0]}")
    if not args.no_inertial and not ens.status[0]:
        lines += _inertial(out, prep, ens)
    return lines + [f"note: {note}" for note in prep.notes]


def _inertial(out: Path, prep, ens) -> list[str]:
    from solver.fe.static import solve_static
    from solver.fe.vtu import write_static
    from solver.ride.spatial.inertial import inertial_cases, supports

    model = prep.structural_model
    lines = []
    for name, case in inertial_cases(prep.system, model, prep.slipper_grids, ens).items():
        st = solve_static(model, case.loads, constrained=supports(prep.system))
        fields = {"time_s": case.time, "total_strain_energy": st.total_strain_energy}
        path = write_static(out / f"inertial_{name}.vtu", model, st.displacements, case.loads, st.element_energy,
                            fields)  # fmt: skip
        lines.append(f"wrote {path}: slipper {name}'s inertial load case at t = {case.time:.6g} s, "
                     f"strain energy {st.total_strain_energy:.6g}")  # fmt: skip
    return lines
