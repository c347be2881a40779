"""Benchmark the 3-D ride (printed, not a timed test).

The ride: the bundled MX forebody deck reduced at four slippers F1, F2, A1, A2 (z and y each) with
20 fixed-interface modes (n = 28), k = 9.6e5 lbf/in and ε = 1/8 in vertically and sideways,
200 lbf·s/in dampers, v = 2000 ft/s, t_f = 2.001 s, the thesis baseline's Monte Carlo rail (one
track per slipper, straight sideways), 10 steps a station: 48,030 steps. Prints, for each kernel
(``solver.ride.spatial.integrator.KERNELS``; the generic one is the baseline, in the same process):

- compile / cache-load cost (the first ride in this process);
- a single ride, ms (``ride()``: checks, static start, kernel, results; no histories);
- ensemble throughput, rides/s, on all cores, best of ``--repeat`` rounds over every kernel (and
  ``--lanes`` width) in turn, so a change of the machine's load reaches them all alike (the static
  start, NumPy, is in it; ``--rest`` starts at rest instead);
- the ratio to the generic kernel (``unfused`` is the ``fast`` plan in the phase-by-phase loop with
  the lane-by-lane observer: the kernel before the fused step, for a before/after in one process);
- the NumPy static start of the ensemble alone.

``--lanes 16,8`` compares lanes a batch (default: the driver's); the configurations are then named
``kernel/lanes``.

``--breakdown``: instead, CPU time a lane-step of one thread riding ``--lanes`` (default 16) lanes from
rest in the ``fast`` kernel, against the same loop compiled without the observer, without the step
(only the shared values ``_at``), and the ``unfused`` kernel: where the time goes. It times the
one-batch loop (``_ride_batch``); ensembles without histories ride their batches a vector group at a
time (``_ride_groups``), which has no such variants.

``--json``: the last line is one JSON object with ``rides_per_s`` (the default kernel) and per kernel.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.fe.io import load_model  # noqa: E402
from solver.rail.spec import build_profile  # noqa: E402
from solver.ride.spatial import integrator  # noqa: E402
from solver.ride.spatial.equations import external_load, static_state  # noqa: E402
from solver.ride.spatial.ride import _rails_at as rails_at  # noqa: E402
from solver.ride.spatial.ride import contact_tracks, ride, simulate, spatial_arrays  # noqa: E402
from solver.ride.spatial.system import SlipperLaw, build_spatial_system  # noqa: E402

SPEC = ROOT / "examples" / "thesis_baseline_ride.yaml"
V, DURATION = 24000.0, 2.001


def sled(n_modes: int = 20):
    data = yaml.safe_load(SPEC.read_text())
    model = load_model(ROOT / "examples" / "mx_forebody_a.bdf")
    grids = data["slippers"]["grids"]
    laws = [SlipperLaw(name, grid, 9.6e5, 0.125, 200.0, 9.6e5, 0.125, 200.0) for name, grid in grids.items()]
    t = time.perf_counter()
    system = build_spatial_system(model, laws, n_modes=n_modes)
    reduce_s = time.perf_counter() - t
    xs = [model.xyz[model.grid_index[g], 0] for g in grids.values()]
    return system, data["profile"], max(xs) - min(xs), reduce_s


def rails(profile_spec, reach, n):
    return build_profile(profile_spec, velocity=V, duration=DURATION, units="in-lbf-s", slipper_offset_forward=reach,
                         n_realizations=n)  # fmt: skip


def static_start(system, profile):
    """The ensemble's static start as ``simulate`` takes it (rails under the contacts at X̄ = 0, weight)."""
    heights, tracks, _ = contact_tracks(system, profile)
    arrays = spatial_arrays(system, tracks)
    rail, _ = rails_at(heights, arrays, 0.0, profile.spacing)
    return static_state(system, rail, external_load(system, gravity=386.088))


OBSERVE_CALL = """        diverged += observe(t1, h, y, fnew, ws, tag, contacts, slipper_of, lateral, bound, obs, work.per_slipper,
                            peak, peak_acc, status, div)  # fmt: skip
"""
PECE_CALL = """            pece(y, work.yp, work.fp, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], fnew, work.rails, ws, work.acc, tag,
                 v, c, work.fraction, work.load, contacts, mats)  # fmt: skip
"""


