"""The acceleration PSD (solver/environment/psd.py) against what a one-sided density must give.

* Parseval, exact: a rectangular window, no overlap, no detrend and whole segments make Σ G Δf
  the mean square of the record itself, to rounding (1e-12).
* Parseval, statistical: Hann, 50 % overlap, mean removed per segment: the integrated PSD against
  the rms of the detrended record; 2²⁰ samples, the two weight the samples differently (Hann² at
  50 % overlap is not flat) and differ by ≈ 0.05 %; tolerance 0.3 % in rms.
* White noise of σ: G = 2σ²/fs one-sided, the mean over the bins within 0.5 % (the record's own
  variance scatters by √(2/n) = 0.14 %), and each bin scatters as K averaged Hann segments at
  50 % overlap predict, √(1.056/K) (Welch 1967), within 10 % (the std of 499 bins is itself ±3 %).
* A sine of amplitude A between bins: the band ±5 Δf around the line holds A²/2 within 1e-4 (the
  Hann window's leakage beyond 5 bins is below 1e-5).
* A stack cut into blocks of histories run in threads: bit for bit ``scipy.signal.welch`` called
  once on the whole stack, for a constant or no detrend (each history's estimate is computed
  alone in either call); within 1e-13 for a linear one (scipy's one lstsq over all the segments
  rounds each depending on the others: the single call differs from one history alone by ~2e-15).
"""

import math

import numpy as np
import pytest
import scipy.signal

from solver.environment import psd as psd_module
from solver.environment.octaves import octave_bands
from solver.environment.psd import WelchSettings, acceleration_psd

FS = 1000.0


def noise(n, sigma=1.0, seed=7):
    return sigma * np.random.default_rng(seed).standard_normal(n)


def test_parseval_exact_with_a_rectangular_window():
    x = noise(1000 * 64) + 0.3  # the mean stays: no detrend
    settings = WelchSettings(resolution=1.0, window="boxcar", overlap=0.0, detrend=False)
    p = acceleration_psd(x, FS, settings)
    assert p.averages == 64
    assert p.rms() ** 2 == pytest.approx(np.mean(x**2), rel=1e-12)


def test_parseval_hann_against_the_detrended_record():
    x = noise(2**20, sigma=1.5) + 4.0
    p = acceleration_psd(x, FS, WelchSettings(resolution=1.0))
    assert p.rms() == pytest.approx(scipy.signal.detrend(x, type="constant").std(), rel=3e-3)


def test_white_noise_level_and_scatter():
    sigma = 1.5
    p = acceleration_psd(noise(2**20, sigma), FS, WelchSettings(resolution=1.0))
    assert (p.segment_samples, p.overlap_samples, p.resolution) == (1000, 500, 1.0)
    assert p.averages == 1 + (2**20 - 1000) // 500
    inner = p.density[1:-1]  # 0 Hz holds only leakage after the mean is removed
    assert inner.mean() == pytest.approx(2 * sigma**2 / FS, rel=5e-3)
    assert inner.std() / inner.mean() == pytest.approx(math.sqrt(1.056 / p.averages), rel=0.10)


def test_sine_line_holds_half_the_squared_amplitude():
    A, f0 = 2.0, 50.37
    t = np.arange(200_000) / FS
    p = acceleration_psd(A * np.sin(2 * np.pi * f0 * t + 0.3), FS, WelchSettings(resolution=1.0))
    band = (f0 - 5 * p.resolution, f0 + 5 * p.resolution)
    assert p.band_rms([band])[0] ** 2 == pytest.approx(A**2 / 2, rel=1e-4)
    assert p.frequency[np.argmax(p.density)] == pytest.approx(50.0)  # the nearest bin


def test_band_rms_weighs_partial_bins_by_overlap():
    p = acceleration_psd(noise(20_000), FS, WelchSettings(resolution=10.0))
    G, df, k = p.density, p.resolution, 7
    fk = p.frequency[k]
    inside = p.band_rms([(fk - df / 4, fk + df / 4)])[0] ** 2
    assert inside == pytest.approx(G[k] * df / 2, rel=1e-12)
    span = p.band_rms([(fk, p.frequency[k + 3])])[0] ** 2
    assert span == pytest.approx((G[k] / 2 + G[k + 1] + G[k + 2] + G[k + 3] / 2) * df, rel=1e-12)
    # bands that tile [0, fs/2] hold the whole record, whatever their edges
    edges = [(0.0, 10.3), (10.3, 77.7), (77.7, FS / 2)]
    assert np.sum(p.band_rms(edges) ** 2) == pytest.approx(p.rms() ** 2, rel=1e-12)


