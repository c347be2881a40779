"""The SRS (solver/environment/srs.py) against references computed independently here.

* Exactness: for an input straight between samples the ramp-invariant recursion is exact at the
  samples; the reference is that piecewise-linear input propagated through the oscillator by the
  matrix exponential of its state equations (scipy.linalg.expm), not by Smallwood's formula.
  Tolerance 1e-12 relative to the peak (rounding).
* A half-sine pulse (50 g, 11 ms, fs = 50 kHz): the oscillator integrated by solve_ivp (DOP853,
  rtol 1e-12) on the continuous pulse. At the sample instants the SRS matches within 1e-5 (the
  pulse is straight between samples in the filter: −(πΔt/T)²/12 = −2.7e-6); against the continuous
  peak it is low by at most the documented 1 − cos(πf_n/fs), plus the same 1e-5.
* A steady sine at resonance: ÿ = A·|H(f_n)| = A·Q·√(1 + 1/Q²), within 3e-4 (sampling ≤ 1.2e-4 at
  fs = 200 f_n, the straight-line input 0.8e-4, the start-up transient e^{−ζω·1 s} = e^{−31}).
* The compiled kernel against ``scipy.signal.lfilter`` running the same recursion on the input with
  its zero tail appended: within 1e-12 of each peak (the operations and their order are the same,
  so the two agree bit for bit where scipy is built without FMA contraction, as its x86-64 wheels
  are; the tolerance covers a build that contracts).
"""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from scipy.integrate import solve_ivp

from solver.environment.octaves import octave_frequencies
from solver.environment.srs import shock_response_spectrum, smallwood_coefficients

Q = 10.0
ZETA = 1 / (2 * Q)


def ramp_response(x, fs, fn):
    """ÿ at the samples of the input straight between samples (zero at t = −Δt), oscillator at rest."""
    w, dt = 2 * np.pi * fn, 1 / fs
    # state (z, ż, u, u̇) with z the displacement relative to the base and u the base acceleration
    M = np.zeros((4, 4))
    M[0, 1], M[1, 0], M[1, 1], M[1, 2], M[2, 3] = 1, -w * w, -2 * ZETA * w, -1, 1
    step = scipy.linalg.expm(M * dt)[:2]
    xe, s, out = np.concatenate([[0.0], x]), np.zeros(2), []
    for i in range(x.size):
        s = step @ np.array([s[0], s[1], xe[i], (xe[i + 1] - xe[i]) / dt])
        out.append(-(w * w * s[0] + 2 * ZETA * w * s[1]))
    return np.array(out)


@pytest.mark.parametrize("fn", [10.0, 300.0, 2000.0, 4000.0])
def test_exact_at_the_samples_for_a_piecewise_linear_input(fn):
    fs = 10_000.0
    x = np.random.default_rng(3).standard_normal(400)
    y = ramp_response(x, fs, fn)
    r = shock_response_spectrum(x, fs, [fn], q=Q, residual=False)
    scale = np.abs(x).max()  # rounding: relative to the input (a 10 Hz oscillator's peak is 20× smaller)
    assert abs(r.positive[0] - y.max()) <= 1e-12 * scale
    assert abs(r.negative[0] + y.min()) <= 1e-12 * scale


def test_residual_is_the_free_decay_with_the_input_zero():
    fs, fn = 10_000.0, 50.0
    x = np.sin(2 * np.pi * fn * np.arange(200) / fs)  # one cycle at f_n: the oscillator rings on
    tail = math.ceil(fs / fn)
    y = ramp_response(np.concatenate([x, np.zeros(tail)]), fs, fn)
    r = shock_response_spectrum(x, fs, [fn, 400.0], q=Q)
    assert r.residual_samples == tail
    assert r.positive[0] == pytest.approx(y.max(), rel=1e-11)
    assert r.negative[0] == pytest.approx(-y.min(), rel=1e-11)
    primary = shock_response_spectrum(x, fs, [fn], q=Q, residual=False)
    assert r.positive[0] > 1.5 * primary.positive[0]  # the largest positive ÿ comes after the input


HALF_SINE = {"A": 50.0, "T": 0.011, "fs": 50_000.0, "duration": 0.1}


def half_sine_reference(fn, t_samples):
    """max and −min of ÿ by solve_ivp on the continuous pulse: at the samples and on a 40× finer grid."""
    A, T = HALF_SINE["A"], HALF_SINE["T"]
    w = 2 * np.pi * fn

    def rhs(t, s):
        u = A * np.sin(np.pi * t / T) if t < T else 0.0
        return [s[1], -w * w * s[0] - 2 * ZETA * w * s[1] - u]

    opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14, "dense_output": True}
    pulse = solve_ivp(rhs, (0.0, T), [0.0, 0.0], **opts)  # the kink at T is a step's end
    after = solve_ivp(rhs, (T, t_samples[-1]), pulse.y[:, -1], **opts)

    def acc(t):
        s = np.where(t < T, pulse.sol(np.minimum(t, T)), after.sol(np.maximum(t, T)))
        return -(w * w * s[0] + 2 * ZETA * w * s[1])

    at_samples = acc(t_samples)
    fine = acc(np.linspace(0.0, t_samples[-1], 40 * t_samples.size))
    return (at_samples.max(), -at_samples.min()), (fine.max(), -fine.min())


