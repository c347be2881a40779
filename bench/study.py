"""Study speed: the thesis study (6 single rides incl. modes and static analyses) and the
6,000-ride ensemble, through the archive, as ``sledyne study`` runs them.

Prints wall times, rides/s, and the archive's overhead: the time not spent inside the chunk
executor (``solver.study.ensemble.run_chunk``: profile generation, integration, strain energies),
as a fraction of the total. Also the time to expand and validate a 10⁵-ride study.

And the kernel's own throughput, measured in this process as ``bench/ride.py`` measures it (the
thesis baseline ride, 256 rails drawn beforehand, all cores, the best of 3), before the studies and
after each ensemble run, and each ensemble run's rides/s as a fraction of the better of the two
kernel figures beside it; ``study_over_kernel`` is the median of those (issue 18's target: at least
0.85). The development host's speed drifts by a third within minutes, which is why each run is set
against the kernel measured next to it: compare only figures of one run. Against the better of the
two the ratio is low whenever the host's speed changed between them, so the median against their
mean (``study_over_kernel_mean``) is printed beside it.

Run: ``.venv/bin/python bench/study.py [--workers N] [--ensemble-only] [--repeat N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def run_cli(spec: Path, out: Path, workers: int | None) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "cli", "study", str(spec), "--out", str(out), "--quiet", "--json"]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    return wall, json.loads(proc.stdout)


def worker_accounting(out: Path) -> tuple[float, float]:
    """(Σ chunk-executor seconds, Σ over workers of their busy span from first claim to last
    result) for the newest study in the archive: the difference is archive and queue time."""
    from collections import defaultdict

    from archive.settings import ArchiveSettings
    from archive.store import Archive

    archive = Archive.open(ArchiveSettings(data_dir=out), migrate=False)
    try:
        study = archive.list_studies().items[-1]
        spans = defaultdict(list)
        inside = 0.0
        for m in archive.study_runs(study.id):
            inside += m.run.summary["seconds"]
            spans[m.run.worker].append((m.run.started_at, m.run.finished_at))
        busy = sum((max(f for _, f in v) - min(st for st, _ in v)).total_seconds() for v in spans.values())
        return inside, busy
    finally:
        archive.close()


def expansion_seconds() -> tuple[float, int]:
    from solver.study.spec import StudySpec, plan

    doc = yaml.safe_load((ROOT / "examples" / "thesis_ensemble.yaml").read_text())
    doc["base"]["model"] = str(ROOT / "examples" / "mx_forebody_a.bdf")
    doc["grid"] = [{"name": "k", "path": "slippers.stiffness", "values": [1e5 * (i + 1) for i in range(100)]}]
    doc["realizations"] = 1000  # 100 cases × 1000 = 10⁵ rides
    t0 = time.perf_counter()
    p = plan(StudySpec.model_validate(doc))
    return time.perf_counter() - t0, p.n_rides


def kernel_rides_per_s(rides: int = 256, repeat: int = 3) -> float:
    """``bench/ride.py``'s ensemble figure: the thesis baseline ride over ``rides`` rails drawn
    beforehand, all cores, the best of ``repeat`` (after a warm-up)."""
    sys.path.insert(0, str(ROOT))
    from bench.ride import baseline, best_of
    from solver.ride.driver import simulate

    prep = baseline(rides)
    kw = prep.ride_kwargs()
    simulate(prep.system, prep.profile, realizations=range(min(16, rides)), **kw)  # warm
    return rides / best_of(lambda: simulate(prep.system, prep.profile, **kw), repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None, help="passed to sledyne study (default: its own)")
    ap.add_argument("--ensemble-only", action="store_true", help="skip the 6-ride thesis study")
    ap.add_argument("--repeat", type=int, default=1, help="runs of the ensemble study (the best is kept)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    figures = {}
    kernel = [kernel_rides_per_s()]
    ratios = []  # each ensemble run against the better of the kernel figures just before and after it
    ratios_mean = []  # … and against their mean
    names = ["thesis_ensemble"] * max(1, args.repeat)
    if not args.ensemble_only:
        names.insert(0, "thesis_study")
    with tempfile.TemporaryDirectory() as tmp:
        for i, name in enumerate(names):
            out = Path(tmp) / f"{name}-{i}"
            wall, doc = run_cli(ROOT / "examples" / f"{name}.yaml", out, args.workers)
            rides = sum(c["realizations"] for c in doc["cases"])
            inside, busy = worker_accounting(out)
            print(
                f"{name:<16} {rides:>5} rides: {wall:6.2f} s wall (process start-up included), "
                f"{doc['elapsed_s']:6.2f} s study, {rides / doc['elapsed_s']:8,.0f} rides/s; "
                f"chunk executor {inside:6.2f} s summed over workers"
            )
            if name == "thesis_ensemble":
                kernel.append(kernel_rides_per_s())
                ratios.append(rides / doc["elapsed_s"] / max(kernel[-2:]))
                ratios_mean.append(rides / doc["elapsed_s"] / np.mean(kernel[-2:]))
                print(
                    f"  kernel before / after it: {kernel[-2]:,.0f} / {kernel[-1]:,.0f} rides/s: {ratios[-1]:.2f} of the better, "
                    f"{ratios_mean[-1]:.2f} of their mean"
                )
            if name in figures and figures[name]["study_s"] <= doc["elapsed_s"]:
                continue  # a repeat that was no faster
            figures[name] = {
                "rides": rides,
                "wall_s": wall,
                "study_s": doc["elapsed_s"],
                "rides_per_s": rides / doc["elapsed_s"],
                "solver_s_summed_over_workers": inside,
                "worker_busy_s": busy,
            }
    ens = figures["thesis_ensemble"]
    figures["kernel_rides_per_s"] = max(kernel)
    figures["kernel_rides_per_s_measured"] = kernel
    figures["study_over_kernel_runs"] = ratios
    figures["study_over_kernel"] = float(np.median(ratios))
    figures["study_over_kernel_mean_runs"] = ratios_mean
    figures["study_over_kernel_mean"] = float(np.median(ratios_mean))
    print(
        "kernel (bench/ride.py's ensemble, this process, before, between and after the runs): "
        + " / ".join(f"{k:,.0f}" for k in kernel)
        + f" rides/s; the ensemble study reaches {figures['study_over_kernel']:.2f} of the kernel (the median of its "
        f"runs, each against the better kernel figure beside it; target 0.85), {figures['study_over_kernel_mean']:.2f} "
        "against their mean"
    )
    overhead = max(0.0, 1.0 - ens["solver_s_summed_over_workers"] / ens["worker_busy_s"])
    figures["archive_overhead_fraction"] = overhead
    print(
        f"archive overhead in the ensemble: {100 * overhead:.1f} % of the workers' busy time "
        f"(claims, array files, DB rows; target < 10 %); the rest of the wall time is process start-up"
    )
    t, n = expansion_seconds()
    figures["expand_validate_s"], figures["expand_rides"] = t, n
    print(f"expanding and validating a {n:,}-ride study (100 cases × 1000): {t:.3f} s")
    if args.json:
        print(json.dumps(figures))


if __name__ == "__main__":
    main()
