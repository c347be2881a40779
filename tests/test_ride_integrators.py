"""The integrators: order of accuracy, stability bound, event location, reproducibility, divergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_ride_closed_forms import I_SLED, LEVER, M_SLED, flat_profile, rigid_system

from solver.rail.profile import RailProfile
from solver.ride.driver import n_steps_for, node_bounds, ride, simulate, step_for
from solver.ride.equations import PECE_STABILITY_LIMIT, Velocity, build_system, pece_root_modulus
from solver.ride.errors import RideDivergenceError, RideInputError
from solver.ride.integrators.converged import ConvergedOptions
from solver.ride.integrators.sledyne import SledyneOptions
from solver.ride.synthetic import thesis_like_sled

AB4_COEF = (55.0, -59.0, 37.0, -9.0)
AM4_COEF = (9.0, 19.0, -5.0, 1.0)


def pece_amplification(z: complex) -> float:
    """Largest root modulus of AB4/AM4 PECE on y' = λy, z = hλ (derived here, not from the code).

    P: y* = y_n + z/24 Σ β_i y_{n−i};  E: f* = λ y*;  C: y_{n+1} = y_n + z/24 (9 y* + 19 y_n − 5 y_{n−1} + y_{n−2}).
    """
    a = [zz * z / 24 for zz in AB4_COEF]
    c0 = 1 + 19 * z / 24 + 9 * z / 24 * (1 + a[0])
    c1 = -5 * z / 24 + 9 * z / 24 * a[1]
    c2 = z / 24 + 9 * z / 24 * a[2]
    c3 = 9 * z / 24 * a[3]
    return float(np.max(np.abs(np.roots([1, -c0, -c1, -c2, -c3]))))


def test_the_stated_stability_bound_is_the_edge_of_the_pece_region():
    """For damping ratios 0.02-1 every root stays in the unit circle up to h·|λ| = 0.89; at
    ξ = 0.1 a spurious root leaves it at 0.91; undamped motions grow (slowly) at any step."""
    for xi in (0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0):
        unit = complex(-xi, math.sqrt(1 - xi**2))
        assert all(pece_amplification(w * unit) <= 1 + 1e-12 for w in np.linspace(1e-3, PECE_STABILITY_LIMIT, 400))
    assert pece_amplification(0.92 * complex(-0.1, math.sqrt(0.99))) > 1.0
    assert pece_amplification(0.95j) > 1.005
    assert pece_amplification(1.0j) > 1.1
    assert 1.0 < pece_amplification(0.1j) < 1 + 1e-6
    for z in (0.3j, 0.8 * complex(-0.02, 0.9998), -1.0):  # the code's polynomial is the same one
        assert pece_root_modulus(z) == pytest.approx(pece_amplification(z), rel=1e-12)


def test_a_step_beyond_the_bound_is_refused_naming_the_fastest_motion():
    # ζ = 0.1 in pitch, 0.07 in bounce; the fastest motion is pitch, √(Σkℓ²/I) = 316 rad/s
    system = rigid_system(k=1e5, c=63.0)
    wn = math.sqrt(4 * 1e5 * LEVER**2 / I_SLED)
    assert system.highest_rate()[0] == pytest.approx(wn, rel=1e-2)
    prof = flat_profile(length=100_000.0, spacing=100.0)
    v = 1000.0
    spp = 100.0 / (v * PECE_STABILITY_LIMIT / wn)  # steps per station for h·ω = 0.89
    with pytest.raises(
        RideInputError, match=r"steps_per_station: the step h = .* too coarse for the sled on its slipper springs.*h ≤"
    ):
        ride(system, prof, velocity=v, duration=0.1, integrator=SledyneOptions(steps_per_station=spp / 1.05))
    ride(system, prof, velocity=v, duration=0.1, integrator=SledyneOptions(steps_per_station=spp * 1.05))
    # undamped, the scheme's slow growth of a purely oscillatory motion is refused well below 0.89
    with pytest.raises(RideInputError, match=r"would amplify a motion .*-fold over the \d+ steps"):
        ride(
            rigid_system(k=1e5), prof, velocity=v, duration=0.1, integrator=SledyneOptions(steps_per_station=spp * 1.05)
        )


def test_sledyne_is_fourth_order_on_a_smooth_ride():
    """Zero gap (the slippers never leave the rail), flat rail: the free decay of bounce is
    smooth; the largest error over 0.2 s against the exact damped oscillator falls as h⁴
    (measured slopes 4.15, 4.05, 4.01 for h·ω = 0.14 → 0.017)."""
    k, c = 1e5, 40.0
    system = rigid_system(k=k, c=c)
    K, C = 4 * k, 4 * c
    wn = math.sqrt(K / M_SLED)
    zeta = C / (2 * math.sqrt(K * M_SLED))
    wd = wn * math.sqrt(1 - zeta**2)
    z0 = 0.01

    def exact(t):
        return np.exp(-zeta * wn * t) * z0 * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))

    errors, steps = [], []
    for spp in (16, 32, 64, 128):
        h = 1.0 / (spp * 100.0)  # spacing 1, v = 100
        res = ride(system, flat_profile(), velocity=100.0, duration=round(0.2 / h) * h, initial=[z0, 0, 0, 0],
                   history_every=1, integrator=SledyneOptions(steps_per_station=spp))  # fmt: skip
        errors.append(np.abs(res.history.eta[:, 0] - exact(res.history.t)).max())
        steps.append(h)
    slopes = np.diff(np.log(errors)) / np.diff(np.log(steps))
    assert np.all((slopes > 3.95) & (slopes < 4.3)), slopes


def test_thesis_step_count_follows_from_nc():
    """v = 2000 ft/s, t_f = 2.001 s: X_T = 4102 ft, NC = ⌊1.2·4102 + 1⌋ = 4923, Δ = X_T/NC,
    h = Δ/(10 v) = 41.66 µs, t_f/h = 48 029.98, so 48 030 steps (eqs. 42-43)."""
    X_T = 2000 * 2.001 + 100
    NC = math.floor(1.2 * X_T + 1)
    spacing = X_T * 12 / NC
    assert NC == 4923
    prof = RailProfile("flat", spacing, np.zeros((1, 2, NC)), ("right", "left"))
    v = Velocity.constant(24_000.0)
    h = step_for(prof, v, 10)
    assert h == pytest.approx(spacing / 240_000.0, rel=1e-15)
    assert 2.001 / h == pytest.approx(2.001 * 20_000 * 4923 / 4102, rel=1e-12)
    assert n_steps_for(2.001, h) == 48_030


# ---------------------------------------------------------------- converged mode


def test_converged_mode_locates_the_impact():
    """At a coarse step (h·ω_pitch ≈ 0.42) SLEDYNE mode misses the gap's corner and the peak by
    0.23 %; converged mode locates the contact and refines to < 0.01 % of v0·√(2k·m_eff)/2 (the
    rest is the sampling of the peak between steps)."""
    k, gap, v0 = 1e5, 0.25, 10.0
    system = rigid_system(k=k, gap=gap)
    y0 = [0.0, 0.0, -v0 / 2, v0 / (2 * LEVER)]
    m_eff = 1.0 / (1.0 / M_SLED + LEVER**2 / I_SLED)
    expected = v0 * math.sqrt(2 * k * m_eff) / 2
    coarse = ride(system, flat_profile(), velocity=1000.0, duration=0.035, initial=y0,
                  integrator=SledyneOptions(steps_per_station=1.5))  # fmt: skip
    conv = ride(system, flat_profile(), velocity=1000.0, duration=0.035, initial=y0,
                integrator=ConvergedOptions(steps_per_station=1.5, tolerance=1e-4, max_refinements=6))  # fmt: skip
    assert abs(coarse.peaks["A1"].force / expected - 1) > 2e-3
    assert conv.peaks["A1"].force == pytest.approx(expected, rel=1e-4)
    assert conv.integration.error_estimate < 1e-4
    assert conv.integration.events >= 2  # into contact and out again (per aft slipper)


def test_converged_mode_is_fourth_order_without_the_gap_on_a_rough_rail():
    """Zero gap, rough (piecewise-linear) rail: SLEDYNE's multistep history straddles the rail's
    corners, converged mode restarts at them; the peaks then converge like h⁴."""
    modal = thesis_like_sled()
    names = [s.name for s in modal.slippers]
    system = build_system(
        modal,
        slipper_stiffness=dict.fromkeys(names, 9.6e5),
        slipper_gap=dict.fromkeys(names, 0.0),
        slipper_damping=dict.fromkeys(names, 300.0),
        modal_damping=0.02,
    )
    rng = np.random.default_rng(3)
    prof = RailProfile("rough", 10.0, rng.uniform(-0.02, 0.02, (1, 4, 400)), ("F1", "F2", "A1", "A2"))
    every_level = ConvergedOptions(max_refinements=3, min_refinements=3)
    res = ride(system, prof, velocity=24_000.0, duration=0.15, integrator=every_level)
    levels = res.integration.levels
    changes = np.array([lv["relative_change"] for lv in levels[1:]])
    assert changes[-1] < 1e-6
    assert np.all(np.diff(np.log2(changes)) < -3.0), changes  # each halving gains > 3 bits


# ---------------------------------------------------------------- batches and reproducibility


def _rough_ride_setup(R=5):
    modal = thesis_like_sled()
    names = [s.name for s in modal.slippers]
    system = build_system(
        modal,
        slipper_stiffness=dict.fromkeys(names, 9.6e5),
        slipper_gap=dict.fromkeys(names, 0.125),
        slipper_damping=dict.fromkeys(names, 300.0),
        modal_damping=0.02,
    )
    rng = np.random.default_rng(11)
    prof = RailProfile("rough", 10.0, rng.uniform(-0.05, 0.05, (R, 4, 700)), ("F1", "F2", "A1", "A2"))
    return system, prof


def test_a_realization_gives_the_same_bits_alone_and_in_a_batch():
    system, prof = _rough_ride_setup()
    ens, _ = simulate(system, prof, velocity=24_000.0, duration=0.25)  # one batch of 16 lanes (padded)
    for r in range(prof.n_realizations):
        alone = ride(system, prof, realization=r, velocity=24_000.0, duration=0.25, history_every=0)
        assert np.array_equal([p.force for p in alone.peaks.values()], ens.peak_force[r])
        assert np.array_equal([p.time for p in alone.peaks.values()], ens.peak_time[r])
        assert np.array_equal(np.stack([p.accelerations for p in alone.peaks.values()]), ens.peak_acc[r])
    again, _ = simulate(system, prof, velocity=24_000.0, duration=0.25, threads=1, lanes=4)
    for name in ("peak_force", "force_at_peak", "spring_at_peak", "damper_at_peak", "peak_time", "state_at_peak",
                 "peak_acc", "node_max_value", "node_max_signed", "node_max_index", "node_max_time"):  # fmt: skip
        assert np.array_equal(getattr(again, name), getattr(ens, name)), name


def test_max_node_acceleration_is_the_max_over_the_history():
    system, prof = _rough_ride_setup(1)
    res = ride(system, prof, velocity=24_000.0, duration=0.25, history_every=1)
    a = res.history.eta_ddot @ system.node_matrix.T
    i = np.unravel_index(np.argmax(np.abs(a)), a.shape)
    assert res.node_max["value"] == pytest.approx(abs(a[i]), rel=1e-12)
    assert res.node_max["node"] == i[1]
    assert res.node_max["time"] == pytest.approx(res.history.t[i[0]], rel=1e-12)
    assert res.node_max["in_g"] == pytest.approx(abs(a[i]) / system.units.gravity, rel=1e-12)


def test_the_observers_node_bound_holds_for_every_mass_point():
    """driver.node_bounds: |A_i·x| ≤ |c·x| + d·|x| for every row (the observer skips the exact
    max_i|A_i·x| wherever the bound cannot beat the largest so far), in floating point, for mixed
    signs, a zero column and the thesis-like sled's node matrix."""
    rng = np.random.default_rng(7)
    system, _ = _rough_ride_setup(1)
    mats = [system.node_matrix, rng.normal(size=(40, 8)) * rng.choice([-1.0, 1.0], size=(40, 1))]
    mats[1][:, 3] = 0.0
    for A in mats:
        largest, centre, half_width = map(np.array, node_bounds(np.ascontiguousarray(A.T)))
        assert np.array_equal(largest, np.abs(A).max(axis=0))
        x = rng.normal(size=(20_000, A.shape[1])) * np.logspace(-3, 3, A.shape[1])
        exact = np.abs(x @ A.T).max(axis=1)
        assert np.all(exact <= np.abs(x @ centre) + np.abs(x) @ half_width)


