"""PSD profiles: FRA spectra in closed form, ensemble variance, Welch PSD inside chi-square bounds."""

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import integrate

from solver.rail import psd
from solver.rail.checks import psd_check, welch
from solver.rail.spec import PsdProfileSpec, build_profile, psd_plan, run_grid
from solver.rail.streams import child_states
from solver.units import unit_system

RUN = dict(velocity=24000.0, duration=2.001, units="in-lbf-s")
IN = unit_system("in-lbf-s")

# FRA vertical-profile parameters typed from the literature table (domain-anchors.md §2),
# independently of solver/rail/psd.py: Av in cm^2 rad/m, Omega_c in rad/m, k = 0.25.
AV = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}
OMEGA_C, K = 0.8245, 0.25


def closed_form_cm2(av, w1, w2):
    """sigma^2 = k Av [(1/W1 - 1/W2) - (1/Wc)(atan(W2/Wc) - atan(W1/Wc))], cm^2 (W in rad/m)."""
    return K * av * ((1 / w1 - 1 / w2) - (math.atan(w2 / OMEGA_C) - math.atan(w1 / OMEGA_C)) / OMEGA_C)


@pytest.mark.parametrize("cls", range(1, 7))
def test_fra_band_integral_matches_the_closed_form_and_quadrature(cls):
    w1, w2 = 2 * math.pi / 304.8, 2 * math.pi / 1.524  # rad/m
    s = psd.FraSpectrum(cls, 0.0254)  # model unit: inch
    a = 0.0254
    in2 = s.integral(w1 * a, w2 * a)  # the band in rad/in, variance in in^2
    assert in2 * (a / 0.01) ** 2 == pytest.approx(closed_form_cm2(AV[cls], w1, w2), rel=1e-12)
    quad, _ = integrate.quad(lambda w: float(s.density(w)), w1 * a, w2 * a, limit=200, epsrel=1e-11)
    assert quad == pytest.approx(in2, rel=1e-8)


def test_density_is_the_formula_in_model_units():
    s = psd.FraSpectrum(3, 1.0)  # metres
    w = np.array([0.05, 0.8245, 3.0])
    cm2_per_rad_m = K * AV[3] * OMEGA_C**2 / (w**2 * (w**2 + OMEGA_C**2))
    assert np.allclose(s.density(w), cm2_per_rad_m * 1e-4, rtol=1e-13)


def test_same_physical_rail_in_every_unit_system():
    spec = PsdProfileSpec(fra_class=2, seed=4)
    m = build_profile(spec, velocity=609.6, duration=2.001, units="m-N-s")
    i = build_profile(spec, velocity=24000.0, duration=2.001, units="in-lbf-s")
    assert m.n_stations == i.n_stations == 4923
    np.testing.assert_allclose(i.heights * 0.0254, m.heights, rtol=1e-9, atol=1e-12)


def test_compiled_synthesis_equals_the_direct_cosine_sum():
    p = psd_plan(PsdProfileSpec(fra_class=4), IN, run_grid(**_grid()))
    st = child_states(3, (), 0, 3)
    for coherence, random_amplitude in [(0.0, False), (0.6, True)]:
        got = psd.psd_heights(p, st, coherence=coherence, random_amplitude=random_amplitude)
        for r in range(3):
            rng = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(r,)))
            ref = psd.psd_reference(p, rng, coherence=coherence, random_amplitude=random_amplitude)
            assert np.max(np.abs(got[r] - ref)) < 1e-10 * np.std(ref)


def test_numbers_do_not_depend_on_blocks_or_threads():
    p = psd_plan(PsdProfileSpec(fra_class=3), IN, run_grid(**_grid()))
    st = child_states(12, (), 0, 37)
    a = psd.psd_heights(p, st, coherence=0.4, block=16)
    b = psd.psd_heights(p, st, coherence=0.4, block=5, threads=1)
    c = psd.psd_heights(p, st, coherence=0.4, block=3, threads=3)
    assert np.array_equal(a, b)
    assert np.array_equal(a, c)


def _grid():
    return dict(velocity=24000.0, duration=2.001, units=IN, slipper_offset_forward=0.0, stations=None, travel=None)


def test_bin_powers_sum_to_the_closed_form():
    p = psd_plan(PsdProfileSpec(fra_class=4), IN, run_grid(**_grid()))
    w1, w2 = 2 * math.pi / 304.8, 2 * math.pi / 1.524
    assert p.target_variance == pytest.approx(closed_form_cm2(AV[4], w1, w2) / 2.54**2, rel=1e-12)


def test_ensemble_variance_matches_the_closed_form_fixed_amplitudes():
    # 50 realizations x 2 rails. Each realization's mean square over the 4923 of the 5000-point
    # FFT period lies within 8 % of the target (seed 8: 0.922 … 1.015); the ensemble mean within 1 %
    # (seed 8: -0.12 %).
    target = psd_plan(PsdProfileSpec(fra_class=4), IN, run_grid(**_grid())).target_variance
    p = build_profile(PsdProfileSpec(fra_class=4, seed=8), **RUN, n_realizations=50)
    assert np.mean(p.heights**2) == pytest.approx(target, rel=0.01)


def test_ensemble_variance_matches_the_closed_form_random_amplitudes():
    # Rayleigh amplitudes: bin k's realized power is exponential with mean P_k, so one rail's mean
    # square has relative std sqrt(sum P_k^2)/sum P_k (0.27 here, the long waves dominate); 400
    # realizations x 2 rails bring it to 0.0096. Threshold 4 sigma = 3.8 %. Seed 8 gives -0.04 %.
    spec = PsdProfileSpec(fra_class=4, seed=8, random_amplitude=True)
    plan = psd_plan(spec, IN, run_grid(**_grid()))
    rel_sigma = np.sqrt(np.sum(plan.power**2)) / plan.power.sum() / np.sqrt(800)
    p = build_profile(spec, **RUN, n_realizations=400)
    assert np.mean(p.heights**2) == pytest.approx(plan.target_variance, rel=4 * rel_sigma)
    assert 4 * rel_sigma < 0.05