def breakdown(system, spec, reach, lanes: int, repeat: int) -> None:
    """Profiling variants of the generated loop (module docstring); prints ns a lane-step."""
    from solver.ride.spatial import codegen
    from solver.ride.spatial import ride as driver

    shared, at, rk4, loop, groups = integrator._loop_sources()
    assert OBSERVE_CALL in loop and PECE_CALL in loop, "the integrator's loop changed: update the breakdown"

    def sources(body):
        return (shared, at, rk4, body, groups)

    variants = {
        "unfused": ("unfused", (integrator._pece_source(), *sources(loop))),
        "fast": ("fast", sources(loop)),
        "fast, no observer": ("fast", sources(loop.replace(OBSERVE_CALL, ""))),
        "only _at": ("fast", sources(loop.replace(OBSERVE_CALL, "").replace(PECE_CALL, "            pass\n"))),
    }
    profile = rails(spec, reach, lanes)
    kw = dict(velocity=V, duration=DURATION, initial="rest", threads=1, lanes=lanes)
    real, width = driver.ride_batch, driver.WIDTH
    driver.WIDTH = lanes  # the one-batch loop (_ride_batch), whose calls the variants remove
    try:
        for name, (kind, source) in variants.items():

            def run(*a, kind=kind, source=source):
                return codegen.load(a[10], a[11], a[12], a[13], kind, source)._ride_batch(*a)

            driver.ride_batch = run
            steps = driver.simulate(system, profile, **kw)[0].n_steps  # compiled or loaded
            cpu = []
            for _ in range(repeat):
                t = time.thread_time()
                driver.simulate(system, profile, **kw)
                cpu.append(time.thread_time() - t)
            ns = 1e9 * min(cpu) / (lanes * steps)
            print(f"  {name:18s} {ns:6.0f} ns a lane-step (CPU time, one thread, {lanes} lanes)")
    finally:
        driver.ride_batch, driver.WIDTH = real, width


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="last line: one JSON object")
    ap.add_argument("--rides", type=int, default=64, help="ensemble size (default 64)")
    ap.add_argument("--threads", type=int, default=None, help="threads for the ensemble (default: all cores)")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of each timing (the best is kept)")
    ap.add_argument("--kernels", default="generic,unfused,exact,fast", help="comma-separated (default: all)")
    ap.add_argument("--lanes", default=None, help="lanes a batch, comma-separated (default: the driver's)")
    ap.add_argument("--modes", type=int, default=20, help="fixed-interface modes (default 20)")
    ap.add_argument("--rest", action="store_true", help="start at rest (leave the NumPy static start out)")
    ap.add_argument("--breakdown", action="store_true", help="where a lane-step's time goes (module docstring)")
    args = ap.parse_args(argv)
    system, spec, reach, reduce_s = sled(args.modes)
    if args.breakdown:
        breakdown(system, spec, reach, int(args.lanes or 16), max(args.repeat, 5))
        return 0
    one, many = rails(spec, reach, 1), rails(spec, reach, args.rides)
    kw = dict(velocity=V, duration=DURATION, initial="rest" if args.rest else "static")
    print(f"3-D ride: n = {system.n_dof} ({system.n_boundary} boundary), {len(system.contacts)} contacts, "
          f"{args.rides} rides, {os.cpu_count()} cores; reduction {reduce_s:.2f} s")  # fmt: skip
    results, peaks = {}, {}
    widths = [int(x) for x in args.lanes.split(",")] if args.lanes else [None]
    configs = [(k, w) for k in args.kernels.split(",") for w in widths]
    label = {c: c[0] if len(widths) == 1 else f"{c[0]}/{c[1]}" for c in configs}
    for kernel in dict.fromkeys(k for k, _ in configs):
        integrator.KERNEL = kernel
        t = time.perf_counter()
        ens, _ = ride(system, one, history_every=0, **kw)
        first = time.perf_counter() - t
        single = best_of(lambda: ride(system, one, history_every=0, **kw), args.repeat)
        for k, w in configs:
            if k == kernel:
                results[label[k, w]] = dict(first_call_s=first, single_ride_ms=1e3 * single, steps=ens.n_steps,
                                            lanes=w, rides_per_s=0.0)  # fmt: skip
                simulate(system, rails(spec, reach, 16), threads=args.threads, lanes=w, **kw)  # its variant compiled
    for _ in range(args.repeat):  # rounds over every configuration: the machine's load changes slowly
        for k, w in configs:
            integrator.KERNEL = k
            t = time.perf_counter()
            peaks[label[k, w]] = simulate(system, many, threads=args.threads, lanes=w, **kw)[0]
            r = results[label[k, w]]
            r["rides_per_s"] = max(r["rides_per_s"], args.rides / (time.perf_counter() - t))
    for name, r in results.items():
        r["diverged"] = int(peaks[name].status.sum())
        print(f"  {name:10s} first ride {r['first_call_s']:7.2f} s (compile or cache load), single ride "
              f"{r['single_ride_ms']:8.1f} ms, ensemble {r['rides_per_s']:7.1f} rides/s ({r['steps']} steps, "
              f"{r['diverged']} diverged)")  # fmt: skip
    base_name = next((label[c] for c in configs if c[0] == "generic"), None)
    if base_name:
        base = results[base_name]["rides_per_s"]
        for kernel, r in results.items():
            r["ratio_to_generic"] = r["rides_per_s"] / base
            top = np.abs(peaks[base_name].peak_force() - peaks[kernel].peak_force()).max()
            r["max_peak_difference_lbf"] = float(top)
            print(
                f"  {kernel:10s} × {r['ratio_to_generic']:.2f} the generic kernel; peaks differ by up to {top:.4g} lbf"
            )
    start_s = best_of(lambda: static_start(system, many), args.repeat)
    print(f"  static start (NumPy, one thread) {start_s:.3f} s for {args.rides} rides")
    default = integrator.KERNELS[0]
    if args.json:
        main_result = results.get(label.get((default, widths[0]), ""), next(iter(results.values())))
        out = {"rides_per_s": main_result["rides_per_s"], "kernels": results,
               "rides": args.rides, "lanes": args.lanes, "reduction_s": reduce_s, "static_start_s": start_s}  # fmt: skip
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
