"""Rides checked against closed forms nobody here derived from the code (domain-anchors §4).

Every expected value is a textbook formula evaluated independently of the ride code: the
base-excited damped oscillator, the log decrement of a free decay, the static sag W/Σk, the
impact force v0·√(k·m_eff), free vibration of uncoupled and coupled modes. Tolerances are
stated per test and are far inside the 1 % the issue asks for.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.modal_model import ModalModel
from solver.rail.profile import RailProfile
from solver.ride.damping import appendix_a, realized_damping_ratios
from solver.ride.driver import ride
from solver.ride.equations import build_system
from solver.ride.integrators.sledyne import SledyneOptions
from solver.ride.synthetic import rigid_sled

NAMES = ("F1", "F2", "A1", "A2")
# rigid test sled: masses 2, 4, 2 at x = 0, 50, 100 → m = 8, x_cg = 50, I = 2·2·50² = 10 000
M_SLED, I_SLED, LEVER = 8.0, 10_000.0, 50.0


def rigid_system(k=1e5, gap=0.0, c=0.0, gravity=False, **kw):
    return build_system(
        rigid_sled(),
        slipper_stiffness=dict.fromkeys(NAMES, k),
        slipper_gap=dict.fromkeys(NAMES, gap),
        slipper_damping=dict.fromkeys(NAMES, c),
        gravity=gravity,
        **kw,
    )


def flat_profile(length=2000.0, spacing=1.0, tracks=("right", "left")):
    n = round(length / spacing) + 1
    return RailProfile("flat", spacing, np.zeros((1, len(tracks), n)), tracks)


def in_phase_sine(amplitude, wavelength, per_wave, length, lead):
    """Per-slipper tracks of A sin(2πX/λ) arranged so every slipper meets the same height at the
    same time: the forward tracks are shifted back by the slipper base ``lead`` (= ℓ). About
    ``per_wave`` stations a wavelength, with a spacing that divides ℓ, so the forward and aft
    slippers see the same samples of the sine and the same straight lines between them."""
    spacing = lead / round(lead / (wavelength / per_wave))
    x = np.arange(round(length / spacing) + 1) * spacing
    aft = amplitude * np.sin(2 * np.pi * x / wavelength)
    fwd = amplitude * np.sin(2 * np.pi * (x - lead) / wavelength)
    heights = np.stack([fwd, fwd, aft, aft])[None]
    return RailProfile("sine", spacing, heights, NAMES)


def fit_amplitude(t, x, omega):
    """Least-squares amplitude of a sinusoid at ω (plus offset) through samples x(t)."""
    A = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return math.hypot(coef[0], coef[1])


def base_excited_ratio(r, zeta):
    """|Z/Y| of a mass on a spring and dashpot whose base moves as Y sin ωt (r = ω/ωn)."""
    return math.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2))


# ---------------------------------------------------------------- base excitation


@pytest.mark.parametrize("r", [0.3, 0.7, 0.9, 1.0, 1.1, 1.5, 3.0])
def test_bounce_on_in_phase_sine_rail_is_the_base_excited_oscillator(r):
    k, zeta, Y, v = 1e5, 0.1, 0.01, 1000.0
    K = 4 * k
    wn = math.sqrt(K / M_SLED)
    c = 2 * zeta * math.sqrt(K * M_SLED) / 4  # per slipper
    omega = r * wn
    lam = 2 * math.pi * v / omega
    settle = 9.5 / (zeta * wn)  # e^(−ζωn t) < 1e-4
    window = 10 * 2 * math.pi / omega
    duration = settle + window
    system = rigid_system(k=k, c=c)
    prof = in_phase_sine(Y, lam, 200, v * duration + 200.0, lead=100.0)
    res = ride(system, prof, velocity=v, duration=duration, initial="rest", history_every=1)
    h = res.history
    tail = h.t >= settle
    z_amp = fit_amplitude(h.t[tail], h.eta[tail, 0], omega)
    expected = base_excited_ratio(r, zeta) * Y
    assert z_amp == pytest.approx(expected, rel=2e-3)
    # the slipper force is m z̈ shared by four equal slippers: amplitude m ω² |Z| / 4
    f_amp = fit_amplitude(h.t[tail], h.total[tail, 0], omega)
    assert f_amp == pytest.approx(M_SLED * omega**2 * expected / 4, rel=2e-3)
    # symmetric sled, in-phase rails: no pitch beyond rounding
    assert LEVER * np.abs(h.eta[:, 1]).max() < 1e-9 * np.abs(h.eta[:, 0]).max()


def test_resonance_with_appendix_a_damping():
    """At r = 1 the amplitude ratio ≈ 1/(2ζ) is most sensitive to the damping: Appendix A's
    coefficients, used as printed, give the four-slipper sled the ratio ``realized_damping_ratios``
    states (not ξ_z itself)."""
    k, xi, Y, v = 1e5, 0.03, 0.01, 1000.0
    d = appendix_a(
        mass=M_SLED,
        inertia=I_SLED,
        k_forward=k,
        k_aft=k,
        lever_forward=LEVER,
        lever_aft=LEVER,
        xi_bounce=xi,
        xi_pitch=xi,
    )
    # hand evaluation of eqs. (20)-(23) for this sled
    c_b = 0.25 * 2 * xi * math.sqrt(2 * k * M_SLED)
    c_p = 2 * xi * math.sqrt(I_SLED * 2 * k * LEVER**2) / (2 * 2 * LEVER**2)
    assert d.forward == pytest.approx(c_b + c_p, rel=1e-14)
    assert d.aft == pytest.approx(c_b + c_p, rel=1e-14)
    zeta, _ = realized_damping_ratios(
        mass=M_SLED, inertia=I_SLED, levers=[LEVER, LEVER, -LEVER, -LEVER], stiffness=[k] * 4, damping=[d.forward] * 4
    )
    assert zeta == pytest.approx(4 * (c_b + c_p) / (2 * math.sqrt(4 * k * M_SLED)), rel=1e-14)
    wn = math.sqrt(4 * k / M_SLED)
    lam = 2 * math.pi * v / wn
    settle = 9.5 / (zeta * wn)
    duration = settle + 10 * 2 * math.pi / wn
    system = rigid_system(k=k, c=d.forward)
    prof = in_phase_sine(Y, lam, 200, v * duration + 200.0, lead=100.0)
    res = ride(system, prof, velocity=v, duration=duration, initial="rest", history_every=1)
    tail = res.history.t >= settle
    z_amp = fit_amplitude(res.history.t[tail], res.history.eta[tail, 0], wn)
    assert z_amp == pytest.approx(base_excited_ratio(1.0, zeta) * Y, rel=3e-3)


# ---------------------------------------------------------------- free decay


def _peaks(t, x):
    """Times and values of the local maxima of x, refined by a parabola through 3 samples."""
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    a, b, c = x[i - 1], x[i], x[i + 1]
    dt = t[1] - t[0]
    off = 0.5 * (a - c) / (a - 2 * b + c)
    return t[i] + off * dt, b - 0.25 * (a - c) * off


def _decay(t, x):
    """(ζ, ω_d) from the log decrement and the period of the positive peaks."""
    tp, xp = _peaks(t, x)
    tp, xp = tp[xp > 0], xp[xp > 0]
    n = len(tp) - 1
    delta = math.log(xp[0] / xp[-1]) / n
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    return zeta, 2 * math.pi * n / (tp[-1] - tp[0])


@pytest.mark.parametrize("dof", ["bounce", "pitch"])
def test_free_decay_damping_ratio_is_appendix_a(dof):
    k, xi = 1e5, 0.03
    d = appendix_a(
        mass=M_SLED,
        inertia=I_SLED,
        k_forward=k,
        k_aft=k,
        lever_forward=LEVER,
        lever_aft=LEVER,
        xi_bounce=xi,
        xi_pitch=xi,
    )
    levers = [LEVER, LEVER, -LEVER, -LEVER]
    zb, zp = realized_damping_ratios(
        mass=M_SLED, inertia=I_SLED, levers=levers, stiffness=[k] * 4, damping=[d.forward] * 4
    )
    system = rigid_system(k=k, c=d.forward)
    y0 = np.zeros(4)
    if dof == "bounce":
        y0[0] = 0.01
        zeta, wn = zb, math.sqrt(4 * k / M_SLED)
    else:
        y0[1] = 1e-4
        zeta, wn = zp, math.sqrt(4 * k * LEVER**2 / I_SLED)
    duration = 12 * 2 * math.pi / wn
    res = ride(
        system,
        flat_profile(),
        velocity=100.0,
        duration=duration,
        initial=y0,
        history_every=1,
        integrator=SledyneOptions(steps_per_station=40),
    )
    x = res.history.eta[:, 0 if dof == "bounce" else 1]
    zeta_m, wd_m = _decay(res.history.t, x)
    assert zeta_m == pytest.approx(zeta, rel=1e-3)
    assert wd_m == pytest.approx(wn * math.sqrt(1 - zeta**2), rel=1e-4)
    other = res.history.eta[:, 1 if dof == "bounce" else 0]
    assert np.abs(other).max() < 1e-12  # symmetric sled: bounce and pitch decouple


# ---------------------------------------------------------------- gravity


def test_static_sag_is_weight_over_total_stiffness_plus_half_gap():
    k, gap = 1e5, 0.125
    # heavy damping (ζ ≈ 0.7 in bounce) so the drop from the gap's centre settles quickly
    c = 0.7 * 2 * math.sqrt(4 * k * M_SLED) / 4
    system = rigid_system(k=k, gap=gap, c=c, gravity=True)
    g = system.units.gravity
    res = ride(system, flat_profile(), velocity=100.0, duration=0.5, initial="rest", history_every=10)
    z_end = res.history.eta[-1, 0]
    assert z_end == pytest.approx(-(gap / 2 + M_SLED * g / (4 * k)), rel=1e-9)
    assert res.history.total[-1] == pytest.approx(np.full(4, M_SLED * g / 4), rel=1e-9)
    assert (res.history.state[-1] == -1).all()  # every shoe on top of its railhead


def test_static_initial_state_on_an_off_centre_cg_does_not_move():
    """cg nearer the aft slippers: the static shares W·ℓ_F/ℓ aft and W·ℓ_A/ℓ forward."""
    modal = rigid_sled(masses=(4.0, 3.0, 1.0))  # x_cg = (0·4 + 50·3 + 100·1)/8 = 31.25
    k, gap = 2e5, 0.1
    system = build_system(
        modal,
        slipper_stiffness=dict.fromkeys(NAMES, k),
        slipper_gap=dict.fromkeys(NAMES, gap),
        slipper_damping=dict.fromkeys(NAMES, 50.0),
        gravity=True,
    )
    W = 8.0 * system.units.gravity
    l_f, l_a = 100 - 31.25, 31.25
    f_fwd, f_aft = W * l_a / 100 / 2, W * l_f / 100 / 2  # per slipper
    res = ride(system, flat_profile(), velocity=100.0, duration=0.05, initial="static", history_every=1)
    expected = {"F1": f_fwd, "F2": f_fwd, "A1": f_aft, "A2": f_aft}
    for name, f in expected.items():
        assert res.peaks[name].force == pytest.approx(f, rel=1e-12)
    z_f = -(gap / 2 + f_fwd / k)
    z_a = -(gap / 2 + f_aft / k)
    theta = (z_f - z_a) / 100
    assert res.history.eta[:, 1] == pytest.approx(theta, rel=1e-12)
    assert res.history.eta[:, 0] == pytest.approx(z_a + l_a * theta, rel=1e-12)


# ---------------------------------------------------------------- impact


def test_drop_across_the_gap_onto_the_aft_slippers():
    """The aft point falls at v0 across the half-gap onto two slippers (2k in parallel) while the
    forward point stays inside its gap: a point impact on a rigid body, m_eff = 1/(1/m + ℓ_A²/I),
    peak F = v0 √(2k m_eff), shared by the two aft slippers."""
    k, gap, v0 = 1e5, 0.25, 10.0
    system = rigid_system(k=k, gap=gap)
    # u̇_F = ż + ℓθ̇ = 0 and u̇_A = ż − ℓθ̇ = −v0
    y0 = np.array([0.0, 0.0, -v0 / 2, v0 / (2 * LEVER)])
    res = ride(system, flat_profile(), velocity=1000.0, duration=0.035, initial=y0, history_every=1)
    m_eff = 1.0 / (1.0 / M_SLED + LEVER**2 / I_SLED)
    expected = v0 * math.sqrt(2 * k * m_eff) / 2
    for name in ("A1", "A2"):
        assert res.peaks[name].force == pytest.approx(expected, rel=2e-4)
        assert res.impacts[name] >= 1
    assert res.peaks["F1"].force == 0.0  # the forward slippers never touched
    # the impact happens after the aft point has crossed the half-gap: t = (ε/2)/v0
    first = np.flatnonzero(res.history.state[:, 2] != 0)[0]
    assert res.history.t[first] == pytest.approx(gap / 2 / v0, abs=2e-4)


# ---------------------------------------------------------------- elastic modes


def _orthogonal_modes(x, m, k):
    """k shapes m-orthogonal to the rigid motions (1 and x − x_cg): Σm φ = Σm(x−x_cg)φ = 0."""
    xc = (m * x).sum() / m.sum()
    basis = [np.ones_like(x), x - xc]
    out = []
    rng = np.random.default_rng(7)
    for _ in range(k):
        v = rng.standard_normal(len(x))
        for b in basis + out:
            v = v - (m * v * b).sum() / (m * b * b).sum() * b
        out.append(v / np.abs(v).max())
    return np.column_stack(out)


def _free_modal_model(phi, x, m, freqs, gen_mass):
    return ModalModel(
        stations=x.tolist(),
        masses=m.tolist(),
        frequencies_hz=list(freqs),
        generalized_mass=list(gen_mass),
        phi=phi.tolist(),
        slippers=[{"name": "F1", "x": float(x[-1])}, {"name": "A1", "x": float(x[0])}],
    )


def _free_system(modal, xi):
    return build_system(
        modal,
        slipper_stiffness={"F1": 1e5, "A1": 1e5},
        slipper_gap={"F1": 2.0, "A1": 2.0},  # a wide gap: no contact
        slipper_damping={"F1": 0.0, "A1": 0.0},
        modal_damping=xi,
        gravity=False,
    )


def test_uncoupled_elastic_modes_oscillate_at_their_frequency_and_damping():
    x = np.linspace(0.0, 100.0, 7)
    m = np.array([1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0])
    phi = _orthogonal_modes(x, m, 3)
    freqs, xi = (40.0, 65.0, 90.0), [0.01, 0.02, 0.05]
    modal = _free_modal_model(phi, x, m, freqs, [3.0, 4.0, 5.0])
    system = _free_system(modal, xi)
    assert np.abs(system.coupling).max() < 1e-12
    prof = RailProfile("flat", 1.0, np.zeros((1, 2, 3001)), ("right", "left"))
    y0 = np.zeros(10)
    y0[2:5] = [0.01, -0.02, 0.005]
    res = ride(system, prof, velocity=1000.0, duration=0.6, initial=y0, history_every=1)
    for j in range(3):
        zeta_m, wd_m = _decay(res.history.t, res.history.eta[:, 2 + j])
        w = 2 * math.pi * freqs[j]
        assert zeta_m == pytest.approx(xi[j], rel=2e-3)
        assert wd_m == pytest.approx(w * math.sqrt(1 - xi[j] ** 2), rel=1e-4)
    assert np.abs(res.history.eta[:, :2]).max() < 1e-12  # the rigid body is not disturbed


def test_a_mode_coupled_to_the_free_rigid_body_stiffens_as_eq_10_says():
    """No contact: eliminating z̈ and θ̈ from eq. (33) leaves (M_jj − B1²/m − B2²/I) q̈ + C_jj q̇ + K_jj q = 0,
    so the free-flight frequency is ω√(M_jj/M_eff) and the damping ratio ξ√(M_jj/M_eff)."""
    x = np.linspace(0.0, 100.0, 5)
    m = np.array([1.0, 2.0, 2.0, 2.0, 1.0])
    phi = np.array([[0.3], [-0.4], [1.0], [0.2], [-0.6]])
    Mjj, f, xi = 4.0, 50.0, 0.02
    modal = _free_modal_model(phi, x, m, [f], [Mjj])
    system = _free_system(modal, [xi])
    xc = (m * x).sum() / m.sum()
    b1, b2 = (m * phi[:, 0]).sum(), (m * (x - xc) * phi[:, 0]).sum()
    m_eff = Mjj - b1**2 / m.sum() - b2**2 / (m * (x - xc) ** 2).sum()
    prof = RailProfile("flat", 1.0, np.zeros((1, 2, 3001)), ("right", "left"))
    y0 = np.zeros(6)
    y0[2] = 0.01
    res = ride(system, prof, velocity=1000.0, duration=0.6, initial=y0, history_every=1)
    zeta_m, wd_m = _decay(res.history.t, res.history.eta[:, 2])
    w_eff = 2 * math.pi * f * math.sqrt(Mjj / m_eff)
    zeta = xi * math.sqrt(Mjj / m_eff)
    assert zeta_m == pytest.approx(zeta, rel=2e-3)
    assert wd_m == pytest.approx(w_eff * math.sqrt(1 - zeta**2), rel=1e-4)
    # and the rigid body moves so the momentum Σm_i w_i stays zero: m ż + B1 q̇ = 0
    assert np.abs(m.sum() * res.history.eta_dot[:, 0] + b1 * res.history.eta_dot[:, 2]).max() < 1e-9


def test_static_equilibria_balance_the_weight_on_any_rails_and_a_row_is_the_single_answer():
    """The ensemble's batched equilibrium on 400 random rail sets: every touching slipper's
    spring force F_s = −k(z + ℓθ − Y_s − σ_s ε/2) sums to W with zero moment about the cg (shoes
    in the gap carry nothing; one whose lip is under its railhead pulls), and each row equals the
    one-realization solve bit for bit."""
    from solver.ride.contact import contact_state

    k, gap = 2e5, 0.1
    system = build_system(
        rigid_sled(masses=(4.0, 3.0, 1.0)),
        slipper_stiffness=dict.fromkeys(NAMES, k),
        slipper_gap=dict.fromkeys(NAMES, gap),
        slipper_damping=dict.fromkeys(NAMES, 50.0),
        gravity=True,
    )
    W = 8.0 * system.units.gravity
    lever = np.array([s.lever for s in system.slippers])
    rails = np.random.default_rng(44).normal(0.0, 0.05, (400, 4))
    eta = system.static_equilibria(rails)
    r = eta[:, :1] + lever * eta[:, 1:2] - rails
    state = contact_state.py_func(r, gap / 2)
    force = -k * (r - state * gap / 2) * np.abs(state)
    assert np.allclose(force.sum(axis=1), W, rtol=1e-10)
    assert np.allclose((force * lever).sum(axis=1), 0.0, atol=1e-9 * W * np.abs(lever).max())
    assert (state == -1).sum(axis=1).min() >= 2  # the weight rests on shoes on top of their railheads
    assert np.array_equal(eta[17], system.static_equilibrium(rails[17]))
