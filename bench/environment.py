"""Environment speed: the SRS of one ride history, and the PSD + SRS of a 1,000-ride ensemble.

* single: one history of 48,000 samples at fs = 24 kHz (a 2 s ride), the SRS (Q = 10, residual
  included) at 60 natural frequencies on a 1/12-octave grid from 40 Hz (to 1210 Hz, under fs/10),
  best of ``--repeat``; target ≤ 20 ms. Baseline: Smallwood's recursion as a per-sample Python
  loop, timed at ``--baseline-frequencies`` natural frequencies and scaled to 60.
* ensemble: ``--rides`` rides × 4 channels × 48,000 samples (synthetic: noise and a half-sine
  shock per channel, drawn in chunks of ``--chunk`` rides; drawing is not timed), the PSD (Welch,
  the defaults: Hann, Δf = 5 Hz, 50 %) and the SRS as above of every history, then P50, P95/50 and
  the maximum per channel over the rides; target ≤ 10 s. Baseline: the same library calls one
  history and one natural frequency at a time (1-D ``welch`` and ``lfilter`` in Python loops),
  timed on ``--baseline-rides`` rides and scaled.

    python bench/environment.py [--rides 1000] [--json]

With ``--json`` the last line is one JSON object. Timings depend on the machine and on what else
runs on it; ``cpu_seconds`` is the process CPU time, so a wall time well above it means other work
was competing for the cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np
import scipy
import scipy.signal

from solver.environment.levels import environment_levels
from solver.environment.octaves import octave_frequencies
from solver.environment.psd import WelchSettings, acceleration_psd
from solver.environment.srs import shock_response_spectrum, smallwood_coefficients

FS = 24_000.0
SAMPLES = 48_000
CHANNELS = 4
Q = 10.0
FN = octave_frequencies(40.0, 1300.0, 12)[:60]


def ride_histories(rides: int, seed: int) -> np.ndarray:
    """(rides, 4, 48,000) g: 5 g rms noise and one 11 ms, 20–60 g half-sine shock per channel."""
    rng = np.random.default_rng(seed)
    x = 5.0 * rng.standard_normal((rides, CHANNELS, SAMPLES))
    n_pulse = round(0.011 * FS)
    pulse = np.sin(np.pi * np.arange(n_pulse) / n_pulse)
    starts = rng.integers(0, SAMPLES - n_pulse, size=(rides, CHANNELS))
    heights = rng.uniform(20.0, 60.0, size=(rides, CHANNELS))
    for r in range(rides):
        for c in range(CHANNELS):
            x[r, c, starts[r, c] : starts[r, c] + n_pulse] += heights[r, c] * pulse
    return x


# --- naive baselines ------------------------------------------------------------------------


def naive_srs_one_frequency(x: np.ndarray, fn: float) -> tuple[float, float]:
    """The recursion a sample at a time in Python, residual tail included."""
    b, a = smallwood_coefficients([fn], FS, Q)
    b0, b1, b2 = b[0].tolist()
    a1, a2 = a[0, 1:].tolist()
    values = x.tolist() + [0.0] * math.ceil(FS / FN.min())
    x1 = x2 = y1 = y2 = 0.0
    hi = lo = 0.0
    for xi in values:
        y = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        hi, lo = max(hi, y), min(lo, y)
        x2, x1, y2, y1 = x1, xi, y1, y
    return hi, -lo


def naive_environment(histories: np.ndarray) -> None:
    """One history and one natural frequency per library call."""
    b, a = smallwood_coefficients(FN, FS, Q)
    tail = np.zeros(math.ceil(FS / FN.min()))
    for h in histories.reshape(-1, SAMPLES):
        scipy.signal.welch(h, FS, window="hann", nperseg=round(FS / 5.0), noverlap=round(FS / 10.0))
        padded = np.concatenate([h, tail])
        for i in range(FN.size):
            y = scipy.signal.lfilter(b[i], a[i], padded)
            y.max(), y.min()


# --- timings --------------------------------------------------------------------------------


def time_single(repeat: int, baseline_frequencies: int) -> dict:
    x = ride_histories(1, seed=1)[0, 0]
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        shock_response_spectrum(x, FS, FN, Q)
        best = min(best, time.perf_counter() - t)
    t = time.perf_counter()
    for fn in FN[:baseline_frequencies]:
        naive_srs_one_frequency(x, fn)
    naive = (time.perf_counter() - t) / baseline_frequencies * FN.size
    return {
        "seconds": best,
        "target_s": 0.020,
        "met": best <= 0.020,
        "ns_per_sample_frequency": best / ((SAMPLES + math.ceil(FS / FN.min())) * FN.size) * 1e9,
        "naive_python_loop_seconds_scaled": naive,
        "naive_frequencies_timed": baseline_frequencies,
        "speedup": naive / best,
    }


def time_ensemble(rides: int, chunk: int, baseline_rides: int) -> dict:
    psd_s = srs_s = draw_s = 0.0
    cpu0 = time.process_time()
    densities, maximax = [], []
    for first in range(0, rides, chunk):
        t = time.perf_counter()
        x = ride_histories(min(chunk, rides - first), seed=1000 + first)
        t1 = time.perf_counter()
        psd = acceleration_psd(x, FS, WelchSettings())
        t2 = time.perf_counter()
        srs = shock_response_spectrum(x, FS, FN, Q)
        t3 = time.perf_counter()
        draw_s, psd_s, srs_s = draw_s + t1 - t, psd_s + t2 - t1, srs_s + t3 - t2
        densities.append(psd.density)
        maximax.append(srs.maximax)
    t = time.perf_counter()
    G, S = np.concatenate(densities), np.concatenate(maximax)
    for c in range(CHANNELS):
        environment_levels(psd.frequency[1:], G[:, c, 1:])  # 0 Hz holds only leakage: not a level
        environment_levels(FN, S[:, c])
    levels_s = time.perf_counter() - t
    cpu = time.process_time() - cpu0
    total = psd_s + srs_s + levels_s
    t = time.perf_counter()
    naive_environment(ride_histories(baseline_rides, seed=7))
    naive = (time.perf_counter() - t) / baseline_rides * rides
    return {
        "rides": rides,
        "histories": rides * CHANNELS,
        "seconds": total,
        "psd_seconds": psd_s,
        "srs_seconds": srs_s,
        "levels_seconds": levels_s,
        "drawing_seconds_untimed": draw_s,
        "cpu_seconds": cpu,
        "target_s": 10.0,
        "met": total <= 10.0 if rides == 1000 else None,  # the target is for 1,000 rides
        "seconds_scaled_to_1000_rides": total / rides * 1000,
        "srs_ns_per_sample_frequency": srs_s / (rides * CHANNELS * SAMPLES * FN.size) * 1e9,
        "naive_per_call_seconds_scaled": naive,
        "naive_rides_timed": baseline_rides,
        "speedup": naive / total,
        "psd": {"resolution_hz": psd.resolution, "averages": psd.averages, "bins": int(psd.frequency.size)},
    }


def _verdict(ens: dict) -> str:
    if ens["met"] is None:
        return f"{ens['seconds_scaled_to_1000_rides']:.1f} s scaled"
    return "met" if ens["met"] else "NOT met"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rides", type=int, default=1000)
    ap.add_argument("--chunk", type=int, default=10, help="rides drawn and processed at once")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-frequencies", type=int, default=2)
    ap.add_argument("--baseline-rides", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    grid = f"{FN.size} natural frequencies, 1/12 octave, {FN[0]:.0f}–{FN[-1]:.0f} Hz, Q = {Q:g}, residual"
    single = time_single(args.repeat, args.baseline_frequencies)
    print(
        f"single SRS: {SAMPLES} samples at {FS:.0f} Hz, {grid}: {1e3 * single['seconds']:.1f} ms "
        f"(target 20 ms: {'met' if single['met'] else 'NOT met'}; {single['ns_per_sample_frequency']:.2f} ns per sample and f_n); "
        f"per-sample Python loop {single['naive_python_loop_seconds_scaled']:.1f} s (scaled from {args.baseline_frequencies} f_n) -> x{single['speedup']:.0f}",
        flush=True,
    )
    ens = time_ensemble(args.rides, args.chunk, args.baseline_rides)
    print(
        f"ensemble: {args.rides} rides x {CHANNELS} channels x {SAMPLES} samples: {ens['seconds']:.1f} s "
        f"(PSD {ens['psd_seconds']:.1f} s, SRS {ens['srs_seconds']:.1f} s, levels {ens['levels_seconds']:.2f} s; cpu {ens['cpu_seconds']:.1f} s; "
        f"target 10 s for 1000 rides: {_verdict(ens)}); one call per history and f_n {ens['naive_per_call_seconds_scaled']:.1f} s "
        f"(scaled from {args.baseline_rides} rides) -> x{ens['speedup']:.2f}",
        flush=True,
    )
    info = {
        "bench": "environment",
        "grid": grid,
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "single": single,
        "ensemble": ens,
    }
    if args.json:
        print(json.dumps(info))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
