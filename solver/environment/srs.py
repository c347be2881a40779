"""The shock response spectrum of absolute acceleration, by Smallwood's ramp-invariant recursive filter.

A base-excited single-degree-of-freedom oscillator of natural frequency f_n and quality factor
Q (ζ = 1/(2Q)) responds to the base acceleration ẍ_b with the absolute acceleration ÿ; sampled
at Δt = 1/fs and with ẍ_b taken as straight between samples, the response at the samples follows
exactly the recursion (D. O. Smallwood, "An improved recursive formula for calculating shock
response spectra", Shock and Vibration Bulletin 51, 1981; the coefficients of T. Irvine's and of
pyyeti's ``srs`` codes):

    ÿ_i = b₀ẍ_i + b₁ẍ_{i−1} + b₂ẍ_{i−2} − a₁ÿ_{i−1} − a₂ÿ_{i−2},

with ω = 2πf_n, ω_d = ω√(1 − ζ²), E = e^{−ζωΔt}, K = ω_dΔt, C = E cos K, S = E sin K, S′ = S/K:
b = (1 − S′, 2(S′ − C), E² − S′) and a = (1, −2C, E²). The oscillator is at rest before the
first sample. The spectrum is the largest positive ÿ, the largest negative ÿ (as a magnitude)
and the larger of the two (maximax), per f_n.

Accuracy: the samples are exact for a piecewise-linear input, but the peak falls between samples:
the sampled peak of a sinusoid at f_n is low by up to 1 − cos(πf_n/fs), 4.9 % at fs = 10 f_n and
1.2 % at 20 f_n. Natural frequencies at or above fs/2 are refused; above fs/10 a note says so.

Residual: by default the input is followed by zeros for at least one period of the lowest f_n
(the input ramps to zero over the first Δt of the tail), so the free decay after the input ends
counts: the free response's largest positive and negative values fall within one period.

Computation: ``srs_kernel``, compiled by numba, runs the recursion at all the natural frequencies
side by side (SIMD lanes) and keeps only the peaks, with ``lfilter``'s operations in ``lfilter``'s
order; a stack's histories run in threads.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from solver.environment.srs_kernel import LANES, WORK_ROWS, srs_peaks

NOTE_ABOVE = 10.0  # fs/f_n below this: the note on the between-samples peak
REFUSE_ABOVE = 2.0  # fs/f_n at or below this: refused (the oscillator cannot be sampled)
PAD = 32  # doubles (256 bytes) between two threads' work rows


@dataclass(frozen=True)
class ShockSpectrum:
    """The SRS of one record, or of a stack (…, n_freq), with what it was computed with."""

    frequency: np.ndarray  # natural frequencies f_n, Hz
    positive: np.ndarray  # max ÿ, unit
    negative: np.ndarray  # |min ÿ|, unit
    q: float
    sample_rate: float
    residual_samples: int  # zeros appended after the input (0: primary response only)
    unit: str = "g"
    notes: tuple[str, ...] = field(default=())

    @property
    def maximax(self) -> np.ndarray:
        return np.maximum(self.positive, self.negative)

    @property
    def damping(self) -> float:
        """ζ = 1/(2Q)."""
        return 1.0 / (2.0 * self.q)

    def settings_summary(self) -> dict:
        return {
            "method": "smallwood ramp-invariant recursive filter, absolute acceleration",
            "q": self.q,
            "damping": self.damping,
            "sample_rate_hz": self.sample_rate,
            "residual": self.residual_samples > 0,
            "residual_s": self.residual_samples / self.sample_rate,
            "unit": self.unit,
        }


def smallwood_coefficients(frequency, sample_rate: float, q: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """b and a, each (m, 3), of the absolute-acceleration recursion for each natural frequency."""
    fn = np.asarray(frequency, dtype=float)
    zeta = 1.0 / (2.0 * q)
    omega = 2.0 * np.pi * fn
    dt = 1.0 / sample_rate
    E = np.exp(-zeta * omega * dt)
    K = omega * math.sqrt(1.0 - zeta**2) * dt
    C = E * np.cos(K)
    Sp = E * np.sin(K) / K
    b = np.stack([1.0 - Sp, 2.0 * (Sp - C), E**2 - Sp], axis=-1)
    a = np.stack([np.ones_like(C), -2.0 * C, E**2], axis=-1)
    return b, a


def shock_response_spectrum(
    values,
    sample_rate: float,
    frequency,
    q: float = 10.0,
    residual: bool = True,
    unit: str = "g",
    threads: int | None = None,
) -> ShockSpectrum:
    """The SRS of ``values`` (n samples, or a stack (…, n)) at the natural frequencies ``frequency``;
    a stack's histories run in up to ``threads`` threads (default: one per CPU)."""
    x = np.asarray(values, dtype=float)
    fn = np.atleast_1d(np.asarray(frequency, dtype=float))
    notes = _check(x, sample_rate, fn, q)
    tail = math.ceil(sample_rate / fn.min()) if residual else 0
    b, a = smallwood_coefficients(fn, sample_rate, q)
    stack = np.ascontiguousarray(x.reshape(-1, x.shape[-1]))
    positive, negative = _peaks(stack, b, a, tail, threads)
    shape = (*x.shape[:-1], fn.size)
    return ShockSpectrum(
        fn, positive.reshape(shape), negative.reshape(shape), float(q), float(sample_rate), tail, unit, tuple(notes)
    )


