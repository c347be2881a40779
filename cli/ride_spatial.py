"""``sledyne ride`` for the complete formulation: the 3-D ride's report (``cli.ride`` dispatches here).

Per slipper the peak vertical, lateral and resultant force with their times; per contact impacts and
time in contact; the cg's largest sway, heave, roll, pitch and yaw (one ride); for an ensemble, the
statistics of each slipper's peaks by direction.
"""

from __future__ import annotations

import sys

import numpy as np

from cli.common import finite_json as _finite
from cli.common import history_note, peak_statistics, print_json


def report(args, prep, result, elapsed) -> int:
    from solver.ride.spatial.results import SpatialRide, write_history_csv

    if prep.spec.realizations > 1:
        return _ensemble(args, prep, result, elapsed)
    ens, history = result
    summary = SpatialRide(prep.system, ens, history).summary() | {"notes": prep.notes, "elapsed_s": elapsed}
    if getattr(ens, "integration", None) is not None:  # converged mode: its levels and error estimate
        summary["integrator"] = ens.integration.as_dict()
    if prep.spec.inertial.enabled and prep.structural_model is not None:
        summary["inertial"] = _inertial(args, prep, ens)
    if args.history:
        every = prep.spec.history.every
        rows = write_history_csv(args.history, prep.system, history, every)
        summary["history"] = history_note(args.history, rows, every)
    if args.json:
        print_json(_finite(summary))
        return 0
    _print(prep, summary)
    return 0


def _inertial(args, prep, ens) -> list[dict]:
    """Eq. (41) at each slipper's resultant peak; with ``--nastran DIR`` its FORCE/MOMENT cards."""
    from pathlib import Path

    from solver.ride.spatial.inertial import force_cards, inertial_cases

    cases = inertial_cases(prep.system, prep.structural_model, prep.slipper_grids, ens)
    grids = [g.id for g in prep.structural_model.grids]
    out = []
    lines = ["$ inertial load cases of a sledyne 3-D ride, eq. (41): P = -M T etadd at each slipper's peak"]
    for n, (name, c) in enumerate(cases.items()):
        total = c.loads[:, :3].sum(axis=0)
        out.append({"slipper": name, "time": c.time, "total_load": total.tolist(), "strain_energy": c.strain_energy,
                    "max_displacement": float(np.abs(c.displacements[:, :3]).max()), "sid": 101 + n})  # fmt: skip
        lines.append(f"$ SID {101 + n}: slipper {name} at its resultant peak, t = {c.time:.6g} s")
        lines += force_cards(grids, c.loads, 101 + n)
    if args.nastran:
        folder = Path(args.nastran)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "inertial_loads.bdf").write_text("\n".join(lines) + "\n")
    return out


def _print(prep, s: dict) -> None:
    out = sys.stdout
    F = s["force_unit"]
    sysm = prep.system
    out.write(f"ride (complete formulation): {prep.spec.model}; units {s['units']}\n")
    out.write(f"  {sysm.n_dof} coordinates ({sysm.n_boundary} at the slippers, "
              f"{sysm.n_dof - sysm.n_boundary} modes and free rigid motions), {len(sysm.contacts)} contacts\n")  # fmt: skip
    i = s["integrator"]
    out.write(f"  integrator {i['method']}: h = {i['step']:.6g} s, {i['n_steps']} steps{_converged(i)}; "
              f"{s['elapsed_s']:.3g} s\n")  # fmt: skip
    _levels(out, i)
    out.write("\n")
    out.write(
        f"{'slipper':<8}"
        + "".join(f"{k + ' ' + F:>16}{'time s':>9}" for k in ("vertical", "lateral", "resultant"))
        + "\n"
    )
    for p in s["slippers"]:
        cells = "".join(f"{p[k]['force']:>16.6g}{p[k]['time']:>9.4f}" for k in ("vertical", "lateral", "resultant"))
        out.write(f"{p['slipper']:<8}{cells}\n")
    out.write(f"\n{'contact':<16}{'impacts':>8}{'in contact':>12}\n")
    for c in s["contacts"]:
        out.write(f"{c['contact']:<16}{c['impacts']:>8}{100 * c['contact_fraction']:>10.1f} %\n")
    if "rigid_body" in s:
        L = prep.system.units
        out.write(f"\ncg motion (largest |value|, time): units {L}, rad\n")
        for name, v in s["rigid_body"].items():
            out.write(f"  {name:<6}{v['max_abs']:>14.5g}  at t = {v['time']:.4f} s\n")
    if "dynamic_strain_energy" in s:
        d = s["dynamic_strain_energy"]
        out.write(f"\nlargest dynamic strain energy ½ηᵀKη: {d['max']:.6g} at t = {d['time']:.4f} s "
                  f"(history samples; units {prep.system.units})\n")  # fmt: skip
    if "inertial" in s:
        u = prep.system.units
        out.write("\ninertial load cases (eq. 41, every direction): resultant load, total strain energy\n")
        for c in s["inertial"]:
            fx, fy, fz = c["total_load"]
            out.write(f"  {c['slipper']:<4} t = {c['time']:.4f} s  ΣF = ({fx:.5g}, {fy:.5g}, {fz:.5g})  "
                      f"U = {c['strain_energy']:.6g}  max |u| = {c['max_displacement']:.4g}  (units {u})\n")  # fmt: skip
    if s["divergence"]:
        out.write(f"\n{s['divergence']}\n")
    for note in s["notes"]:
        out.write(f"note: {note}\n")
    if "history" in s:
        out.write(f"history: {s['history']['note']}\n")


