"""``sledyne psd FILE.csv --column NAME``: the acceleration PSD of one accelerometer channel.

FILE is a CSV with a header row, a time column (s; the first, or ``--time-column``) and channels
(solver/environment/records.py). The channel is converted to g from the unit ``--units`` states
(g assumed, and said, when it is not given); the PSD is Welch's, one-sided, in g²/Hz, with the
window, segment, overlap, Δf and the number of averages reported (docs/environments.md). Prints
the overall g rms and the 1/3-octave band rms; ``--json`` gives every bin. The record helpers here
are shared with ``sledyne srs``.
"""

from __future__ import annotations

import sys

from cli.common import finite_json, print_json
from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("psd", help="acceleration PSD (Welch) of an accelerometer CSV channel, in g²/Hz")
    add_record_arguments(p)
    p.add_argument("--resolution", type=float, default=5.0, help="bin spacing Δf, Hz (segment 1/Δf; default 5)")
    p.add_argument("--segment", type=float, default=None, help="segment length, s (instead of --resolution)")
    p.add_argument(
        "--overlap", type=float, default=0.5, help="overlap of consecutive segments, 0 ≤ F < 1 (default 0.5)"
    )
    p.add_argument("--window", default="hann", help="window name, as scipy.signal.get_window (default hann)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.set_defaults(run=run)


def add_record_arguments(p) -> None:
    """FILE, the channel, its time column, its unit and resampling: the record arguments of psd and srs."""
    from solver.environment.records import acceleration_units

    p.add_argument("file", help="CSV: a header row, a time column (s) and channel columns")
    p.add_argument("--column", required=True, help="the channel's header name")
    p.add_argument("--time-column", default=None, help="the time column's header name (default: the first column)")
    p.add_argument(
        "--units", choices=list(acceleration_units()), default=None, help="the channel's unit (default: g, noted)"
    )
    p.add_argument("--resample", action="store_true", help="interpolate non-uniform times onto a uniform grid")


def load_record(args):
    """The channel in g, with notes on what was assumed or done; record errors as user errors."""
    from solver.environment.records import G_UNIT, RecordError, read_record

    unit = args.units or G_UNIT
    try:
        record = read_record(args.file, args.column, unit, args.time_column, resample=args.resample)
    except RecordError as exc:
        raise UserError(str(exc)) from None
    notes = list(record.notes)
    if args.units is None:
        notes.insert(0, "units: g (assumed: --units not given)")
    return record.in_g(), notes


def record_summary(args, record) -> dict:
    return {
        "file": args.file,
        "column": args.column,
        "input_unit": args.units or "g",
        "unit": "g",
        "sample_rate_hz": record.sample_rate,
        "samples": int(record.values.size),
        "duration_s": record.duration,
    }


def run(args) -> int:
    from solver.environment.octaves import octave_bands
    from solver.environment.psd import WelchSettings, acceleration_psd

    record, notes = load_record(args)
    try:
        settings = WelchSettings(args.resolution, args.segment, args.overlap, args.window)
        psd = acceleration_psd(record.values, record.sample_rate, settings, unit="g")
    except ValueError as exc:
        raise UserError(str(exc)) from None
    notes += list(psd.notes)
    top = record.sample_rate / 2 / 2 ** (1 / 6)  # the last band's upper edge inside fs/2
    bands = octave_bands(2 * psd.resolution, top, 3) if 2 * psd.resolution <= top else []
    band_rms = psd.band_rms(bands) if bands else []
    summary = {
        **record_summary(args, record),
        "settings": psd.settings_summary(),
        "grms": float(psd.rms()),
        "bands": [
            {"lo_hz": b.lo, "centre_hz": b.centre, "hi_hz": b.hi, "grms": float(r)}
            for b, r in zip(bands, band_rms, strict=True)
        ],
        "frequency_hz": psd.frequency,
        "psd": psd.density,
        "notes": notes,
    }
    if args.json:
        print_json(finite_json(summary))
        return 0
    _print(summary)
    return 0


def _print(s: dict) -> None:
    out, st = sys.stdout, s["settings"]
    out.write(
        f"psd: {s['file']} column {s['column']!r}: {s['samples']} samples at {s['sample_rate_hz']:.6g} Hz ({s['duration_s']:.6g} s), in g\n"
    )
    out.write(
        f"  Welch: {st['window']} window, segment {st['segment_s']:.6g} s ({st['segment_samples']} samples), "
        f"overlap {100 * st['overlap']:.3g} %, Δf = {st['resolution_hz']:.6g} Hz, {st['averages']} averages, detrend {st['detrend']}\n"
    )
    out.write(f"  overall {s['grms']:.6g} g rms (one-sided PSD integrated 0 … {s['sample_rate_hz'] / 2:.6g} Hz)\n\n")
    if s["bands"]:
        out.write(f"{'1/3 oct Hz':>11} {'from':>9} {'to':>9} {'g rms':>11}\n")
        for b in s["bands"]:
            out.write(f"{b['centre_hz']:>11.4g} {b['lo_hz']:>9.4g} {b['hi_hz']:>9.4g} {b['grms']:>11.4e}\n")
    for note in s["notes"]:
        out.write(f"note: {note}\n")
