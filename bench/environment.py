"""Environment speed: the SRS of one ride history, and the PSD + SRS of a 1,000-ride ensemble.

* single: one history of 48,000 samples at fs = 24 kHz (a 2 s ride), the SRS (Q = 10, residual
  included) at 60 natural frequencies on a 1/12-octave grid from 40 Hz (to 1210 Hz, under fs/10),
  best of ``--repeat``; target ≤ 20 ms. Baselines in the same process: the previous
  implementation (one ``scipy.signal.lfilter`` call per natural frequency over the input and its
  zero tail, then max and min), best of ``--repeat``; and Smallwood's recursion as a per-sample
  Python loop, timed at ``--baseline-frequencies`` natural frequencies and scaled to 60.
* ensemble: ``--rides`` rides × 4 channels × 48,000 samples (synthetic: noise and a half-sine
  shock per channel, drawn in chunks of ``--chunk`` rides; drawing is not timed), the PSD (Welch,
  the defaults: Hann, Δf = 5 Hz, 50 %) and the SRS as above of every history (each with its
  histories in ``--threads`` threads, default one per CPU), then P50, P95/50 and the maximum per
  channel over the rides; target ≤ 10 s. Baselines: the previous PSD (one ``scipy.signal.welch``
  call on each chunk, single-threaded), timed on every chunk beside the threaded one and compared
  with it bit for bit; and the previous PSD with the previous (``lfilter``) SRS, timed on
  ``--baseline-rides`` rides and scaled; its peaks are compared with the kernel's.

    python bench/environment.py [--rides 1000] [--threads N] [--json]

``first_call_seconds`` is the kernel's first call in the process: its compilation (about a second)
when ``solver/environment/__pycache__`` holds no cache of it, else the cache's loading. With
``--json`` the last line is one JSON object. Timings depend on the machine and on what else runs
on it; ``cpu_seconds`` is the process CPU time, so a wall time well above it means other work was
competing for the cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numba
import numpy as np
import scipy
import scipy.signal

from solver.environment.levels import environment_levels
from solver.environment.octaves import octave_frequencies
from solver.environment.psd import WelchSettings, acceleration_psd
from solver.environment.srs import shock_response_spectrum, smallwood_coefficients
from solver.environment.srs_kernel import srs_peaks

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


def lfilter_srs(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The previous implementation: the zero tail appended, one ``lfilter`` call per natural
    frequency over every history of the stack, then max and −min of the response; (h, 60) each."""
    b, a = smallwood_coefficients(FN, FS, Q)
    stack = x.reshape(-1, x.shape[-1])
    stack = np.concatenate([stack, np.zeros((stack.shape[0], math.ceil(FS / FN.min())))], axis=-1)
    positive, negative = np.empty((stack.shape[0], FN.size)), np.empty((stack.shape[0], FN.size))
    for i in range(FN.size):
        y = scipy.signal.lfilter(b[i], a[i], stack, axis=-1)
        positive[:, i], negative[:, i] = y.max(axis=-1), -y.min(axis=-1)
    return positive, negative


def peak_difference(srs, positive: np.ndarray, negative: np.ndarray) -> float:
    """The largest |kernel − lfilter| relative to the lfilter peak."""
    got = np.concatenate([srs.positive.reshape(-1, FN.size), srs.negative.reshape(-1, FN.size)])
    ref = np.concatenate([positive, negative])
    return float(np.max(np.abs(got - ref) / np.abs(ref)))


# --- timings --------------------------------------------------------------------------------


def first_call() -> float:
    """The kernel's first call in this process: compiling it, or loading its cache."""
    t = time.perf_counter()
    srs_peaks(np.zeros((1, 1)), 0, np.zeros((5, 12)), np.empty(9 * 12), np.empty((1, 1)), np.empty((1, 1)), 0, 1)
    return time.perf_counter() - t


def best_of(repeat: int, fn) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def time_single(repeat: int, baseline_frequencies: int) -> dict:
    x = ride_histories(1, seed=1)[0, 0]
    best = best_of(repeat, lambda: shock_response_spectrum(x, FS, FN, Q))
    old = best_of(repeat, lambda: lfilter_srs(x))
    t = time.perf_counter()
    for fn in FN[:baseline_frequencies]:
        naive_srs_one_frequency(x, fn)
    naive = (time.perf_counter() - t) / baseline_frequencies * FN.size
    return {
        "seconds": best,
        "target_s": 0.020,
        "met": best <= 0.020,
        "ns_per_sample_frequency": best / ((SAMPLES + math.ceil(FS / FN.min())) * FN.size) * 1e9,
        "lfilter_seconds": old,
        "speedup_over_lfilter": old / best,
        "max_relative_difference_to_lfilter": peak_difference(shock_response_spectrum(x, FS, FN, Q), *lfilter_srs(x)),
        "naive_python_loop_seconds_scaled": naive,
        "naive_frequencies_timed": baseline_frequencies,
        "speedup_over_python_loop": naive / best,
    }


def single_call_psd(x: np.ndarray) -> np.ndarray:
    """The previous PSD: one ``scipy.signal.welch`` call on the whole stack, one thread."""
    s = WelchSettings()
    n_seg = round(FS / s.resolution)
    return scipy.signal.welch(
        x, FS, window=s.window, nperseg=n_seg, noverlap=round(s.overlap * n_seg), detrend=s.detrend, axis=-1
    )[1]


