"""``sledyne ride SPEC``: ride a sled over a rough rail (thesis §II-V) and report Table 2 and Table 3.

SPEC is a YAML or JSON ride spec (``sledyne schema ride``). Prints per slipper the peak dynamic
force, its time and the acceleration vector there (Table 2, also in its units), the inertial load
case's total strain energy (Table 3) when the spec names an FE model, impacts, contact time and
the largest mass-point acceleration. ``--history`` writes the histories as CSV (min–max decimated),
``--nastran DIR`` each slipper's inertial load case as a static NASTRAN deck and FORCE cards.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from cli.common import finite_json as _finite
from cli.common import history_note, load_document, peak_statistics, print_json
from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("ride", help="ride a sled over a rough rail: peak slipper forces, Table 2 and Table 3")
    p.add_argument("spec", help="ride spec, YAML or JSON (see `sledyne schema ride`)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.add_argument(
        "--history",
        metavar="FILE.csv",
        help="write the time histories as CSV (history.every: 1 = every step, N = min–max buckets of N steps)",
    )
    p.add_argument("--nastran", metavar="DIR", help="write each slipper's inertial load case as NASTRAN bulk data")
    p.add_argument("--threads", type=int, default=None, help="threads for an ensemble (default: all cores)")
    p.set_defaults(run=run)


def load_spec(path: str):
    from solver.ride.spec import RideSpec

    return load_document(path, RideSpec, "ride spec")


def run(args) -> int:
    from solver.ride.errors import RideDivergenceError, RideInputError
    from solver.ride.formulation import is_spatial
    from solver.ride.formulation import run as run_spec

    spec, base = load_spec(args.spec)
    if args.history and spec.realizations > 1:
        raise UserError("--history needs a single ride (realizations: 1)")
    t0 = time.perf_counter()
    try:
        prep, result = run_spec(spec, base, history=bool(args.history), threads=args.threads)
    except (RideInputError, RideDivergenceError) as exc:
        raise UserError(str(exc)) from None
    elapsed = time.perf_counter() - t0
    if is_spatial(prep):
        from cli.ride_spatial import report

        return report(args, prep, result, elapsed)
    if spec.realizations > 1:
        return _ensemble(args, prep, result, elapsed)
    return _single(args, prep, result, elapsed)


def _single(args, prep, result, elapsed) -> int:
    from solver.ride.errors import RideInputError
    from solver.ride.history_csv import write_history_csv
    from solver.ride.inertial import inertial_cases, write_load_cases, write_static_deck

    cases = {}
    if prep.spec.inertial.enabled:
        try:
            cases = inertial_cases(result, prep.system, prep.modal, prep.structural_model, prep.slipper_grids)
        except RideInputError as exc:
            raise UserError(str(exc)) from None
    summary = result.summary()
    summary["inertial"] = [c.summary(prep.system.units.name) for c in cases.values()]
    summary["notes"] = prep.notes
    summary["elapsed_s"] = elapsed
    if args.history:
        every = prep.spec.history.every
        rows = write_history_csv(args.history, prep.system, result.history, every)
        summary["history"] = history_note(args.history, rows, every)
    if args.nastran:
        out = Path(args.nastran)
        out.mkdir(parents=True, exist_ok=True)
        if prep.modal.grids is not None:
            write_load_cases(out / "inertial_loads.bdf", prep.modal, cases)
            if prep.structural_model is not None:
                for name, case in cases.items():
                    write_static_deck(out / f"inertial_{name}.bdf", prep.structural_model, prep.modal, case)
        summary["nastran"] = str(out)
    if args.json:
        print_json(_finite(summary))
        return 0
    _print(prep, result, cases, summary)
    return 0


def _print(prep, result, cases, summary) -> None:
    out = sys.stdout
    sysm = prep.system
    u = sysm.units
    integ = result.integration
    out.write(f"ride: {prep.modal.source or 'modal model'}; units {u.name}\n")
    out.write(
        f"  {len(sysm.stations)} mass points, modes {list(sysm.mode_numbers)}, m = {sysm.mass:.6g}, x_cg = {sysm.x_cg:.6g}\n"
    )
    out.write(f"  integrator {integ.method}: h = {integ.step:.6g} s, {integ.n_steps} steps")
    if integ.method == "converged":
        est = integ.error_estimate
        out.write(f", {len(integ.levels)} levels, located contact changes {integ.events}, "
                  f"error estimate {est if est is None else f'{est:.3g}'} (tolerance {integ.tolerance:g}, "
                  f"{'converged' if integ.converged else 'NOT converged'})")  # fmt: skip
    out.write(f"; {summary['elapsed_s']:.3g} s\n\n")
    out.write(
        f"{'slipper':<8}{'peak force':>14}{'time s':>10}{'spring':>14}{'damper':>12}  contact  impacts  in contact\n"
    )
    for name, p in result.peaks.items():
        state = {-1: "top", 0: "free", 1: "under"}.get(p.state, "?")
        out.write(f"{name:<8}{p.force:>14.6g}{p.time:>10.4f}{p.spring:>14.6g}{p.damper:>12.5g}  {state:<7}"
                  f"{result.impacts[name]:>9}{100 * result.contact_fraction[name]:>10.1f} %\n")  # fmt: skip
    rows = result.table2()
    if rows:
        keys = [k for k in rows[0] if k not in ("slipper", "peak_time", "unit")]
        out.write(f"\nTable 2: accelerations at each slipper's peak, {rows[0]['unit']}\n")
        out.write(f"{'slipper':<8}{'time':>8}" + "".join(f"{k:>10}" for k in keys) + "\n")
        for r in rows:
            out.write(f"{r['slipper']:<8}{r['peak_time']:>8.3f}" + "".join(f"{r[k]:>10.4f}" for k in keys) + "\n")
    nm = result.node_max
    out.write(f"\nlargest mass-point acceleration: {nm['value']:.6g} {u.acceleration} = {nm['in_g']:.4g} g at t = {nm['time']:.4f} s, "
              f"x = {nm['station']:.6g}" + (f" (grid {prep.modal.grids[nm['node']]})" if prep.modal.grids else "") + "\n")  # fmt: skip
    if cases:
        energy = any(c.strain_energy is not None for c in cases.values())
        out.write(
            "\nTable 3: inertial load cases (eq. 41)"
            + (f", total strain energy in {u.length}·{u.force}" if energy else "")
            + "\n"
        )
        for c in cases.values():
            line = f"  {c.slipper:<4} t = {c.time:.4f} s  ΣP = {c.loads.sum():>12.5g} {u.force}"
            if c.strain_energy is not None:
                line += f"  U = {c.strain_energy:.6g}  max |u| = {np.abs(c.displacements[:, :3]).max():.4g} {u.length}"
            out.write(line + "\n")
        if not energy:
            out.write("  (strain energy needs the FE model: give `model` instead of `modal_model`)\n")
    for note in prep.notes:
        out.write(f"note: {note}\n")
    if "history" in summary:
        out.write(f"history: {summary['history']['note']}\n")


def _ensemble(args, prep, ens, elapsed) -> int:
    names = ens.slipper_names
    pf = ens.peak_force
    ok = ens.status == 0
    stats = peak_statistics(pf, ok, names)
    summary = {
        "realizations": ens.n_realizations,
        "diverged": int((~ok).sum()),
        "peak_force": stats,
        "peak_forces": pf.tolist(),
        "peak_times": ens.peak_time.tolist(),
        "max_node_acceleration": ens.node_max_value.tolist(),
        "seeds": ens.seeds,
        "integrator": {
            "method": ens.integration.method,
            "step": ens.integration.step,
            "n_steps": ens.integration.n_steps,
        },
        "elapsed_s": elapsed,
        "notes": prep.notes,
        "divergence": [m for m in ens.divergence if m],
    }
    if args.json:
        print_json(_finite(summary))
        return 0
    out = sys.stdout
    out.write(f"ensemble of {ens.n_realizations} rides ({summary['diverged']} diverged) in {elapsed:.3g} s\n")
    out.write(
        f"{'slipper':<8}{'mean':>12}{'std':>12}{'p50':>12}{'p95':>12}{'max':>12}   peak force, {prep.system.units.force}\n"
    )
    for n in names:
        st = stats[n]
        out.write(
            f"{n:<8}"
            + "".join(
                f"{(st[k] if st[k] is not None else float('nan')):>12.5g}" for k in ("mean", "std", "p50", "p95", "max")
            )
            + "\n"
        )
    for m in summary["divergence"][:5]:
        out.write(f"note: {m}\n")
    for note in prep.notes:
        out.write(f"note: {note}\n")
    return 0
