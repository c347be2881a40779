"""Benchmark the thesis baseline ride (printed, not a timed test).

The ride: the bundled MX forebody deck's 6 modes (53 mass points), four slippers, k = 9.6e5 lbf/in,
ε = 1/8 in, Appendix A damping, v = 2000 ft/s, t_f = 2.001 s, a Monte Carlo rail (V_max 0.1 in,
assumed) — 48 030 SLEDYNE steps. Prints:

- compile / cache-load cost of the kernel (first call in this process);
- a single ride, ms (``ride()``: checks, static start, kernel, results; no histories, and with
  histories every 10 steps);
- ensemble throughput, rides/s, on all cores (the rails drawn beforehand; drawing them is timed
  separately; the best of ``--ensemble-repeat`` runs);
- the same ride through ``scipy.integrate.solve_ivp`` (RK45, max_step = h) with a hand-written
  numpy right-hand side: a 0.02 s slice, scaled to the whole ride, and the ratio.

``--json``: the last line is one JSON object with at least ``rides_per_s`` and ``single_ride_ms``.
The default run takes well under 30 s once the kernel is compiled (the first run compiles it:
about a minute, then it is cached on disk).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.ride.driver import ride, simulate  # noqa: E402
from solver.ride.integrators.converged import ConvergedOptions  # noqa: E402
from solver.ride.integrators.sledyne import SledyneOptions  # noqa: E402
from solver.ride.spec import prepare  # noqa: E402

SPEC = ROOT / "examples" / "thesis_baseline_ride.yaml"


def baseline(realizations: int = 1):
    import yaml

    data = yaml.safe_load(SPEC.read_text())
    data["realizations"] = realizations
    return prepare(data, SPEC.parent)


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def scipy_ride_seconds(prep, slice_s: float = 0.02) -> tuple[float, int]:
    """What an engineer writes by hand: numpy RHS of eq. (33), solve_ivp RK45 at SLEDYNE's step."""
    from scipy.integrate import solve_ivp

    sysm, prof = prep.system, prep.profile
    Minv = np.linalg.inv(sysm.mass_matrix)
    n = sysm.n_dof
    K = np.concatenate([[0.0, 0.0], sysm.modal_stiffness])
    C = np.concatenate([[0.0, 0.0], sysm.modal_damping_coefficient])
    lev = np.array([s.lever for s in sysm.slippers])
    k = np.array([s.stiffness for s in sysm.slippers])
    c = np.array([s.damping for s in sysm.slippers])
    g = np.array([s.half_gap for s in sysm.slippers])
    off = np.array([s.offset for s in sysm.slippers])
    tracks = [prof.track_of(s.name) for s in sysm.slippers]
    x_st = np.arange(prof.n_stations) * prof.spacing
    rails = [prof.heights[0, tr] for tr in tracks]
    slopes = [np.diff(r) / prof.spacing for r in rails]
    v = float(prep.velocity.values[0])
    W = sysm.weight

    def rhs(t, y):
        eta, deta = y[:n], y[n:]
        X = v * t + off
        Y = np.array([np.interp(X[s], x_st, rails[s]) for s in range(len(lev))])
        i = np.minimum((X / prof.spacing).astype(int), prof.n_stations - 2)
        dY = np.array([slopes[s][i[s]] for s in range(len(lev))])
        r = eta[0] + lev * eta[1] - Y
        dbar = np.where(r >= g, r - g, np.where(r < -g, r + g, 0.0))
        contact = dbar != 0
        F = -k * dbar - contact * c * (deta[0] + lev * deta[1] - v * dY)
        f = -K * eta - C * deta
        f[0] += F.sum() - W
        f[1] += (lev * F).sum()
        return np.concatenate([deta, Minv @ f])

    y0 = np.zeros(2 * n)
    h = prof.spacing / (10 * v)
    t = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, slice_s), y0, method="RK45", max_step=h, rtol=1e-6, atol=1e-9)
    dt = time.perf_counter() - t
    return dt * prep.spec.duration / slice_s, sol.nfev


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="last line: one JSON object")
    ap.add_argument("--rides", type=int, default=256, help="ensemble size (default 256)")
    ap.add_argument("--threads", type=int, default=None, help="threads for the ensemble (default: all cores)")
    ap.add_argument("--repeat", type=int, default=5, help="repeats of the single-ride timing (best is kept)")
    ap.add_argument("--ensemble-repeat", type=int, default=3, help="repeats of the ensemble timing (best is kept)")
    ap.add_argument("--no-scipy", action="store_true", help="skip the solve_ivp comparison")
    ap.add_argument(
        "--convergence",
        type=int,
        default=0,
        metavar="RIDES",
        help="also: the peak distribution's convergence over RIDES rails (converged mode at h, h/2 and "
        "h/4, SLEDYNE mode at 10-80 steps a station; ~25 min for 12000 on 2 cores)",
    )
    ap.add_argument(
        "--sensitivity",
        action="store_true",
        help="also: peaks under a 1e-12 in change of z(0), and converged-mode refinement of the thesis ride (~30 s)",
    )
    args = ap.parse_args(argv)
    cores = os.cpu_count()
    kw = None

    prep1 = baseline(1)
    kw = prep1.ride_kwargs()
    t = time.perf_counter()
    res = ride(prep1.system, prep1.profile, history_every=0, **kw)
    first_call = time.perf_counter() - t
    steps = res.integration.n_steps
    single = best_of(lambda: ride(prep1.system, prep1.profile, history_every=0, **kw), args.repeat)
    single_hist = best_of(lambda: ride(prep1.system, prep1.profile, history_every=10, **kw), args.repeat)

    t = time.perf_counter()
    prepN = baseline(args.rides)
    build_s = time.perf_counter() - t
    simulate(prepN.system, prepN.profile, threads=args.threads, realizations=range(min(16, args.rides)), **kw)  # warm
    ens_s, ens = float("inf"), None
    for _ in range(args.ensemble_repeat):  # the best of a few: a shared VM's neighbours come and go
        t = time.perf_counter()
        ens, _ = simulate(prepN.system, prepN.profile, threads=args.threads, **kw)
        ens_s = min(ens_s, time.perf_counter() - t)
    rides_per_s = args.rides / ens_s
    diverged = int(ens.status.sum())

    scipy_s = nfev = None
    if not args.no_scipy:
        scipy_s, nfev = scipy_ride_seconds(prep1)

    out = {
        "ride": "thesis baseline (MX forebody deck, 6 modes, 4 slippers, k = 9.6e5 lbf/in, v = 2000 ft/s, t_f = 2.001 s)",
        "steps": steps,
        "modes": len(prep1.system.mode_numbers),
        "mass_points": len(prep1.system.stations),
        "first_call_s": first_call,
        "single_ride_ms": 1e3 * single,
        "single_ride_with_history_ms": 1e3 * single_hist,
        "ns_per_step_single": 1e9 * single / steps,
        "ensemble_rides": args.rides,
        "ensemble_s": ens_s,
        "rides_per_s": rides_per_s,
        "ns_per_lane_step": 1e9 * ens_s / (args.rides * steps) * (args.threads or cores),
        "diverged": diverged,
        "profile_build_s": build_s,
        "rides_per_s_including_profiles": args.rides / (ens_s + build_s),
        "cores": cores,
        "threads": args.threads or cores,
        "scipy_solve_ivp_s_per_ride": scipy_s,
        "scipy_rhs_evaluations_per_slice": nfev,
        "speedup_vs_scipy": (scipy_s / single) if scipy_s else None,
    }
    print(f"thesis baseline ride: {steps} steps, {out['modes']} modes, {out['mass_points']} mass points, {cores} cores")
    print(f"  first call (compile or cache load)  {first_call:8.2f} s")
    print(f"  single ride                          {1e3 * single:8.2f} ms  ({out['ns_per_step_single']:.0f} ns/step)")
    print(f"  single ride, histories every 10      {1e3 * single_hist:8.2f} ms")
    print(
        f"  ensemble of {args.rides:<5} rides             {ens_s:8.3f} s   {rides_per_s:8.0f} rides/s  ({diverged} diverged)"
    )
    print(
        f"  drawing their rails                  {build_s:8.3f} s   ({out['rides_per_s_including_profiles']:.0f} rides/s with it)"
    )
    if scipy_s:
        print(
            f"  solve_ivp (RK45, numpy RHS, scaled)  {scipy_s:8.1f} s/ride  -> {out['speedup_vs_scipy']:.0f}x slower than the kernel"
        )
    print("  (timings on a shared machine are contended; re-measure on a quiet one)")
    if args.sensitivity:
        out["sensitivity"] = sensitivity(prep1)
    if args.convergence:
        out["convergence"] = ensemble_convergence(args.convergence, args.threads)
    if args.json:
        print(json.dumps(out))
    return 0