def test_peaks_and_counts_agree_with_the_history():
    system, prof = _rough_ride_setup(1)
    res = ride(system, prof, velocity=24_000.0, duration=0.25, history_every=1)
    h = res.history
    for s, name in enumerate(res.peaks):
        i = int(np.argmax(np.abs(h.total[:, s])))
        assert res.peaks[name].force == abs(h.total[i, s])
        assert res.peaks[name].time == h.t[i]
        assert np.array_equal(res.peaks[name].accelerations, h.eta_ddot[i])
        st = h.state[:, s]
        onsets = int(np.sum((st[1:] != st[:-1]) & (st[1:] != 0)))
        assert res.impacts[name] == onsets
        assert res.contact_fraction[name] == pytest.approx(np.mean(st[1:] != 0), rel=1e-12)
        assert h.spring[:, s] - h.damper[:, s] == pytest.approx(h.total[:, s], rel=1e-12, abs=1e-9)


# ---------------------------------------------------------------- divergence


def test_divergence_stops_a_ride_with_time_and_place():
    system, prof = _rough_ride_setup(1)
    with pytest.raises(
        RideDivergenceError,
        match=r"diverged at t = [0-9.e-]+ s in (slipper (F1|F2|A1|A2) \(deflection|mode \d \(\|q\|·max\|φ\| =) .* exceeds the 0.001 in bound\)",
    ) as exc:
        ride(system, prof, velocity=24_000.0, duration=0.25, divergence_bound=1e-3, initial="rest")
    assert 0 < exc.value.time < 0.25