def time_ensemble(rides: int, chunk: int, baseline_rides: int, threads: int | None) -> dict:
    psd_s = srs_s = draw_s = old_psd_all = 0.0
    psd_identical = True
    cpu0 = time.process_time()
    densities, maximax = [], []
    for first in range(0, rides, chunk):
        t = time.perf_counter()
        x = ride_histories(min(chunk, rides - first), seed=1000 + first)
        t1 = time.perf_counter()
        psd = acceleration_psd(x, FS, WelchSettings(), threads=threads)
        t2 = time.perf_counter()
        srs = shock_response_spectrum(x, FS, FN, Q, threads=threads)
        t3 = time.perf_counter()
        draw_s, psd_s, srs_s = draw_s + t1 - t, psd_s + t2 - t1, srs_s + t3 - t2
        cpu_timed = time.process_time()
        t = time.perf_counter()
        old = single_call_psd(x)  # the baseline: not in the total nor in its CPU time
        old_psd_all += time.perf_counter() - t
        cpu0 += time.process_time() - cpu_timed
        psd_identical = psd_identical and np.array_equal(old, psd.density)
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
    x = ride_histories(baseline_rides, seed=7)
    t = time.perf_counter()
    single_call_psd(x)
    t1 = time.perf_counter()
    positive, negative = lfilter_srs(x)
    t2 = time.perf_counter()
    old_psd, old_srs = (t1 - t) / baseline_rides * rides, (t2 - t1) / baseline_rides * rides
    difference = peak_difference(shock_response_spectrum(x, FS, FN, Q, threads=threads), positive, negative)
    return {
        "rides": rides,
        "histories": rides * CHANNELS,
        "seconds": total,
        "psd_seconds": psd_s,
        "psd_single_call_seconds": old_psd_all,
        "psd_speedup_over_single_call": old_psd_all / psd_s,
        "psd_identical_to_single_call": psd_identical,
        "seconds_with_single_call_psd": total - psd_s + old_psd_all,
        "srs_seconds": srs_s,
        "levels_seconds": levels_s,
        "drawing_seconds_untimed": draw_s,
        "cpu_seconds": cpu,
        "target_s": 10.0,
        "met": total <= 10.0 if rides == 1000 else None,  # the target is for 1,000 rides
        "seconds_scaled_to_1000_rides": total / rides * 1000,
        "srs_ns_per_sample_frequency": srs_s / (rides * CHANNELS * SAMPLES * FN.size) * 1e9,
        "threads": threads or os.cpu_count(),
        "lfilter_seconds_scaled": old_psd + old_srs + levels_s,
        "lfilter_srs_seconds_scaled": old_srs,
        "lfilter_rides_timed": baseline_rides,
        "speedup_over_lfilter": (old_psd + old_srs + levels_s) / total,
        "srs_speedup_over_lfilter": old_srs / srs_s,
        "max_relative_difference_to_lfilter": difference,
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
    ap.add_argument("--threads", type=int, default=None, help="PSD and SRS threads (default: one per CPU)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-frequencies", type=int, default=2)
    ap.add_argument("--baseline-rides", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    grid = f"{FN.size} natural frequencies, 1/12 octave, {FN[0]:.0f}–{FN[-1]:.0f} Hz, Q = {Q:g}, residual"
    compiled = first_call()
    print(f"kernel first call (compile, or load its cache): {compiled:.2f} s", flush=True)
    single = time_single(args.repeat, args.baseline_frequencies)
    print(
        f"single SRS: {SAMPLES} samples at {FS:.0f} Hz, {grid}: {1e3 * single['seconds']:.2f} ms "
        f"(target 20 ms: {'met' if single['met'] else 'NOT met'}; {single['ns_per_sample_frequency']:.2f} ns per sample and f_n); "
        f"lfilter {1e3 * single['lfilter_seconds']:.1f} ms -> x{single['speedup_over_lfilter']:.1f} "
        f"(peaks within {single['max_relative_difference_to_lfilter']:.1e}); "
        f"per-sample Python loop {single['naive_python_loop_seconds_scaled']:.1f} s (scaled from {args.baseline_frequencies} f_n) "
        f"-> x{single['speedup_over_python_loop']:.0f}",
        flush=True,
    )
    ens = time_ensemble(args.rides, args.chunk, args.baseline_rides, args.threads)
    print(
        f"ensemble: {args.rides} rides x {CHANNELS} channels x {SAMPLES} samples: {ens['seconds']:.1f} s "
        f"(PSD {ens['psd_seconds']:.2f} s, SRS {ens['srs_seconds']:.2f} s, both in {ens['threads']} threads, levels {ens['levels_seconds']:.2f} s; "
        f"cpu {ens['cpu_seconds']:.1f} s; target 10 s for 1000 rides: {_verdict(ens)}); "
        f"with the single-call PSD {ens['seconds_with_single_call_psd']:.1f} s (PSD {ens['psd_single_call_seconds']:.2f} s "
        f"-> x{ens['psd_speedup_over_single_call']:.2f}, {'identical' if ens['psd_identical_to_single_call'] else 'DIFFERENT'}); "
        f"with the lfilter SRS {ens['lfilter_seconds_scaled']:.1f} s (SRS {ens['lfilter_srs_seconds_scaled']:.1f} s, scaled from "
        f"{args.baseline_rides} rides) -> x{ens['speedup_over_lfilter']:.1f}, SRS x{ens['srs_speedup_over_lfilter']:.0f} "
        f"(peaks within {ens['max_relative_difference_to_lfilter']:.1e})",
        flush=True,
    )
    info = {
        "bench": "environment",
        "grid": grid,
        "first_call_seconds": compiled,
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "numba": numba.__version__,
        },
        "single": single,
        "ensemble": ens,
    }
    if args.json:
        print(json.dumps(info))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