def sensitivity(prep) -> dict:
    """How chaotic the thesis ride is: peaks after a 1e-12 in change of z(0), and converged mode's
    peak changes under step halving (docs/ride.md, "The ride is chaotic")."""
    from solver.ride.driver import initial_states

    kw = prep.ride_kwargs()
    y0 = initial_states(prep.system, prep.profile, prep.velocity, 0.0, "static")[0]
    base = ride(prep.system, prep.profile, history_every=1, **{**kw, "initial": y0})
    y1 = y0.copy()
    y1[0] += 1e-12
    moved = ride(prep.system, prep.profile, history_every=1, **{**kw, "initial": y1})
    diff = np.abs(moved.history.total - base.history.total).max(axis=1)
    scale = np.abs(base.history.total).max()
    first = {
        thr: float(base.history.t[np.argmax(diff > thr * scale)]) if (diff > thr * scale).any() else None
        for thr in (1e-9, 1e-6, 1e-3)
    }
    conv = ride(prep.system, prep.profile, history_every=0, **{**kw, "integrator": ConvergedOptions(max_refinements=3)})
    out = {
        "peaks": {n: base.peaks[n].force for n in base.peaks},
        "peaks_after_1e-12_in": {n: moved.peaks[n].force for n in moved.peaks},
        "histories_differ_after_s": first,
        "converged_levels": [(lv["step"], lv["relative_change"]) for lv in conv.integration.levels],
    }
    print("  sensitivity: z(0) + 1e-12 in changes the peaks from", {n: round(v) for n, v in out["peaks"].items()},
          "to", {n: round(v) for n, v in out["peaks_after_1e-12_in"].items()})  # fmt: skip
    print("  force histories part by 1e-9 / 1e-6 / 1e-3 of the peak after t =", list(first.values()), "s")
    print("  converged mode, peak change per halving:", [c for _, c in out["converged_levels"]])
    return out