def test_a_non_finite_state_is_reported_not_ridden():
    system = rigid_system(c=63.0)
    with pytest.raises(RideDivergenceError, match="not finite"):
        ride(system, flat_profile(), velocity=100.0, duration=0.01, initial=[np.nan, 0, 0, 0])


def test_an_ensemble_marks_the_diverged_realizations_and_rides_the_others():
    system, prof = _rough_ride_setup(3)
    y0 = np.zeros((3, 2 * system.n_dof))
    y0[1, 0] = np.inf
    ens, _ = simulate(system, prof, velocity=24_000.0, duration=0.1, initial=y0)
    assert list(ens.status) == [0, 1, 0]
    assert ens.divergence[1].startswith("diverged at t = 0 s in the accelerations")
    assert np.all(np.isfinite(ens.peak_force[[0, 2]]))
    assert np.all(np.isfinite(ens.peak_acc[[0, 2]]))


def test_per_thread_work_arrays_share_no_cache_line():
    """``buffers.private_zeros``: zeros of the asked shape and type, C-contiguous, starting on a
    128-byte boundary with at least 128 bytes of its own buffer on either side."""
    from solver.ride.buffers import PAD_BYTES, private_zeros

    assert private_zeros((0, 3)).shape == (0, 3)
    for shape, dtype in (((8,), float), ((4,), np.int64), ((4, 6, 16), float), ((3,), np.uint8)):
        a = private_zeros(shape, dtype)
        assert a.shape == shape
        assert a.dtype == np.dtype(dtype)
        assert a.flags.c_contiguous
        assert not a.any()
        raw = a.base
        while raw.base is not None:
            raw = raw.base
        before = a.ctypes.data - raw.ctypes.data
        after = raw.ctypes.data + raw.nbytes - (a.ctypes.data + a.nbytes)
        assert a.ctypes.data % PAD_BYTES == 0
        assert before >= PAD_BYTES
        assert after >= PAD_BYTES
