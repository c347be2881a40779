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


def static_state(system: SpatialSystem, rail: np.ndarray, load: np.ndarray, *, max_iterations: int = 50) -> np.ndarray:
    """η (R, n) at rest on the rails under ``load``, by an active set on the contact states.

    With states σ fixed the equilibrium is linear: (K + Σ_active k B Bᵀ) η = f + Σ_active k (Y + σg) B.
    Coordinates nothing holds (sway without lateral slippers) stay at 0: the least-squares solution."""
    B, k, _, g = _law(system)
    R = rail.shape[0]
    vertical = np.array([c.direction == "vertical" for c in system.contacts])
    state = np.where(vertical & (load @ B.T < 0), -1.0, contact_states(-rail, g))  # weight down: on top
    eta = np.zeros((R, system.n_dof))
    todo = np.ones(R, dtype=bool)
    tol = 1e-12 * np.maximum(1.0, np.abs(rail).max(initial=0.0)) + 1e-12 * g.max(initial=0.0)
    for _ in range(max_iterations):
        for i in np.flatnonzero(todo):
            active = k * np.abs(state[i])
            A = system.stiffness + (B.T * active) @ B
            b = load + ((rail[i] + state[i] * g) * active) @ B
            eta[i] = np.linalg.lstsq(A, b, rcond=None)[0]
        r = eta @ B.T - rail
        new = contact_states(r, g)
        new = np.where(np.abs(np.abs(r) - g) <= tol, state, new)  # exactly at a face: keep
        settled = (new == state).all(axis=1)
        todo &= ~settled
        state = new
        if not todo.any():
            return eta
    raise RideInputError("initial", "no static equilibrium of the sled on its slippers was found; use initial: rest")