def _mean_change(new: np.ndarray, old: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per slipper: the change of the mean peak from ``old`` to ``new`` (rides × slippers, the same
    rails) relative to the old mean, and its standard error from the paired differences."""
    d = new - old
    scale = old.mean(axis=0)
    return d.mean(axis=0) / scale, d.std(axis=0, ddof=1) / np.sqrt(len(d)) / scale


def ensemble_convergence(rides: int, threads: int | None) -> dict:
    """Whether the *distribution* of the thesis ride's peaks has converged (the pathwise peaks cannot:
    ``sensitivity``). Over the same ``rides`` rails: converged mode at h, h/2 and h/4 (the issue's 0.5 %
    criterion, on the ensemble mean with its standard error, for each halving), and SLEDYNE mode at 10,
    20, 40 and 80 steps a station against converged mode's h/4 (docs/ride.md, "In distribution")."""
    prep = baseline(rides)
    kw = prep.ride_kwargs()
    t = time.perf_counter()
    h_to_h4 = ConvergedOptions(max_refinements=2, min_refinements=2)  # all three levels, whatever the changes
    conv, _ = simulate(prep.system, prep.profile, threads=threads, **{**kw, "integrator": h_to_h4})
    conv_s = time.perf_counter() - t
    levels = [np.array(lv["peak_forces"]) for lv in conv.integration.levels]  # h, h/2, h/4
    finest = levels[-1]
    names = list(conv.slipper_names)
    steps = ("h", "h/2", "h/4")
    out = {
        "rides": rides,
        "slippers": names,
        "converged_s": conv_s,
        "converged_mean_peak": [lv.mean(axis=0).tolist() for lv in levels],
        "converged_halvings": [],
        "sledyne": {},
    }
    print(f"  ensemble convergence over {rides} rails (converged mode at h, h/2, h/4: {conv_s:.0f} s)")
    for k, (old, new) in enumerate(itertools.pairwise(levels)):
        change, se = _mean_change(new, old)
        out["converged_halvings"].append({"mean_change": change.tolist(), "se": se.tolist()})
        print(f"    converged, {steps[k]} -> {steps[k + 1]}: mean peak change (%, ± 1 SE)",
              " ".join(f"{n} {100 * c:+.3f}±{100 * e:.3f}" for n, c, e in zip(names, change, se, strict=True)))  # fmt: skip
    print(
        "    converged, mean peaks at h/4:",
        " ".join(f"{n} {m:.0f}" for n, m in zip(names, finest.mean(axis=0), strict=True)),
    )
    for sps in (10, 20, 40, 80):
        sledyne = SledyneOptions(steps_per_station=float(sps))
        ens, _ = simulate(prep.system, prep.profile, threads=threads, **{**kw, "integrator": sledyne})
        c, e = _mean_change(ens.peak_force, finest)
        out["sledyne"][sps] = {"mean_peak": ens.peak_force.mean(axis=0).tolist(), "vs_converged": c.tolist(),
                               "se": e.tolist()}  # fmt: skip
        print(f"    SLEDYNE, {sps:2d} steps a station: mean peaks vs converged h/4 (%):",
              " ".join(f"{100 * x:+.2f}±{100 * y:.2f}" for x, y in zip(c, e, strict=True)))  # fmt: skip
    return out


if __name__ == "__main__":
    sys.exit(main())
