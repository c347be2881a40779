"""``sledyne environment SPEC --grids G[,G…]``: the payload environment of a ride or an ensemble.

Every realization of the ride spec is ridden with its history at every integration step; the
acceleration at each chosen grid and direction is recovered from it, in g, and processed as
``sledyne psd`` and ``sledyne srs`` process a record (solver/ride/environments.py): PSD, overall
and 1/3-octave g rms, SRS (maximax, positive, negative), peak |a|. Over an ensemble, per channel:
P50, P95/50 and the maximum (docs/environments.md). ``--test FILE.csv --column NAME`` processes a
measured record the same way and compares it with the ensemble's P95/50 band by band, in dB.
``--json`` prints every spectrum; ``--out DIR`` writes each channel's levels as CSV.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from cli.common import finite_json, print_json
from cli.main import UserError


def register(sub) -> None:
    from solver.environment.records import acceleration_units

    p = sub.add_parser("environment", help="PSD, SRS and their P50/P95-50 levels at chosen grids of a ride spec")
    p.add_argument("spec", help="ride spec (YAML/JSON); realizations: N gives the ensemble's levels")
    p.add_argument("--grids", required=True, help="comma-separated grid ids (planar ride: mass points)")
    p.add_argument("--directions", default="z", help="comma-separated basic directions x, y, z (default z)")
    p.add_argument("--q", type=float, default=10.0, help="SRS amplification Q = 1/(2ζ) (default 10)")
    p.add_argument("--octave", type=int, default=12, help="SRS natural frequencies per octave (default 12)")
    p.add_argument("--fmin", type=float, default=20.0, help="lowest SRS natural frequency and band, Hz (default 20)")
    p.add_argument("--fmax", type=float, default=None, help="highest, Hz (default f_s/10: the filter's 1 %% limit)")
    p.add_argument("--resolution", type=float, default=5.0, help="PSD bin spacing Δf, Hz (default 5)")
    p.add_argument("--overlap", type=float, default=0.5, help="PSD segment overlap, 0 ≤ F < 1 (default 0.5)")
    p.add_argument("--window", default="hann", help="PSD window (default hann)")
    p.add_argument("--test", metavar="FILE.csv", help="a measured accelerometer record to compare (time, channels)")
    p.add_argument("--column", help="the test record's channel column (with --test)")
    p.add_argument("--channel", help="the ride channel it is compared with, e.g. 61.z (default: the first)")
    p.add_argument("--units", choices=list(acceleration_units()), default="g", help="the test record's unit")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.add_argument("--out", metavar="DIR", help="write each channel's PSD and SRS levels as CSV")
    p.add_argument("--threads", type=int, default=None, help="threads for the rides (default: all cores)")
    p.set_defaults(run=run)


def channels_from(grids: str, directions: str):
    from solver.ride.environments import Channel

    try:
        ids = [int(g) for g in grids.split(",") if g.strip()]
    except ValueError:
        raise UserError(f"--grids: comma-separated grid ids, got {grids!r}") from None
    dirs = [d.strip() for d in directions.split(",") if d.strip()]
    return [Channel(g, d) for g in ids for d in dirs]


def run(args) -> int:
    from cli.ride import load_spec
    from solver.environment.psd import WelchSettings
    from solver.ride.environments import EnvironmentSettings, environment_summary, ride_environments
    from solver.ride.errors import RideDivergenceError, RideInputError
    from solver.ride.formulation import prepare_ride

    spec, base = load_spec(args.spec)
    channels = channels_from(args.grids, args.directions)
    t0 = time.perf_counter()
    try:
        settings = EnvironmentSettings(WelchSettings(args.resolution, None, args.overlap, args.window), args.q,
                                       args.octave, args.fmin, args.fmax)  # fmt: skip
        prepared = prepare_ride(spec, base)
        env = ride_environments(prepared, channels, settings, threads=args.threads)
        test = _test(args, env, settings) if args.test else None
    except (RideInputError, RideDivergenceError, ValueError) as exc:
        raise UserError(str(exc)) from None
    summary = environment_summary(env, prepared.notes) | {"elapsed_s": time.perf_counter() - t0}
    if test is not None:
        summary["test"] = test
    if args.out:
        summary["files"] = write_levels(Path(args.out), env)
    if args.json:
        print_json(finite_json(summary))
        return 0
    _print(summary)
    return 0


def _test(args, env, settings) -> dict:
    from cli.psd import load_record
    from solver.ride.environments import compare_record

    if not args.column:
        raise UserError("--test needs --column: the record's channel")
    channel = args.channel or env.channels[0].name
    if channel not in [c.name for c in env.channels]:
        raise UserError(f"--channel {channel!r} is not one of the ride's channels {[c.name for c in env.channels]}")
    args.file, args.time_column, args.resample = args.test, None, False
    record, notes = load_record(args)
    cmp = compare_record(env, channel, record, settings)
    bands = env.spectra.bands

    def margins(ms):
        return [{"lo_hz": b.lo, "centre_hz": b.centre, "hi_hz": b.hi, "max_db": m.max_db, "min_db": m.min_db}
                for b, m in zip(bands, ms, strict=True)]  # fmt: skip

    return {
        "file": args.test, "column": args.column, "channel": channel, "sample_rate_hz": record.sample_rate,
        "grms": float(cmp.spectra.rms), "peak_g": float(cmp.spectra.peak),
        "reference": "P95/50 of the ride ensemble", "db": "SRS 20·log10, PSD 10·log10 of test/reference",
        "srs_margin": margins(cmp.srs_margins), "psd_margin": margins(cmp.psd_margins),
        "srs_frequency_hz": cmp.spectra.srs_frequency, "srs_maximax": cmp.spectra.srs_maximax,
        "psd_frequency_hz": cmp.spectra.psd_frequency, "psd": cmp.spectra.psd, "notes": notes + list(cmp.spectra.notes),
    }  # fmt: skip


def write_levels(out: Path, env) -> list[str]:
    """<channel>_psd.csv and <channel>_srs.csv: frequency and each level (one realization: its spectrum)."""
    out.mkdir(parents=True, exist_ok=True)
    files = []
    s = env.spectra
    one = len(env.realizations) == 1
    for c, ch in enumerate(env.channels):
        for q, freq, unit in (("psd", s.psd_frequency, "g^2/Hz"), ("srs", s.srs_frequency, "g")):
            path = out / f"{ch.name}_{q}.csv"
            if one:
                values = s.psd[0, c] if q == "psd" else s.srs_maximax[0, c]
                header, table = f"f [Hz],{q} [{unit}]", np.column_stack([freq, values])
            else:
                lv = env.levels(q)[ch.name]
                header = f"f [Hz],p50 [{unit}],p95_50 [{unit}],max [{unit}]"
                table = np.column_stack([lv.frequency, lv.p50, lv.p95_50, lv.maximum])
            np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
            files.append(str(path))
    return files


def _print(s: dict) -> None:
    out = sys.stdout
    n = len(s["realizations"])
    psd, srs = s["settings"]["psd"], s["settings"]["srs"]
    out.write(f"environment: {n} realization(s), f_s = {s['sample_rate_hz']:.6g} Hz (every integration step), in g\n")
    out.write(f"  PSD: Welch, {psd['window']} window, Δf = {psd['resolution_hz']:.4g} Hz, {psd['averages']} averages; "
              f"SRS: absolute acceleration, Q = {srs['q']:g}, 1/{s['settings']['srs_octave']} octave, "
              f"{s['srs_frequency_hz'][0]:.4g}–{s['srs_frequency_hz'][-1]:.4g} Hz\n\n")  # fmt: skip
    level = "P50 / P95-50 / max" if n > 1 else "value"
    out.write(f"{'channel':>10} {'g rms (' + level + ')':>34} {'peak |a| g':>28}\n")
    for name, c in s["channels"].items():
        out.write(f"{name:>10} {_triple(c['grms']):>34} {_triple(c['peak_g']):>28}\n")
    if n > 1:
        out.write(f"\nSRS maximax P95/50 [g] at octaves:\n{'channel':>10}")
        f = np.asarray(s["srs_frequency_hz"])
        picks = list(range(0, len(f), max(1, int(s["settings"]["srs_octave"]))))
        out.write("".join(f"{f[i]:>10.4g}" for i in picks) + "  Hz\n")
        for name, c in s["channels"].items():
            lv = np.asarray(c["srs"]["p95_50"])
            fr = np.asarray(c["srs"]["frequency_hz"])
            out.write(f"{name:>10}" + "".join(f"{np.interp(f[i], fr, lv):>10.4g}" for i in picks) + "\n")
    if "test" in s:
        t = s["test"]
        out.write(f"\ntest {t['file']} column {t['column']!r} against {t['channel']}'s P95/50 "
                  f"({t['grms']:.4g} g rms, peak {t['peak_g']:.4g} g): SRS dB per 1/3 octave, max\n")  # fmt: skip
        out.write("".join(f"{m['centre_hz']:>8.4g}" for m in t["srs_margin"]) + "  Hz\n")
        out.write("".join(f"{m['max_db']:>8.1f}" for m in t["srs_margin"]) + "  dB\n")
    for note in s["notes"]:
        out.write(f"note: {note}\n")


def _triple(d: dict) -> str:
    if "p95_50" in d:
        return f"{d['median']:.4g} / {d['p95_50']:.4g} / {d['max']:.4g}"
    return f"{d['median']:.4g}" if d["median"] == d["max"] else f"{d['median']:.4g} / – / {d['max']:.4g}"
