"""The acceleration PSD by Welch's method: one-sided, in (input unit)²/Hz, with its overall and band rms.

G(f) is ``scipy.signal.welch`` with ``scaling="density"`` on a real record, so it is one-sided:
σ² = ∫₀^{fs/2} G df, with every bin but 0 Hz and fs/2 doubled. The record is cut into segments of
N_s samples (T_s = N_s/fs, so Δf = fs/N_s), each overlapping the next by N_o samples, detrended,
windowed and transformed; the K segment periodograms are averaged. With density scaling the
rectangle sum Σ G_k Δf is, per segment, the w²-weighted mean square of the detrended segment
(Parseval), so the rms below integrates by that sum, not by the trapezoid: each bin stands for the
band [f_k − Δf/2, f_k + Δf/2] (clipped to [0, fs/2]) and the bins tile [0, fs/2] exactly.

Computation: a stack's histories are cut into contiguous blocks of at most ``BLOCK_SAMPLES``
samples (and at least one block a thread), each block one ``scipy.signal.welch`` call, run in
threads: welch's FFT and its numpy array work release the GIL. With a constant or no detrend
each history's estimate does not depend on the others in its call, so the result is bit for bit
the single call's; a linear detrend fits all of a call's segments in one lstsq, whose rounding
depends on the others (~2e-15 relative, in the single call too). Small blocks also keep welch's
segment and spectrum arrays in cache and bound its memory.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

DETRENDS = ("constant", "linear", False)
BLOCK_SAMPLES = 2**20  # samples of a stack in one welch call (8 MB of input)


@dataclass(frozen=True)
class WelchSettings:
    """How the PSD is estimated.

    resolution: the requested bin spacing Δf in Hz; the segment is T_s = 1/Δf rounded to whole
        samples (the actual Δf = fs/N_s is reported on the result).
    segment: T_s in seconds instead (when given, ``resolution`` is not used).
    overlap: the fraction of a segment shared with the next, 0 ≤ overlap < 1; 0.5 is the usual
        choice for a Hann window (its squared window sums nearly flat at 50 %).
    window: any window name ``scipy.signal.get_window`` knows ("hann", "hamming", "boxcar", …).
    detrend: per segment, "constant" (the mean), "linear", or False (none).
    """

    resolution: float = 5.0
    segment: float | None = None
    overlap: float = 0.5
    window: str = "hann"
    detrend: str | bool = "constant"

    def __post_init__(self):
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ValueError(f"PSD resolution must be a positive number of Hz, got {self.resolution!r}")
        if self.segment is not None and not (self.segment > 0 and math.isfinite(self.segment)):
            raise ValueError(f"PSD segment must be a positive number of seconds, got {self.segment!r}")
        if not (0 <= self.overlap < 1):
            raise ValueError(f"PSD overlap must be a fraction in [0, 1), got {self.overlap!r}")
        if self.detrend not in DETRENDS:
            raise ValueError(f"PSD detrend must be one of {DETRENDS}, got {self.detrend!r}")
        try:
            scipy.signal.get_window(self.window, 8)
        except ValueError as exc:
            raise ValueError(f"unknown window {self.window!r}: {exc}") from None

    def segment_seconds(self) -> float:
        return self.segment if self.segment is not None else 1.0 / self.resolution


@dataclass(frozen=True)
class AccelerationPsd:
    """G(f) of one record or of a stack (…, n_freq), with the Welch figures actually used."""

    frequency: np.ndarray  # Hz, 0 … fs/2
    density: np.ndarray  # unit²/Hz, one-sided
    unit: str
    sample_rate: float
    segment_samples: int  # N_s
    overlap_samples: int  # N_o
    averages: int  # K, the segments averaged
    settings: WelchSettings
    notes: tuple[str, ...] = field(default=())

    @property
    def resolution(self) -> float:
        """Δf = fs/N_s, Hz."""
        return self.sample_rate / self.segment_samples

    def rms(self) -> np.ndarray:
        """The overall rms √(Σ G_k Δf), unit (an array over the leading axes of a stack)."""
        return np.sqrt(np.sum(self.density, axis=-1) * self.resolution)

    def band_rms(self, bands: Sequence[tuple[float, float]]) -> np.ndarray:
        """rms in each band (f_lo, f_hi): √(Σ w_k G_k Δf), w_k the fraction of bin k's band inside it."""
        weights = np.stack([self._bin_weights(lo, hi) for lo, hi in bands], axis=-1)
        return np.sqrt((self.density * self.resolution) @ weights)

    def _bin_weights(self, f_lo: float, f_hi: float) -> np.ndarray:
        if not (0 <= f_lo < f_hi):
            raise ValueError(f"a band needs 0 ≤ f_lo < f_hi, got ({f_lo!r}, {f_hi!r})")
        half = self.resolution / 2
        lo = np.maximum(self.frequency - half, 0.0)
        hi = np.minimum(self.frequency + half, self.sample_rate / 2)
        inside = np.clip(np.minimum(hi, f_hi) - np.maximum(lo, f_lo), 0.0, None)
        return inside / (hi - lo)

    def settings_summary(self) -> dict:
        """The settings as used, for a report: what a reader needs to repeat the estimate."""
        return {
            "method": "welch",
            "window": self.settings.window,
            "detrend": self.settings.detrend,
            "segment_s": self.segment_samples / self.sample_rate,
            "segment_samples": self.segment_samples,
            "overlap": self.overlap_samples / self.segment_samples,
            "overlap_samples": self.overlap_samples,
            "resolution_hz": self.resolution,
            "averages": self.averages,
            "sample_rate_hz": self.sample_rate,
            "one_sided": True,
            "density_unit": f"{self.unit}^2/Hz",
        }