@pytest.mark.parametrize("random_amplitude", [False, True])
def test_welch_psd_inside_chi_square_bounds(random_amplitude):
    # 64 realizations x 2 rails x 4 Hann segments of 1024 stations: 1024 dof per Welch bin; the
    # 99 % chi2 interval is [0.890, 1.118] x target. 129 bins from 8 Welch bins up to 0.8 of the
    # band's top are checked; at least 95 % must lie inside (99 % expected), median within 3 %.
    # Seed 21: 100 % / 98.4 % inside, median ratio 1.008 / 1.009 (fixed / Rayleigh amplitudes).
    spec = PsdProfileSpec(fra_class=5, seed=21, random_amplitude=random_amplitude)
    plan = psd_plan(spec, IN, run_grid(**_grid()))
    p = build_profile(spec, **RUN, n_realizations=64)
    c = psd_check(p, spec.spectrum(IN), plan.band, plan.target_variance, level=0.99)
    assert c["welch_dof"] == 1024
    assert c["welch_bins_checked"] > 100
    assert c["welch_fraction_inside"] >= 0.95
    assert c["welch_median_ratio"] == pytest.approx(1.0, abs=0.03)


def test_no_power_outside_the_band():
    spec = PsdProfileSpec(fra_class=4, seed=2, wavelength_min=400.0, wavelength_max=4000.0)  # inches
    p = build_profile(spec, **RUN, n_realizations=16)
    omega, s, _ = welch(p.heights, p.spacing)
    target = spec.spectrum(IN).density(omega[1:])
    above = omega[1:] > 1.5 * 2 * math.pi / 400.0
    assert np.all(s[1:][above] < 0.01 * target[above])


def test_left_right_coherence():
    # Pooled correlation of the rails = coherency (same at every wavenumber). Sampling sigma of the
    # per-realization estimate over 200 realizations is 0.013 (gamma 0) and 0.007 (gamma 0.6);
    # tolerance 0.05.
    run = dict(**RUN, n_realizations=200)
    for gamma in (0.0, 0.6):
        h = build_profile(PsdProfileSpec(fra_class=4, seed=8, coherence=gamma), **run).heights
        rho = np.sum(h[:, 0] * h[:, 1]) / np.sqrt(np.sum(h[:, 0] ** 2) * np.sum(h[:, 1] ** 2))
        assert rho == pytest.approx(gamma, abs=0.05)
    h = build_profile(PsdProfileSpec(fra_class=4, seed=8, coherence=1.0), **RUN).heights
    np.testing.assert_allclose(h[0, 0], h[0, 1], rtol=1e-12, atol=1e-12)


def test_user_table_power_law_integrates_exactly():
    c = 2.0e-3
    w = np.array([0.001, 0.01, 0.1, 1.0])
    t = psd.TableSpectrum(w, c * w**-2.0)
    assert t.integral(0.002, 0.5) == pytest.approx(c * (1 / 0.002 - 1 / 0.5), rel=1e-12)
    assert t.density(0.05) == pytest.approx(c * 0.05**-2, rel=1e-12)
    assert t.density(2.0) == 0.0


def test_user_table_sampling_fra_reproduces_fra_variance():
    fra = psd.FraSpectrum(4, 0.0254)
    w = np.geomspace(2 * math.pi / 12000.0, 2 * math.pi / 60.0, 400)  # rad/in
    table = PsdProfileSpec(psd_table=[(float(a), float(b)) for a, b in zip(w, fra.density(w), strict=True)], seed=1)
    plan = psd_plan(table, IN, run_grid(**_grid()))
    assert plan.target_variance == pytest.approx(float(fra.integral(w[0], w[-1])), rel=2e-3)
    p = build_profile(table, **RUN)
    assert p.kind == "psd"
    assert p.heights.shape == (1, 2, 4923)


def test_ensemble_realization_can_be_rebuilt_alone():
    spec = PsdProfileSpec(fra_class=6, seed=13, coherence=0.3)
    ens = build_profile(spec, **RUN, n_realizations=4)
    alone = build_profile(spec, **RUN, seed=ens.seeds[2])
    assert np.array_equal(alone.heights[0], ens.heights[2])


def test_bad_psd_specs():
    with pytest.raises(ValidationError, match="exactly one of fra_class and psd_table"):
        PsdProfileSpec(fra_class=4, psd_table=[(0.1, 1.0), (1.0, 0.1)])
    with pytest.raises(ValidationError, match="exactly one"):
        PsdProfileSpec()
    with pytest.raises(ValidationError, match="fra_class"):
        PsdProfileSpec(fra_class=7)
    with pytest.raises(ValidationError, match="coherence"):
        PsdProfileSpec(fra_class=1, coherence=1.5)
    with pytest.raises(ValidationError, match="strictly increasing"):
        PsdProfileSpec(psd_table=[(1.0, 1.0), (0.5, 1.0)])
    with pytest.raises(ValidationError, match="wavelength_min must be shorter"):
        PsdProfileSpec(fra_class=1, wavelength_min=100.0, wavelength_max=50.0)
    with pytest.raises(ValueError, match="two station spacings"):
        build_profile(PsdProfileSpec(fra_class=1, wavelength_min=12.0), **RUN)
