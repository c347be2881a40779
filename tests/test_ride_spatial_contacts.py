"""The 3-D ride's contact law and equations (NumPy reference) against closed forms.

Small systems are written here by hand — a mass on a lateral slipper, a rigid body struck at a
lever — and integrated with scipy's DOP853 at tight tolerances, so what is checked is the
equations (``solver.ride.spatial.equations``), not an integrator of ours.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from solver.ride.spatial.equations import accelerations, external_load, static_state
from solver.ride.spatial.system import LATERAL, VERTICAL, Contact, SpatialSystem


def hand_system(mass, contacts, stiffness=None, damping=None, gravity_force=None) -> SpatialSystem:
    M = np.atleast_2d(np.asarray(mass, float))
    n = M.shape[0]
    return SpatialSystem(
        units="in-lbf-s",
        coordinates=tuple(f"q{i}" for i in range(n)),
        mass=M,
        damping=np.zeros((n, n)) if damping is None else np.asarray(damping, float),
        stiffness=np.zeros((n, n)) if stiffness is None else np.asarray(stiffness, float),
        contacts=tuple(contacts),
        slippers=(),
        gravity_force=np.zeros(n) if gravity_force is None else np.asarray(gravity_force, float),
        downtrack_inertia=np.zeros(n),
        basis=np.zeros((0, n)),
        grids=(),
        rigid_coordinates=np.zeros((n, 6)),
        elastic_frequencies_hz=np.zeros(0),
    )


def ride(system, rail, t_end, y0, max_step):
    """Integrate with rails given as t -> (Y (C,), Ẏ (C,)); returns scipy's dense solution."""
    n = system.n_dof
    load = external_load(system, gravity=0.0)

    def rhs(t, y):
        Y, Yd = rail(t)
        acc, _ = accelerations(system, y[None, :n], y[None, n:], Y[None], Yd[None], load)
        return np.concatenate([y[n:], acc[0]])

    return solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-14, max_step=max_step,
                     dense_output=True)  # fmt: skip


def forces(system, sol, times, rail):
    n = system.n_dof
    y = sol.sol(times).T
    Y, Yd = rail(times)
    load = external_load(system, gravity=0.0)
    return accelerations(system, y[:, :n], y[:, n:], np.atleast_2d(Y).T, np.atleast_2d(Yd).T, load)[1].total


M, K, C = 2.0, 8.0e5, 2000.0  # lbf·s²/in, lbf/in, lbf·s/in (ζ = 0.79: the start transient dies fast)


@pytest.mark.parametrize("ratio", [0.5, 0.9, 1.6])
def test_lateral_base_excited_oscillator_in_steady_state(ratio):
    """Zero side clearance: m ÿ + c(ẏ − Ẏ) + k(y − Y) = 0 with Y = A sin ωt gives |y|/A =
    √((k² + (cω)²) / ((k − mω²)² + (cω)²)) once the start transient has decayed; the amplitude is
    read by a least-squares sine fit over the last two periods."""
    system = hand_system([[M]], [Contact("S", LATERAL, 0, -1, 0.0, K, C, 0.0, 0)])
    wn = np.sqrt(K / M)
    w, A = ratio * wn, 0.01
    settle = 30.0 / (C / (2 * M))  # e^-30 of the transient left
    period = 2 * np.pi / w
    alignment = lambda t: (np.atleast_1d(A * np.sin(w * t)), np.atleast_1d(A * w * np.cos(w * t)))  # noqa: E731
    sol = ride(system, alignment, settle + 2 * period, np.zeros(2), period / 40)
    t = np.linspace(settle, settle + 2 * period, 200)
    fit = np.linalg.lstsq(np.column_stack([np.sin(w * t), np.cos(w * t)]), sol.sol(t)[0], rcond=None)[0]
    expected = np.sqrt((K**2 + (C * w) ** 2) / ((K - M * w * w) ** 2 + (C * w) ** 2))
    np.testing.assert_allclose(np.hypot(*fit) / A, expected, rtol=1e-7)


def test_inside_the_side_clearance_nothing_moves():
    """Alignment smaller than the half-clearance and a centred start: no contact, y ≡ 0 exactly."""
    system = hand_system([[M]], [Contact("S", LATERAL, 0, -1, 0.0, K, C, 0.0625, 0)])
    A, w = 0.05, 300.0
    alignment = lambda t: (np.atleast_1d(A * np.sin(w * t)), np.atleast_1d(A * w * np.cos(w * t)))  # noqa: E731
    sol = ride(system, alignment, 0.1, np.zeros(2), 1e-3)
    assert np.all(sol.y == 0.0)
    assert np.all(forces(system, sol, np.linspace(0, 0.1, 101), alignment) == 0.0)


@pytest.mark.parametrize("lever", [0.0, 12.0])
def test_impact_on_a_side_face_peaks_at_v0_sqrt_k_m_eff(lever):
    """A body (mass m, inertia I) drifting at v0 across its clearance strikes the face at a lever ℓ
    from its centre: the contact coordinate u = y + ℓφ obeys an SDOF law with 1/m_eff = 1/m + ℓ²/I,
    so the peak force is v0·√(k·m_eff) (undamped)."""
    inertia, v0, half = 50.0, 30.0, 0.0625
    contact = Contact("S", LATERAL, 0, 1 if lever else -1, lever, K, 0.0, half, 0)
    system = hand_system(np.diag([M, inertia]), [contact])
    m_eff = 1.0 / (1.0 / M + lever**2 / inertia)
    y0 = np.array([0.0, 0.0, v0, 0.0])  # centred, moving towards the +y face
    still = lambda t: (np.zeros_like(np.atleast_1d(t)), np.zeros_like(np.atleast_1d(t)))  # noqa: E731
    arrive, stay = half / v0, np.pi * np.sqrt(m_eff / K)
    sol = ride(system, still, arrive + stay, y0, stay / 40)
    peak = np.abs(forces(system, sol, np.linspace(arrive, arrive + stay, 4001), still)).max()
    np.testing.assert_allclose(peak, v0 * np.sqrt(K * m_eff), rtol=1e-6)


def test_static_start_sits_on_the_rails_with_the_gaps():
    """Two vertical slippers under a beam-like body (heave, pitch) with weight W: each carries its
    share by the lever rule, compressed by F/k below its rail plus the half gap."""
    W, a, b, k, half = 1000.0, 40.0, 60.0, 5.0e5, 0.0625
    contacts = [Contact("F", VERTICAL, 0, 1, a, k, 0.0, half, 0), Contact("A", VERTICAL, 0, 1, -b, k, 0.0, half, 0)]
    system = hand_system(np.diag([W / 386.088, 3e3]), contacts, gravity_force=[W / 386.088, 0.0])
    rails = np.array([[0.01, -0.02]])
    eta = static_state(system, rails, external_load(system, gravity=386.088))
    F_f, F_a = W * b / (a + b), W * a / (a + b)
    u = np.array([eta[0, 0] + a * eta[0, 1], eta[0, 0] - b * eta[0, 1]])
    np.testing.assert_allclose(u, rails[0] - half - np.array([F_f, F_a]) / k, rtol=1e-12)