def test_half_sine_pulse_against_the_integrated_oscillator():
    fs, T = HALF_SINE["fs"], HALF_SINE["T"]
    t = np.arange(round(HALF_SINE["duration"] * fs)) / fs
    x = np.where(t < T, HALF_SINE["A"] * np.sin(np.pi * t / T), 0.0)
    fn = octave_frequencies(20.0, 2000.0, 1)
    r = shock_response_spectrum(x, fs, fn, q=Q)
    t_all = np.arange(t.size + r.residual_samples) / fs
    for i, f in enumerate(fn):
        sampled, continuous = half_sine_reference(f, t_all)
        got = (r.positive[i], r.negative[i])
        bound = 1 - math.cos(math.pi * f / fs)
        for g, s, c in zip(got, sampled, continuous, strict=True):
            assert abs(g / s - 1) <= 1e-5, (f, g, s)
            assert -bound - 1e-5 <= g / c - 1 <= 1e-5, (f, g, c, bound)
    # the half-sine's SRS rises from ~4 f_n T A at low f_n, peaks above A and falls to A
    assert r.maximax[-1] == pytest.approx(HALF_SINE["A"], rel=0.01)
    assert r.maximax.max() > 1.6 * HALF_SINE["A"]


@pytest.mark.parametrize("residual", [True, False])
def test_steady_sine_at_resonance_is_q_times_the_amplitude(residual):
    fs, fn, A = 20_000.0, 100.0, 3.0
    t = np.arange(round(1.0 * fs)) / fs
    r = shock_response_spectrum(A * np.sin(2 * np.pi * fn * t), fs, [fn], q=Q, residual=residual)
    expected = A * Q * math.sqrt(1 + 1 / Q**2)
    assert r.positive[0] == pytest.approx(expected, rel=3e-4)
    assert r.negative[0] == pytest.approx(expected, rel=3e-4)


def test_a_stack_gives_each_history_its_own_spectrum():
    fs = 8000.0
    x = np.random.default_rng(5).standard_normal((2, 3, 500))
    fn = octave_frequencies(30.0, 700.0, 3)
    stacked = shock_response_spectrum(x, fs, fn)
    assert stacked.positive.shape == (2, 3, fn.size)
    for i in range(2):
        for j in range(3):
            one = shock_response_spectrum(x[i, j], fs, fn)
            np.testing.assert_array_equal(stacked.positive[i, j], one.positive)
            np.testing.assert_array_equal(stacked.negative[i, j], one.negative)


@pytest.mark.parametrize(("m", "residual", "threads"), [(60, True, None), (7, False, 1), (13, True, 3)])
def test_kernel_gives_lfilter_peaks(m, residual, threads):
    """Whole blocks of lanes and a partial one (m = 7, 13), with and without the tail, histories in
    threads whose blocks are uneven (5 histories in 3 threads), a shock atop noise."""
    fs = 24_000.0
    rng = np.random.default_rng(11)
    x = 5.0 * rng.standard_normal((5, 3000))
    x[:, 1000:1264] += 40.0 * np.sin(np.pi * np.arange(264) / 264)
    fn = octave_frequencies(40.0, 2400.0, 12)[:: 60 // m][:m]
    r = shock_response_spectrum(x, fs, fn, q=Q, residual=residual, threads=threads)
    b, a = smallwood_coefficients(fn, fs, Q)
    padded = np.concatenate([x, np.zeros((5, r.residual_samples))], axis=-1)
    for i in range(fn.size):
        y = scipy.signal.lfilter(b[i], a[i], padded, axis=-1)
        np.testing.assert_allclose(r.positive[:, i], y.max(axis=-1), rtol=1e-12, atol=0)
        np.testing.assert_allclose(r.negative[:, i], -y.min(axis=-1), rtol=1e-12, atol=0)


def test_coefficients_have_unit_static_gain():
    b, a = smallwood_coefficients([5.0, 50.0, 500.0], 10_000.0, Q)
    np.testing.assert_allclose(b.sum(axis=1), a.sum(axis=1), rtol=1e-12)  # a constant passes unchanged


def test_accuracy_note_and_refusal():
    x = np.zeros(100)
    assert shock_response_spectrum(x, 10_000.0, [100.0, 1000.0]).notes == ()
    noted = shock_response_spectrum(x, 10_000.0, [100.0, 2000.0])
    assert len(noted.notes) == 1 and "fs/10" in noted.notes[0] and "4.9" not in noted.notes[0]
    assert "19.1 %" in noted.notes[0]  # 1 − cos(π·0.2)
    with pytest.raises(ValueError, match="half the sample rate"):
        shock_response_spectrum(x, 10_000.0, [100.0, 5000.0])
    with pytest.raises(ValueError, match="Q must"):
        shock_response_spectrum(x, 10_000.0, [100.0], q=0.5)


def test_octave_grid():
    f = octave_frequencies(10.0, 2000.0, 12)
    assert f[0] == 10.0 and f.size == 1 + math.floor(12 * math.log2(200))
    np.testing.assert_allclose(f[1:] / f[:-1], 2 ** (1 / 12), rtol=1e-14)
    assert octave_frequencies(10.0, 40.0, 1).tolist() == [10.0, 20.0, 40.0]  # the exact end is kept