def _converged(i: dict) -> str:
    """Converged mode's part of the integrator line, worded as the planar ride's (``cli.ride``)."""
    if i["method"] != "converged":
        return ""
    est = i["error_estimate"]
    levels = f"{len(i['levels'])} levels, " if "levels" in i else ""
    return (f", {levels}located contact changes {i['events']}, error estimate "
            f"{est if est is None else f'{est:.3g}'} (tolerance {i['tolerance']:g}, "
            f"{'converged' if i['converged'] else 'NOT converged'})")  # fmt: skip


def _levels(out, i: dict) -> None:
    """A single converged ride's levels: step, steps, located changes, change of the peaks by kind
    (each |Δ peak| over the slipper's resultant peak, the largest over slippers)."""
    if "levels" not in i:
        return
    out.write(
        f"  {'level':>5}{'h s':>13}{'steps':>8}{'changes':>9}" + "".join(f"{'Δ ' + k:>13}" for k in _KINDS) + "\n"
    )
    for n, lv in enumerate(i["levels"]):
        by_kind = lv["relative_change_by_kind"] or {}
        cells = "".join(f"{by_kind[k]:>13.3g}" if k in by_kind else f"{'—':>13}" for k in _KINDS)
        out.write(f"  {n:>5}{lv['step']:>13.6g}{lv['steps']:>8}{lv['events']:>9}{cells}\n")


_KINDS = ("vertical", "lateral", "resultant")


def _ensemble(args, prep, ens, elapsed) -> int:
    ok = ens.status == 0
    kinds = ("vertical", "lateral", "resultant")
    stats = {kind: peak_statistics(ens.peak_force(kind), ok, ens.slipper_names) for kind in kinds}
    summary = {
        "formulation": "complete",
        "realizations": len(ens.status),
        "diverged": int((~ok).sum()),
        "peak_force": stats,
        "elapsed_s": elapsed,
        "notes": prep.notes,
        "divergence": [m for m in ens.divergence if m],
    }
    if getattr(ens, "integration", None) is not None:  # converged mode: each realization's estimate
        summary["integrator"] = ens.integration.as_dict()
    if args.json:
        print_json(_finite(summary))
        return 0
    out = sys.stdout
    out.write(f"ensemble of {summary['realizations']} 3-D rides ({summary['diverged']} diverged) in {elapsed:.3g} s\n")
    if "integrator" in summary:
        i = summary["integrator"]
        out.write(f"integrator converged: finest h = {i['step']:.6g} s{_converged(i)}\n")
    F = prep.system.units
    for kind, by_slipper in stats.items():
        out.write(
            f"\n{kind} peak force ({F})\n{'slipper':<8}{'mean':>12}{'std':>12}{'p50':>12}{'p95':>12}{'max':>12}\n"
        )
        for n, st in by_slipper.items():
            out.write(f"{n:<8}" + "".join(f"{(st[k] if st[k] is not None else float('nan')):>12.5g}"
                                          for k in ("mean", "std", "p50", "p95", "max")) + "\n")  # fmt: skip
    for m in summary["divergence"][:5]:
        out.write(f"note: {m}\n")
    for note in prep.notes:
        out.write(f"note: {note}\n")
    return 0