def _peaks(
    stack: np.ndarray, b: np.ndarray, a: np.ndarray, tail: int, threads: int | None
) -> tuple[np.ndarray, np.ndarray]:
    """max ÿ and −min ÿ, each (h, m), of h histories at m natural frequencies, the input followed
    by ``tail`` zeros: the compiled kernel (``srs_kernel``), the histories cut into contiguous
    blocks run in threads (the kernel releases the GIL)."""
    h, m = stack.shape[0], b.shape[0]
    coef = np.zeros((5, -(-m // LANES) * LANES))  # whole blocks of lanes; the padding stays at ÿ = 0
    coef[:, :m] = b[:, 0], b[:, 1], b[:, 2], a[:, 1], a[:, 2]
    positive, negative = np.empty((h, m)), np.empty((h, m))
    workers = max(1, min(threads or os.cpu_count() or 1, h))
    bounds = [h * w // workers for w in range(workers + 1)]

    # one work row a thread, written every sample: rows PAD doubles apart, so that no two threads
    # write one cache line (false sharing; adjacent-line prefetchers fetch 128-byte pairs)
    work = np.empty((workers, WORK_ROWS * LANES + PAD))

    def run(w: int) -> None:
        srs_peaks(stack, tail, coef, work[w, :-PAD], positive, negative, bounds[w], bounds[w + 1])

    if workers == 1:
        run(0)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(run, range(workers)))  # list(): a kernel's exception is raised here
    return positive, negative


def _check(x: np.ndarray, sample_rate: float, fn: np.ndarray, q: float) -> list[str]:
    if x.shape[-1] < 1 or not np.all(np.isfinite(x)):
        raise ValueError("an SRS needs at least one sample, all finite")
    if not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise ValueError(f"sample rate must be a positive number of Hz, got {sample_rate!r}")
    if not (q > 0.5 and math.isfinite(q)):
        raise ValueError(f"Q must be finite and above 0.5 (an underdamped oscillator, ζ < 1), got {q!r}")
    if fn.size == 0 or not np.all((fn > 0) & np.isfinite(fn)):
        raise ValueError("natural frequencies must be positive and finite")
    top = float(fn.max())
    if top * REFUSE_ABOVE >= sample_rate:
        raise ValueError(
            f"natural frequency {top:.6g} Hz is at or above half the sample rate ({sample_rate / 2:.6g} Hz): "
            "the oscillator cannot be sampled"
        )
    if top * NOTE_ABOVE > sample_rate:
        return [
            f"natural frequencies above fs/10 = {sample_rate / 10:.6g} Hz (up to {top:.6g} Hz): the sampled peak "
            f"may be low by up to {100 * (1 - math.cos(math.pi * top / sample_rate)):.1f} % (it falls between samples)"
        ]
    return []
