"""The 3-D ride's right-hand side and static start in plain NumPy, over R realizations at once.

This is the reference the compiled kernels are checked against, and what short or odd rides use.
For contact c with row B_c (``system.Contact``), rail value Y_c and rate Ẏ_c = v·Y'_c under it:
r_c = B_c·η − Y_c, the gap law of eqs. (16)-(19) (``solver.ride.contact``) gives F_c, and

    M η̈ = f(t) + Σ_c B_cᵀ F_c − C η̇ − K η,   f(t) = −g·(generalized weight) − a(t)·(Tᵀ M 1_x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.ride.errors import RideInputError
from solver.ride.spatial.system import SpatialSystem

INACTIVE_SPRING = 1e-3


@dataclass(frozen=True)
class ContactForces:
    """Per realization and contact (R, C): spring, damper, total force and contact state (−1, 0, +1)."""

    spring: np.ndarray
    damper: np.ndarray
    total: np.ndarray
    state: np.ndarray


def _law(system: SpatialSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    B = system.contact_matrix()
    k = np.array([c.stiffness for c in system.contacts])
    c = np.array([c.damping for c in system.contacts])
    g = np.array([c.half_gap for c in system.contacts])
    return B, k, c, g


def contact_states(r: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """+1 lip against the far face (r ≥ g), −1 on the near face (r < −g), 0 inside the gap."""
    return np.where(r >= half_gap, 1.0, np.where(r < -half_gap, -1.0, 0.0))


def contact_forces(system: SpatialSystem, eta, eta_dot, rail, rail_rate) -> ContactForces:
    """The gap law at every contact: F = −k δ̄ − c (B·η̇ − Ẏ) in contact, 0 in the gap."""
    B, k, c, g = _law(system)
    r = eta @ B.T - rail
    state = contact_states(r, g)
    spring = -k * (r - state * g) * np.abs(state)
    damper = c * (eta_dot @ B.T - rail_rate) * np.abs(state)
    return ContactForces(spring, damper, spring - damper, state)


def external_load(system: SpatialSystem, *, gravity: float, downtrack_acceleration: float = 0.0) -> np.ndarray:
    """f(t) (n,): the weight (g in model length/s², 0 for none) and the downtrack inertia load."""
    return -gravity * system.gravity_force - downtrack_acceleration * system.downtrack_inertia


def accelerations(system: SpatialSystem, eta, eta_dot, rail, rail_rate, load) -> tuple[np.ndarray, ContactForces]:
    """η̈ (R, n) and the contact forces, for states η, η̇ (R, n) and rails (R, C)."""
    forces = contact_forces(system, eta, eta_dot, rail, rail_rate)
    B = system.contact_matrix()
    rhs = load + forces.total @ B - eta_dot @ system.damping.T - eta @ system.stiffness.T
    return np.linalg.solve(system.mass, rhs.T).T, forces


def static_state(system: SpatialSystem, rail: np.ndarray, load: np.ndarray, *, max_iterations: int = 60) -> np.ndarray:
    """η (R, n) at rest on the rails under ``load``: the minimum of the potential energy

        Π(η) = ½ ηᵀKη − fᵀη + Σ_c ½ k_c δ̄_c(B_c·η − Y_c)²,

    convex and piecewise quadratic (δ̄² is a squared dead zone), by Newton's method with a
    backtracking line search: an active set alone can cycle when a warped rail lifts a slipper of a
    stiff sled off its face. Coordinates nothing holds (sway without lateral slippers) stay at 0
    (least-squares steps)."""
    B, k, _, g = _law(system)
    K = system.stiffness
    eta = np.zeros((rail.shape[0], system.n_dof))
    for i in range(rail.shape[0]):
        eta[i] = _minimum(K, load, B, k, g, rail[i], max_iterations)
    return eta


def _potential(K, load, B, k, g, rail, x) -> tuple[float, np.ndarray, np.ndarray]:
    r = B @ x - rail
    state = contact_states(r, g)
    dbar = (r - state * g) * np.abs(state)
    energy = 0.5 * x @ K @ x - load @ x + 0.5 * float(np.sum(k * dbar * dbar))
    return energy, K @ x - load + B.T @ (k * dbar), k * np.abs(state)


def _minimum(K, load, B, k, g, rail, max_iterations) -> np.ndarray:
    x = np.zeros(K.shape[0])
    energy, grad, active = _potential(K, load, B, k, g, rail, x)
    scale = max(float(np.abs(load).max()), float(np.abs(k * (np.abs(rail) + g)).max(initial=0.0)), 1e-300)
    for _ in range(max_iterations):
        if np.abs(grad).max() <= 1e-10 * scale:  # forces balance to 10⁻¹⁰ of the largest load
            return x
        # a contact in its gap adds a thousandth of its spring to the step's matrix, so the weight
        # finds the railhead instead of a flat direction; the line search keeps every step downhill
        soft = active + INACTIVE_SPRING * k * (active == 0)
        step = -np.linalg.lstsq(K + (B.T * soft) @ B, grad, rcond=None)[0]
        slope = float(grad @ step)
        t = 1.0
        while True:
            trial = x + t * step
            e_trial, g_trial, a_trial = _potential(K, load, B, k, g, rail, trial)
            roundoff = 1e-13 * (abs(energy) + scale * float(np.abs(trial).max()))
            if e_trial <= energy + 1e-4 * t * slope + roundoff or t < 1e-12:
                break
            t *= 0.5
        x, energy, grad, active = trial, e_trial, g_trial, a_trial
    raise RideInputError("initial", "no static equilibrium of the sled on its slippers was found; use initial: rest")
