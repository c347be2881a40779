"""``sledyne srs FILE.csv --column NAME``: the shock response spectrum of one accelerometer channel.

The channel is read and converted to g as by ``sledyne psd`` (cli/psd.py). The SRS is of absolute
acceleration, by Smallwood's ramp-invariant recursive filter, at natural frequencies on a 1/n-octave
grid from ``--fmin`` up to ``--fmax`` (default fs/10, the filter's accuracy limit), with Q
(ζ = 1/(2Q)) and the residual response (a free-decay tail of one period of the lowest natural
frequency) unless ``--no-residual`` (docs/environments.md). Prints maximax, positive and negative
peaks in g; ``--json`` gives every natural frequency with the settings and notes.
"""

from __future__ import annotations

import sys

from cli.common import finite_json, print_json
from cli.main import UserError
from cli.psd import add_record_arguments, load_record, record_summary

MAX_ROWS = 40  # plain output: a longer grid is thinned (the JSON always has every row)


def register(sub) -> None:
    p = sub.add_parser(
        "srs", help="shock response spectrum (absolute acceleration, Smallwood) of an accelerometer CSV channel"
    )
    add_record_arguments(p)
    p.add_argument("--q", type=float, default=10.0, help="quality factor Q = 1/(2ζ) (default 10)")
    p.add_argument("--octave", type=int, default=12, help="natural frequencies every 1/n octave (default 12)")
    p.add_argument("--fmin", type=float, default=10.0, help="lowest natural frequency, Hz (default 10)")
    p.add_argument("--fmax", type=float, default=None, help="highest natural frequency, Hz (default fs/10)")
    p.add_argument("--no-residual", action="store_true", help="primary response only (no free-decay tail)")
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    from solver.environment.octaves import octave_frequencies
    from solver.environment.srs import shock_response_spectrum

    record, notes = load_record(args)
    fmax = args.fmax if args.fmax is not None else record.sample_rate / 10
    try:
        fn = octave_frequencies(args.fmin, fmax, args.octave)
        srs = shock_response_spectrum(record.values, record.sample_rate, fn, args.q, residual=not args.no_residual)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    settings = {**srs.settings_summary(), "octave": args.octave, "fmin_hz": args.fmin, "fmax_hz": fmax}
    values = record.values - record.values.mean()
    summary = {
        **record_summary(args, record),
        "settings": settings,
        "grms": float((values @ values / values.size) ** 0.5),
        "peak_g": float(abs(record.values).max()),
        "frequency_hz": srs.frequency,
        "maximax": srs.maximax,
        "positive": srs.positive,
        "negative": srs.negative,
        "notes": notes + list(srs.notes),
    }
    if args.json:
        print_json(finite_json(summary))
        return 0
    _print(summary)
    return 0


def _print(s: dict) -> None:
    out, st = sys.stdout, s["settings"]
    residual = f"residual included ({st['residual_s']:.6g} s free decay)" if st["residual"] else "primary only"
    out.write(
        f"srs: {s['file']} column {s['column']!r}: {s['samples']} samples at {s['sample_rate_hz']:.6g} Hz ({s['duration_s']:.6g} s), in g\n"
    )
    out.write(
        f"  absolute acceleration, Q = {st['q']:.6g} (ζ = {st['damping']:.4g}), 1/{st['octave']} octave, {residual}\n"
    )
    out.write(f"  record: {s['grms']:.6g} g rms (mean removed), peak |a| = {s['peak_g']:.6g} g\n\n")
    f = s["frequency_hz"]
    step = -(-len(f) // MAX_ROWS)
    out.write(f"{'f_n Hz':>10} {'maximax g':>12} {'positive g':>12} {'negative g':>12}\n")
    for i in range(0, len(f), step):
        out.write(f"{f[i]:>10.4g} {s['maximax'][i]:>12.5g} {s['positive'][i]:>12.5g} {s['negative'][i]:>12.5g}\n")
    if step > 1:
        out.write(f"(one row in {step} of {len(f)} natural frequencies; --json has all)\n")
    for note in s["notes"]:
        out.write(f"note: {note}\n")