def acceleration_psd(
    values,
    sample_rate: float,
    settings: WelchSettings = WelchSettings(),
    unit: str = "g",
    threads: int | None = None,
) -> AccelerationPsd:
    """G(f) of ``values`` (n samples, or a stack (…, n)) sampled at ``sample_rate`` Hz; a stack's
    histories run in blocks in up to ``threads`` threads (default: one per CPU)."""
    x = np.asarray(values, dtype=float)
    if x.shape[-1] < 2 or not np.all(np.isfinite(x)):
        raise ValueError("a PSD needs at least 2 finite samples")
    if not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise ValueError(f"sample rate must be a positive number of Hz, got {sample_rate!r}")
    n_seg, notes = _segment_samples(settings, sample_rate, x.shape[-1])
    n_over = min(round(settings.overlap * n_seg), n_seg - 1)
    f, G = _welch(x, sample_rate, settings, n_seg, n_over, threads)
    averages = 1 + (x.shape[-1] - n_seg) // (n_seg - n_over)
    if averages < 8:
        notes.append(
            f"only {averages} segment(s) averaged: each PSD bin scatters by about ±{100 / math.sqrt(averages):.0f} %"
        )
    return AccelerationPsd(f, G, unit, float(sample_rate), n_seg, n_over, averages, settings, tuple(notes))


def _welch(
    x: np.ndarray, sample_rate: float, settings: WelchSettings, n_seg: int, n_over: int, threads: int | None
) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.welch`` of each history of ``x``, the stack cut into contiguous blocks of
    histories run in threads; bit for bit the single call on the whole stack (but for a linear
    detrend's rounding, ~2e-15)."""

    def welch(block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return scipy.signal.welch(
            block,
            fs=sample_rate,
            window=settings.window,
            nperseg=n_seg,
            noverlap=n_over,
            detrend=settings.detrend,
            return_onesided=True,
            scaling="density",
            axis=-1,
        )

    stack = x.reshape(-1, x.shape[-1])
    h = stack.shape[0]
    workers = max(1, min(threads or os.cpu_count() or 1, h))
    blocks = min(h, max(workers, -(-stack.size // BLOCK_SAMPLES)))
    if blocks == 1:
        return welch(x)
    bounds = [h * b // blocks for b in range(blocks + 1)]
    G = np.empty((h, n_seg // 2 + 1))  # the one-sided bins of a real record

    def run(b: int) -> np.ndarray:
        fb, G[bounds[b] : bounds[b + 1]] = welch(stack[bounds[b] : bounds[b + 1]])
        return fb

    if workers == 1:
        freqs = [run(b) for b in range(blocks)]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            freqs = list(pool.map(run, range(blocks)))  # list(): a block's exception is raised here
    return freqs[0], G.reshape(*x.shape[:-1], G.shape[-1])


def _segment_samples(settings: WelchSettings, sample_rate: float, n: int) -> tuple[int, list[str]]:
    """N_s = round(T_s·fs); a record shorter than one segment is one segment (and says so)."""
    wanted = max(round(settings.segment_seconds() * sample_rate), 2)
    if wanted <= n:
        return wanted, []
    note = (
        f"the record ({n} samples, {n / sample_rate:.6g} s) is shorter than one segment "
        f"({wanted} samples, {wanted / sample_rate:.6g} s): one segment of the whole record, Δf = {sample_rate / n:.6g} Hz"
    )
    return n, [note]
