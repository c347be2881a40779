"""Benchmark a 1-D ride calibration (printed, not a timed test; issue 16's target: 20 candidates × 500
rides in ≤ 30 s on this machine).

The calibration is examples/calibrate_thesis.yaml's k = 96·10⁴ case alone (V_max of the bundled MX
forebody sled from that case's Table 2b and 3 values, 2.001-s rides, SLEDYNE integrator), at ``--rides``
realizations per candidate.
Prints:

- the first evaluation (compiles or loads the kernel, reads and analyses the model): s;
- ``--candidates`` evaluations of the objective at V_max values spread over the bounds (each one
  ensemble on the common rails): total wall s, s a candidate, rides/s, the process's CPU time over
  all threads (and that divided by the threads: the wall time on idle cores, since the ensemble's
  threads share nothing but the start), the load average, and where the time went (the ride's
  preparation, the ensemble, the likelihood), from the calibration's own timers;
- with ``--profile``: the top of cProfile's cumulative listing of those evaluations.

``--json``: the last line is one JSON object with ``seconds``, ``rides_per_s`` and the breakdown.

``--coverage N [--same-ride] [--rides R]``: instead, the coverage study of docs/calibration.md's
Verification over N seeds (``solver.ride.calibrate_coverage``; the test's setting, larger): V_max = 0.08
on the thesis-like synthetic sled, four slippers' peak forces and |z̈| (8 observations) from independent
rides, or all from one ride with ``--same-ride``; prints the count of covering 95 % intervals and the
binomial P(X ≤ count) under 95 %.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.ride.calibrate import Calibration, CalibrationSpec  # noqa: E402

SPEC = ROOT / "examples" / "calibrate_thesis.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--rides", type=int, default=500)
    ap.add_argument("--threads", type=int, default=None, help="ensemble threads (default: all cores)")
    ap.add_argument("--profile", action="store_true", help="cProfile the candidates' evaluations")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--coverage", type=int, default=0, metavar="N", help="the coverage study over N seeds instead")
    ap.add_argument("--same-ride", action="store_true", help="coverage: every observation from one ride")
    a = ap.parse_args()
    if a.coverage:
        return coverage(a)
    doc = yaml.safe_load(SPEC.read_text())
    doc["ride"]["realizations"] = a.rides
    doc.pop("cases", None)  # one case, k = 96·10⁴ (the ride's own): 20 × 500 rides in all
    doc["observations"] = [
        {k: v for k, v in o.items() if k != "case"} for o in doc["observations"] if o["case"] == "k96"
    ]
    spec = CalibrationSpec.model_validate(doc)
    t0 = time.perf_counter()
    cal = Calibration(spec, SPEC.parent, threads=a.threads)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal.loglik([0.05])
    first = time.perf_counter() - t0
    cal.timers.clear()
    p = spec.parameters[0]
    values = [p.value(u) for u in np.linspace(0.02, 0.98, a.candidates)]
    prof = cProfile.Profile() if a.profile else None
    t0, c0 = time.perf_counter(), time.process_time()
    if prof:
        prof.enable()
    for v in values:
        cal.loglik([v])
    if prof:
        prof.disable()
    seconds = time.perf_counter() - t0
    cpu = time.process_time() - c0  # every thread of the process: what an idle machine would need
    threads = a.threads or os.cpu_count()
    rides = a.candidates * a.rides * max(1, len(cal.cases_used))
    out = {
        "candidates": a.candidates,
        "rides_per_candidate": a.rides,
        "threads": threads,
        "setup_s": setup,
        "first_evaluation_s": first,
        "seconds": seconds,
        "seconds_per_candidate": seconds / a.candidates,
        "rides_per_s": rides / seconds,
        "cpu_s": cpu,
        "idle_estimate_s": cpu / threads,
        "breakdown_s": {k: round(v, 3) for k, v in cal.timers.items()},
        "load_average": os.getloadavg()[0],
    }
    print(f"setup {setup:.2f} s; first evaluation (kernel load, model) {first:.2f} s")
    print(f"{a.candidates} candidates × {a.rides} rides: {seconds:.2f} s ({seconds / a.candidates:.3f} s a candidate, "
          f"{rides / seconds:.0f} rides/s, {out['threads']} threads, load average {out['load_average']:.2f})")  # fmt: skip
    print(
        f"CPU time {cpu:.2f} s over all threads: on {threads} idle cores about {cpu / threads:.1f} s (wall time "
        "above includes waiting for the cores other processes hold)"
    )
    print("where the time went: " + ", ".join(f"{k} {v:.2f} s" for k, v in cal.timers.items()))
    if prof:
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
    if a.json:
        print(json.dumps(out))


def coverage(a) -> None:
    import tempfile

    from solver.ride.calibrate_coverage import coverage_study
    from solver.ride.synthetic import thesis_like_sled

    d = Path(tempfile.mkdtemp())
    (d / "sled.json").write_text(thesis_like_sled().model_dump_json())
    rides = a.rides if a.rides != 500 else 64
    ride = {"modal_model": "sled.json", "slippers": {"stiffness": 9.6e5, "gap": 0.125}, "velocity": 24000.0,
            "duration": 0.2, "profile": {"kind": "montecarlo", "vmax": 0.08}, "realizations": rides}  # fmt: skip
    templates = [{"quantity": q, "slipper": s} for q in ("peak_force", "zdd") for s in ("F1", "F2", "A1", "A2")]
    t0 = time.perf_counter()
    r = coverage_study(ride, d, parameter={"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"},
                       truth=0.08, templates=templates, seeds=range(a.coverage),
                       optimizer={"profile_points": 9, "xatol": 0.005}, threads=a.threads, same_ride=a.same_ride)  # fmt: skip
    widths = [t["high"] / t["low"] for t in r["trials"]]
    print(f"coverage: {r['covered']} of {r['n']} intervals contain V_max = 0.08 ({100 * r['coverage']:.0f} %), "
          f"observations {r['observations']}, {rides} rides an ensemble; P(X ≤ {r['covered']} | 95 %) = "
          f"{r['binomial_p']:.3g}; median high/low {np.median(widths):.3f}; {time.perf_counter() - t0:.1f} s")  # fmt: skip
    if a.json:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