def test_settings_are_the_ones_used():
    x = noise(1000)
    p = acceleration_psd(x, FS)  # defaults: Δf = 5 Hz, Hann, 50 %
    assert (p.segment_samples, p.overlap_samples, p.averages) == (200, 100, 9)
    s = p.settings_summary()
    assert s["window"] == "hann" and s["resolution_hz"] == 5.0 and s["segment_s"] == 0.2 and s["averages"] == 9
    assert s["density_unit"] == "g^2/Hz" and s["one_sided"]
    q = acceleration_psd(x, FS, WelchSettings(segment=0.3, overlap=0.25, window="hamming"))
    assert (q.segment_samples, q.overlap_samples, q.averages) == (300, 75, 1 + 700 // 225)
    f, G = scipy.signal.welch(x, FS, window="hamming", nperseg=300, noverlap=75)
    np.testing.assert_allclose(q.density, G, rtol=1e-14)
    np.testing.assert_allclose(q.frequency, f)


def test_short_record_and_few_averages_are_noted():
    p = acceleration_psd(noise(100), FS)
    assert p.segment_samples == 100 and p.averages == 1
    assert any("shorter than one segment" in n for n in p.notes)
    assert any("only 1 segment" in n for n in p.notes)
    with pytest.raises(ValueError, match="overlap"):
        WelchSettings(overlap=1.0)
    with pytest.raises(ValueError, match="unknown window"):
        WelchSettings(window="nonesuch")


def test_a_stack_is_one_psd_per_history():
    x = noise(3 * 4000).reshape(3, 4000)
    p = acceleration_psd(x, FS)
    assert p.density.shape == (3, p.frequency.size) and p.rms().shape == (3,)
    np.testing.assert_allclose(p.density[1], acceleration_psd(x[1], FS).density, rtol=1e-14)


@pytest.mark.parametrize("block_samples", [2**20, 3 * 4000])  # one block a thread; blocks of 3 histories
@pytest.mark.parametrize("threads", [1, 2, 3, 32])
def test_threaded_stack_is_the_single_call_bit_for_bit(monkeypatch, threads, block_samples):
    monkeypatch.setattr(psd_module, "BLOCK_SAMPLES", block_samples)
    x = noise(2 * 7 * 4000).reshape(2, 7, 4000) + 0.2
    for settings in (
        WelchSettings(),
        WelchSettings(resolution=3.0, overlap=0.25, window="hamming", detrend=False),
        WelchSettings(resolution=3.0, overlap=0.25, window="hamming", detrend="linear"),
    ):
        p = acceleration_psd(x, FS, settings, threads=threads)
        f, G = scipy.signal.welch(
            x,
            FS,
            window=settings.window,
            nperseg=p.segment_samples,
            noverlap=p.overlap_samples,
            detrend=settings.detrend,
            axis=-1,
        )
        assert p.density.shape == G.shape == (2, 7, f.size)
        np.testing.assert_array_equal(p.frequency, f)
        if settings.detrend == "linear":
            # scipy's linear detrend fits every segment of the call in one lstsq (LAPACK, many
            # right-hand sides), whose rounding depends on the columns beside each one: the single
            # call itself gives a history ~2e-15 apart from that history alone
            np.testing.assert_allclose(p.density, G, rtol=1e-13, atol=0)
        else:
            np.testing.assert_array_equal(p.density, G)


def test_octave_bands_are_base_two_and_contiguous():
    third = octave_bands(20.0, 2000.0, 3)
    centres = [b.centre for b in third]
    assert any(c == pytest.approx(1000.0, rel=1e-14) for c in centres)
    assert third[0].centre >= 20.0 and third[-1].centre == pytest.approx(2000.0, rel=1e-14)
    np.testing.assert_allclose([b.hi / b.lo for b in third], 2 ** (1 / 3), rtol=1e-14)
    np.testing.assert_allclose([a.hi for a in third[:-1]], [b.lo for b in third[1:]], rtol=1e-14)
    assert [round(b.centre, 6) for b in octave_bands(30.0, 1000.0, 1)] == [31.25, 62.5, 125, 250, 500, 1000]
    # even n: centres halfway between the odd-n centres (IEC 61260-1), 1000 Hz an edge
    half = octave_bands(500.0, 2000.0, 2)
    assert any(b.lo == pytest.approx(1000.0, rel=1e-14) for b in half)
