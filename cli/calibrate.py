"""``sledyne calibrate SPEC``: infer ride inputs (V_max, stiffness, damping, the gap) from observed peaks.

SPEC is a YAML or JSON document with ``ride`` (a ride spec with ``realizations: N``), ``parameters``
(dotted spec paths with ``bounds``, optionally ``scale: log``), ``observations`` (``{quantity:
peak_force | zdd | thetadd | strain_energy, slipper, value}`` in model units, or ``{quantity: grms |
srs, grid, band_hz | frequency_hz, value | record}`` in g) and optionally ``cases`` (named overrides
of the ride, each observation naming its ``case``), ``seed``, ``estimator`` (``lognormal`` or
``kde``), ``environment`` and ``optimizer``. Every candidate rides the same rails (common random
numbers); prints the estimate and its interval (the Monte Carlo adjusted profile's, or the raw
profile likelihood's, as ``interval:`` says), the raw profile's, each observation's percentile in the
calibrated ensemble and their Kolmogorov–Smirnov test (docs/calibration.md).
"""

from __future__ import annotations

import sys

from cli.common import finite_json, load_document, print_json
from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="infer ride inputs (V_max, stiffness, …) from observed peaks")
    p.add_argument("spec", help="calibration spec, YAML or JSON: ride, parameters, observations")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.add_argument("--threads", type=int, default=None, help="threads for the ensembles (default: all cores)")
    p.set_defaults(run=run)


def load_calibration_spec(path: str):
    from solver.ride.calibrate import CalibrationSpec

    return load_document(path, CalibrationSpec, "calibration spec")


def run(args) -> int:
    from solver.ride.calibrate import calibrate
    from solver.ride.errors import RideDivergenceError, RideInputError

    spec, base = load_calibration_spec(args.spec)
    try:
        result = calibrate(spec, base, threads=args.threads)
    except (RideInputError, RideDivergenceError) as exc:
        raise UserError(str(exc)) from None
    if args.json:
        print_json(finite_json(result))
        return 0
    _print(result)
    return 0


def _interval(iv: dict) -> str:
    lo = ("≤ " if iv["low_at_bound"] else "") + f"{iv['low']:.6g}"
    hi = f"{iv['high']:.6g}" + (" (open)" if iv["high_at_bound"] else "")
    return f"[{lo}, {hi}]"


def _print(r: dict) -> None:
    out = sys.stdout
    cases = f" × {len(r['cases'])} cases" if r["cases"][0]["name"] is not None else ""
    out.write(f"calibration: {r['evaluations']} candidates × {r['realizations']} rides{cases} on common rails "
              f"(seed {r['seed']}), {r['elapsed_s']:.3g} s\n")  # fmt: skip
    out.write(f"estimator: {r['estimator']}\ninterval: {r['interval_method']}\n\n")
    for p in r["parameters"]:
        out.write(f"{p['path']:<24} estimate {p['estimate']:.6g}   interval {_interval(p['interval'])}   "
                  f"(spec's value {p['initial']:.6g}, bounds {p['bounds']})\n")  # fmt: skip
        m = p.get("mcap")
        if m:
            out.write(f"{'':<24} MCAP on {m['points']} points in [{m['window'][0]:.6g}, {m['window'][1]:.6g}]: "
                      f"δ = {m['delta']:.3g}, SE_stat = {m['se_stat']:.3g}, SE_mc = {m['se_mc']:.3g} "
                      f"({'log scale' if m['scale'] == 'log' else 'linear'})\n")  # fmt: skip
            out.write(f"{'':<24} raw profile: estimate {p['estimate_profile']:.6g}, interval "
                      f"{_interval(p['interval_profile'])}\n")  # fmt: skip
        d = p["interval_dispersed"]
        out.write(f"{'':<24} dispersion φ = {d['dispersion']:.3g}: raw profile interval with the threshold × "
                  f"max(1, φ) {_interval(d)}\n")  # fmt: skip
    out.write(f"log L = {r['log_likelihood']:.6g}\n\n")
    out.write(f"{'observation':<30}{'value':>12}{'ens. P5':>12}{'median':>12}{'P95':>12}{'percentile':>12}\n")
    for o in r["observations"]:
        name = f"{o['quantity']} {o['slipper'] if o['slipper'] is not None else o['grid']}"
        name += f" @{o['frequency_hz']:g} Hz" if "frequency_hz" in o else ""
        name += f" [{o['band_hz'][0]:g}, {o['band_hz'][1]:g}] Hz" if "band_hz" in o else ""
        name += f" ({o['case']})" if o["case"] is not None else ""
        out.write(f"{name:<30}{o['value']:>12.5g}{o['ensemble_p5']:>12.5g}{o['ensemble_median']:>12.5g}"
                  f"{o['ensemble_p95']:>12.5g}{100 * o['percentile']:>11.1f}%\n")  # fmt: skip
    u = r["uniformity"]
    out.write(f"\n{u['test']}: D = {u['statistic']:.3g}, p = {u['p_value']:.3g} (n = {u['n']}; {u['caveat']})\n")
    if r["diverged"]:
        out.write(f"note: {r['diverged']} rides of the calibrated ensemble diverged and are left out\n")
    for note in r["notes"]:
        out.write(f"note: {note}\n")
