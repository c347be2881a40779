"""A million rides: the thesis baseline ride as a one-case study of R Monte Carlo realizations,
through ``sledyne study`` and the archive, with every process's peak memory and the archive's size.

For each R (default 10⁴ and 10⁵; ``--rides 1000000`` for the million) it writes the study spec
(examples/thesis_baseline_ride.yaml's ride as the base, seed 1980, one case), runs
``sledyne study SPEC --out DIR --quiet --json`` and reports

* the wall time (process start-up and the reduce step included), the study time the CLI reports
  (``elapsed_s``: the rides, without the reduce step), rides/s;
* every process's peak resident memory: each process of the CLI's tree is sampled from
  /proc/PID/status (VmHWM, the kernel's own high-water mark) every ``--poll`` s, and the largest
  peak of any process waited for (``getrusage(RUSAGE_CHILDREN)``) cross-checks it; "all" is the
  sum of the processes' peaks (an upper bound on what they held at once);
* the reduce step alone, run again in a process of its own (it is idempotent): its time and peak;
* bytes in the archive per ride (every file under DIR, by allocated blocks as ``du`` counts),
  with the array store, the Parquet tables and the database apart;
* the headline statistics of case 0: F1's peak force P99.99 ± its Maritz–Jarrett SE, and the
  Gumbel return level of 10⁴ rides, x_T = μ + β·(−ln(−ln(1 − 1/T))).

The reduce step streams (``SLEDYNE_REDUCE_STREAM_ABOVE``, default here 0: every R the same path,
so the growth with R compares like with like; ``--stream-above`` sets it).

Run: ``.venv/bin/python bench/million.py [--rides 10000 100000] [--workers N] [--chunk N] [--json]``.
R = 10⁶ takes about 17 minutes of both cores of the 2-core development host.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
GiB = float(1 << 30)


def study_spec(rides: int, chunk: int | None) -> dict:
    """The thesis baseline ride (its rail drawn per realization) as a one-case study of R rides."""
    base = yaml.safe_load((ROOT / "examples" / "thesis_baseline_ride.yaml").read_text())
    base["model"] = str(ROOT / "examples" / base["model"])
    base.pop("history", None)  # a study keeps peaks, not histories
    base["profile"].pop("seed", None)  # the study's seed draws the rails
    doc = {"name": f"million-{rides}", "base": base, "realizations": rides, "seed": 1980}
    if chunk:
        doc["chunk"] = chunk
    return doc


class PeakMonitor:
    """Peak RSS (VmHWM) of a process and its descendants, sampled from /proc while they live."""

    def __init__(self, pid: int, every: float):
        self.pid, self.every = pid, every
        self.peaks: dict[int, tuple[str, int]] = {}  # pid → (command, peak bytes)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stop.is_set():
            for pid in self._tree():
                peak = _vm_hwm(pid)
                if peak is not None and peak >= self.peaks.get(pid, ("", 0))[1]:
                    self.peaks[pid] = (_command(pid), peak)
            self._stop.wait(self.every)

    def _tree(self) -> list[int]:
        children: dict[int, list[int]] = {}
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                ppid = _ppid(int(entry))
                if ppid is not None:
                    children.setdefault(ppid, []).append(int(entry))
        out, todo = [], [self.pid]
        while todo:
            p = todo.pop()
            out.append(p)
            todo += children.get(p, [])
        return out


def _status_field(pid: int, key: str) -> str | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        return None
    return None


def _vm_hwm(pid: int) -> int | None:
    v = _status_field(pid, "VmHWM")
    return int(v.split()[0]) * 1024 if v else None


def _ppid(pid: int) -> int | None:
    v = _status_field(pid, "PPid")
    return int(v) if v else None


def _command(pid: int) -> str:
    try:
        parts = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    text = " ".join(p.decode(errors="replace") for p in parts if p)
    return text if len(text) < 90 else text[:87] + "..."


def run_measured(cmd: list[str], env: dict, every: float) -> tuple[float, str, dict[int, tuple[str, int]], int]:
    """(wall s, stdout, {pid: (command, peak RSS bytes)}, the command's own maximum RSS as wait4
    reports it: /usr/bin/time's %M where there is one, else getrusage(RUSAGE_CHILDREN), which is
    the largest of every child this process has waited for so far)."""
    timed = Path(tempfile.mkstemp(suffix=".maxrss")[1])
    wrap = ["/usr/bin/time", "-f", "%M", "-o", str(timed)] if Path("/usr/bin/time").exists() else []
    t0 = time.perf_counter()
    proc = subprocess.Popen(wrap + cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with PeakMonitor(proc.pid, every) as monitor:
        out, err = proc.communicate()
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err[-4000:]}")
    text = timed.read_text().strip().splitlines()
    timed.unlink()
    kib = int(text[-1]) if wrap and text else resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    peaks = {p: v for p, v in monitor.peaks.items() if not v[0].startswith("/usr/bin/time")}
    return wall, out, peaks, kib * 1024


def archive_bytes(out: Path) -> dict[str, int]:
    """Allocated bytes under the archive directory (as du counts them), by part."""
    parts = {"arrays": 0, "tables": 0, "database": 0, "other": 0}
    for directory, _, files in os.walk(out):
        for name in files:
            size = os.stat(Path(directory) / name).st_blocks * 512
            if name.endswith(".parquet"):
                parts["tables"] += size
            elif name.endswith(".h5"):
                parts["arrays"] += size
            elif ".db" in name or "sqlite" in name:
                parts["database"] += size
            else:
                parts["other"] += size
    parts["all"] = sum(parts.values())
    return parts


REDUCE_AGAIN = """
import sys, time
from archive.reduce import reduce
from archive.settings import ArchiveSettings
from archive.store import Archive
a = Archive.open(ArchiveSettings(data_dir=sys.argv[1]), migrate=False)
t0 = time.perf_counter()
reduce(a, a.list_studies().items[-1].id)
print(time.perf_counter() - t0)
a.close()
"""


def headline(doc: dict) -> dict:
    case = doc["cases"][0]
    st = case["statistics"]["F1.peak_force"]
    g = st["gumbel"]
    y = -math.log(-math.log1p(-1.0 / 1.0e4))
    return {
        "realizations": case["realizations"],
        "diverged": case["diverged"],
        "F1_peak_force_p99": st["p99"],
        "F1_peak_force_p99_99": st.get("p99_99"),
        "F1_peak_force_se_p99_99": st.get("se_p99_99"),
        "F1_peak_force_max": st["max"],
        "F1_gumbel_location": g["location"],
        "F1_gumbel_scale": g["scale"],
        "F1_gumbel_return_level_1e4": g["location"] + g["scale"] * y,
        "exceedance_points": len(st["exceedance"]["values"]),
    }


def measure(rides: int, args, tmp: Path) -> dict:
    spec = tmp / f"million-{rides}.yaml"
    spec.write_text(yaml.safe_dump(study_spec(rides, args.chunk)))
    out = tmp / f"archive-{rides}"
    env = dict(os.environ, **{"SLEDYNE_REDUCE_STREAM_ABOVE": str(args.stream_above)})
    cmd = [sys.executable, "-m", "cli", "study", str(spec), "--out", str(out), "--quiet", "--json"]
    if args.workers is not None:
        cmd += ["--workers", str(args.workers)]
    wall, stdout, peaks, children_peak = run_measured(cmd, env, args.poll)
    doc = json.loads(stdout)
    r_wall, r_out, r_peaks, _ = run_measured([sys.executable, "-c", REDUCE_AGAIN, str(out)], env, args.poll)
    size = archive_bytes(out)
    return {
        "rides": rides,
        "wall_s": wall,
        "study_s": doc.get("elapsed_s"),
        "rides_per_s": rides / doc["elapsed_s"] if doc.get("elapsed_s") else rides / wall,
        "processes": [{"pid": p, "command": c, "peak_rss": b} for p, (c, b) in sorted(peaks.items())],
        "peak_rss_max": max(b for _, b in peaks.values()),
        "peak_rss_sum": sum(b for _, b in peaks.values()),
        "children_maxrss": children_peak,
        "reduce_s": float(r_out.strip().splitlines()[-1]),
        "reduce_wall_s": r_wall,
        "reduce_peak_rss": max(b for _, b in r_peaks.values()),
        "archive_bytes": size,
        "bytes_per_ride": size["all"] / rides,
        "headline": headline(doc),
        "json_bytes": len(stdout),
    }


def report(rows: list[dict]) -> None:
    print(f"{'rides':>9} {'wall s':>8} {'study s':>8} {'rides/s':>8} {'peak GiB':>9} {'Σ peaks':>8} "
          f"{'reduce s':>9} {'reduce GiB':>10} {'B/ride':>7}")  # fmt: skip
    for r in rows:
        print(
            f"{r['rides']:>9,} {r['wall_s']:>8.1f} {r['study_s'] or math.nan:>8.1f} {r['rides_per_s']:>8.0f} "
            f"{r['peak_rss_max'] / GiB:>9.3f} {r['peak_rss_sum'] / GiB:>8.3f} {r['reduce_s']:>9.2f} "
            f"{r['reduce_peak_rss'] / GiB:>10.3f} {r['bytes_per_ride']:>7.0f}"
        )
    for r in rows:
        h = r["headline"]
        print(f"\nR = {r['rides']:,}: processes (peak RSS):")
        for p in r["processes"]:
            print(f"  {p['peak_rss'] / GiB:7.3f} GiB  pid {p['pid']}: {p['command']}")
        print(f"  the command's max RSS as wait4 reports it: {r['children_maxrss'] / GiB:.3f} GiB")
        print(f"  archive: {', '.join(f'{k} {v / 1e6:.1f} MB' for k, v in r['archive_bytes'].items())}")
        se = h["F1_peak_force_se_p99_99"]
        print(
            f"  F1 peak force: P99 {h['F1_peak_force_p99']:.1f}, P99.99 {h['F1_peak_force_p99_99'] or math.nan:.1f}"
            f" ± {se if se is not None else math.nan:.1f} lbf (MJ SE), max {h['F1_peak_force_max']:.1f};"
            f" Gumbel μ {h['F1_gumbel_location']:.1f}, β {h['F1_gumbel_scale']:.2f},"
            f" 10⁴-ride return level {h['F1_gumbel_return_level_1e4']:.1f} lbf; {h['diverged']} diverged"
        )
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        k = math.log(b["rides"] / a["rides"])
        print(
            f"\ngrowth {a['rides']:,} → {b['rides']:,} rides: wall ∝ R^{math.log(b['wall_s'] / a['wall_s']) / k:.2f}, "
            f"peak RSS ∝ R^{math.log(b['peak_rss_max'] / a['peak_rss_max']) / k:.2f}, "
            f"reduce time ∝ R^{math.log(b['reduce_s'] / a['reduce_s']) / k:.2f}, "
            f"reduce peak ∝ R^{math.log(b['reduce_peak_rss'] / a['reduce_peak_rss']) / k:.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rides", type=int, nargs="+", default=[10_000, 100_000], help="R values (one study each)")
    ap.add_argument("--workers", type=int, default=None, help="passed to sledyne study (default: its own)")
    ap.add_argument("--chunk", type=int, default=None, help="realizations per chunk (default: the spec's)")
    ap.add_argument("--stream-above", type=int, default=0, help="SLEDYNE_REDUCE_STREAM_ABOVE for the studies")
    ap.add_argument("--poll", type=float, default=0.2, help="seconds between memory samples")
    ap.add_argument("--keep", type=Path, default=None, help="keep the archives under this directory")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-warmup", action="store_true", help="skip the 256-ride study run first (not reported)")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        where = args.keep or Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        if not args.no_warmup:  # compiled kernels loaded or compiled once, outside the measurements
            measure(256, args, Path(tmp))
        for rides in args.rides:
            rows.append(measure(rides, args, where))
            if not args.json:
                print(f"R = {rides:,}: {rows[-1]['wall_s']:.1f} s", file=sys.stderr)
    if args.json:
        print(json.dumps({"runs": rows}, indent=2))
    else:
        report(rows)


if __name__ == "__main__":
    main()
