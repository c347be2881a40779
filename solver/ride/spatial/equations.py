"""The 3-D ride's right-hand side and static start in plain NumPy, over R realizations at once.

This is the reference the compiled kernels are checked against, and what short or odd rides use.
For contact c with row B_c (``system.Contact``), rail value Y_c and rate Ẏ_c = v·Y'_c under it:
r_c = B_c·η − Y_c, the gap law of eqs. (16)-(19) (``solver.ride.contact``) gives F_c, and

    M η̈ = f(t) + Σ_c B_cᵀ F_c − C η̇ − K η,   f(t) = −g·(generalized weight) − a(t)·(Tᵀ M 1_x)
                                                  + L(t)·G_z + M_y(t)·G_θ,

the last two the quasi-steady aero loads (``AeroWrench``): their resultant about the cg, lift L and
pitch moment M_y, applied to the rigid body mass-proportionally (docs/ride-3d.md, *Aerodynamic loads*).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.ride.equations import QuasiSteadyLoads
from solver.ride.errors import RideInputError
from solver.ride.spatial.system import VERTICAL, SpatialSystem

INACTIVE_SPRING = 1e-3
RIGID_RIDE = (1, 2, 3, 4, 5)  # columns y, z, rx, ry, rz of ``rigid_coordinates``: the rigid motions integrated
FORE_AFT_ROUNDOFF = 1e-9  # the fore-aft column's effective mass against the sled's: round-off (≤ 5·10⁻²⁴ measured)
AERO_NOTE = (
    "aero: the quasi-steady loads' resultant about the cg (lift L, pitch moment M_y) applied to the rigid body, "
    "mass-proportional; thrust − drag is not applied (the downtrack motion is prescribed by the velocity)"
)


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


def external_load(
    system: SpatialSystem,
    *,
    gravity: float,
    downtrack_acceleration: float = 0.0,
    aero: AeroWrench | None = None,
    time: float = 0.0,
) -> np.ndarray:
    """f(t) (n,): the weight (g in model length/s², 0 for none), the downtrack inertia load and, with
    ``aero``, its loads at ``time``, added in the compiled ride's order (``integrator._at``)."""
    load = -gravity * system.gravity_force - downtrack_acceleration * system.downtrack_inertia
    if aero is None:
        return load
    for amplitude, vector in zip(aero.amplitudes(np.array([time]))[:, 0], aero.vectors, strict=True):
        load = load + amplitude * vector
    return load


@dataclass(frozen=True)
class AeroWrench:
    """Quasi-steady aero loads as projected force vectors: g(t) = L(t)·G_z + M_y(t)·G_θ.

    The resultant about the cg in model axes (x downtrack, y lateral, z up; M = r × F) is
    F_z = L and M_y = (h_T − h_cg)·T − (h_D − h_cg)·D − (x_L − x_cg)·L, −M_S of the planar
    ride's nose-up pitch (``solver.ride.equations``); a positive M_y pitches the nose down, as the
    3-D ride reports pitch. T − D along x is not applied: the downtrack motion is prescribed."""

    loads: QuasiSteadyLoads
    x_cg: float  # x of the cg in model coordinates (the frame x_L is given in)
    vectors: np.ndarray  # (2, n): G_z, G_θ, the generalized forces of a unit lift and a unit M_y

    def amplitudes(self, t: np.ndarray) -> np.ndarray:
        """(2, len(t)): L(t) and M_y(t), each table linear between its times and held at its ends."""
        q = self.loads
        T, D, L, x_L = (np.interp(t, q.times, a) for a in (q.thrust, q.drag, q.lift, q.lift_station))
        pitch = (q.thrust_height - q.cg_height) * T - (q.drag_height - q.cg_height) * D - (x_L - self.x_cg) * L
        return np.array([L, pitch])


def aero_wrench(system: SpatialSystem, loads: QuasiSteadyLoads) -> AeroWrench:
    """The aero loads of ``system``: w = (0, L, 0, M_y, 0) on the rigid motions (y, z, rx, ry, rz)
    about the cg, applied mass-proportionally as the thesis applies them to its rigid-body
    equations only: g = M R (Rᵀ M R)⁻¹ w, the inertia load of the rigid acceleration the wrench
    gives the free sled (its virtual work on each rigid motion is w: Rᵀ g = w)."""
    R = rigid_basis(system)
    MR = system.mass @ R
    unit = np.zeros((len(RIGID_RIDE), 2))
    unit[RIGID_RIDE.index(2), 0] = 1.0  # F_z
    unit[RIGID_RIDE.index(4), 1] = 1.0  # M_y
    vectors = MR @ np.linalg.solve(R.T @ MR, unit)
    return AeroWrench(loads, cg_station(system), np.ascontiguousarray(vectors.T))


def rigid_basis(system: SpatialSystem) -> np.ndarray:
    """R (n, 5): η of the rigid motions y, z, rx, ry, rz about the cg (``rigid_coordinates``).

    The fore-aft column is left out: the fore-aft rigid coordinate is prescribed and not
    integrated (``system.spatial_system``), and no coordinate kept moves the sled uniformly
    fore-aft, so that column is zero but for round-off — checked here, since a load on it would
    act on a motion the ride does not have. The other five move mass whenever the mass matrix is
    positive definite (``prepare._check_mass``), so none of them vanishes."""
    R = system.rigid_coordinates
    fore_aft, heave = (float(R[:, a] @ system.mass @ R[:, a]) for a in (0, 2))
    if not fore_aft <= FORE_AFT_ROUNDOFF * heave:
        raise RideInputError(
            "aero", f"the integrated coordinates move {fore_aft:.3g} of the sled's {heave:.3g} mass uniformly fore-aft"
        )
    return R[:, list(RIGID_RIDE)]


def cg_station(system: SpatialSystem) -> float:
    """x of the cg: a unit pitch about it (rotation about +y) moves a slipper's z by −(x − x_cg)."""
    c = next(c for c in system.contacts if c.direction == VERTICAL)
    return c.station + float(system.rigid_coordinates[c.dof, 4])


def accelerations(system: SpatialSystem, eta, eta_dot, rail, rail_rate, load) -> tuple[np.ndarray, ContactForces]:
    """η̈ (R, n) and the contact forces, for states η, η̇ (R, n) and rails (R, C); with friction,
    each contact adds −|F_c| μ_c X_s (``SpatialSystem.friction_rows``)."""
    forces = contact_forces(system, eta, eta_dot, rail, rail_rate)
    B = system.contact_matrix()
    rhs = load + forces.total @ B - eta_dot @ system.damping.T - eta @ system.stiffness.T
    if system.friction_rows is not None:
        rhs = rhs - np.abs(forces.total) @ system.friction_rows
    return np.linalg.solve(system.mass, rhs.T).T, forces


def static_state(system: SpatialSystem, rail: np.ndarray, load: np.ndarray, *, max_iterations: int = 60) -> np.ndarray:
    """η (R, n) at rest on the rails under ``load``: the minimum of the potential energy

        Π(η) = ½ ηᵀKη − fᵀη + Σ_c ½ k_c δ̄_c(B_c·η − Y_c)²,

    convex and piecewise quadratic (δ̄² is a squared dead zone), by Newton's method with a
    backtracking line search: an active set alone can cycle when a warped rail lifts a slipper of a
    stiff sled off its face. Coordinates nothing holds (sway without lateral slippers) stay at 0
    (minimum-norm steps). Every realization takes its own Newton steps and halvings; they are
    taken together, stacked array operations for all realizations not yet at rest, each
    realization's arithmetic its own (it has the bits it has alone)."""
    B, k, _, g = _law(system)
    K = system.stiffness
    rail = np.asarray(rail, float)
    R = rail.shape[0]
    x = np.zeros((R, system.n_dof))
    energy, grad, active = _potential(K, load, B, k, g, rail, x)
    scale = np.maximum(
        np.maximum(float(np.abs(load).max()), np.abs(k * (np.abs(rail) + g)).max(axis=1, initial=0.0)), 1e-300
    )
    held = _held_basis(K, B, k)
    todo = np.arange(R)
    for _ in range(max_iterations):
        todo = todo[np.abs(grad[todo]).max(axis=1) > 1e-10 * scale[todo]]  # forces balance to 10⁻¹⁰ of the largest load
        if todo.size == 0:
            return x
        step = -_newton_steps(K, B, k, active[todo] != 0, grad[todo], held)
        slope = _dots(grad[todo], step)
        t = np.ones(todo.size)
        pending = np.arange(todo.size)  # positions in ``todo`` still halving
        while pending.size:
            r = todo[pending]
            trial = x[r] + t[pending, None] * step[pending]
            e_trial, g_trial, a_trial = _potential(K, load, B, k, g, rail[r], trial)
            roundoff = 1e-13 * (np.abs(energy[r]) + scale[r] * np.abs(trial).max(axis=1))
            ok = (e_trial <= energy[r] + 1e-4 * t[pending] * slope[pending] + roundoff) | (t[pending] < 1e-12)
            done = r[ok]
            x[done], energy[done], grad[done], active[done] = trial[ok], e_trial[ok], g_trial[ok], a_trial[ok]
            pending = pending[~ok]
            t[pending] *= 0.5
    raise RideInputError("initial", "no static equilibrium of the sled on its slippers was found; use initial: rest")


def _potential(K, load, B, k, g, rail, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Π, ∇Π and each contact's active spring for states x (R, n) on rails (R, C)."""
    r = _times(x, B.T) - rail
    state = contact_states(r, g)
    dbar = (r - state * g) * np.abs(state)
    Kx = _times(x, K.T)
    energy = 0.5 * _dots(x, Kx) - _times(x, load[:, None])[:, 0] + 0.5 * _dots(k * dbar, dbar)
    return energy, Kx - load + _times(k * dbar, B), k * np.abs(state)


def _times(a: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Each row of a (R, m) times M (m, p), as R products of their own: a row's bits do not depend on
    the others or on R (a matrix product of the whole stack may block its sums differently)."""
    return (a[:, None, :] @ M)[:, 0]


def _dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-by-row dot products of a and b (R, m), each a product of its own (``_times``)."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


def _held_basis(K: np.ndarray, B: np.ndarray, k: np.ndarray) -> np.ndarray | None:
    """An orthonormal basis of the coordinates something holds, or None for all of them. Every step's
    matrix K + Bᵀ diag(s) B has s > 0 at every contact, so its null space, null(K) ∩ null(B), is the
    same at every step of every realization: found once, from the softest such matrix, with
    ``np.linalg.lstsq``'s cut-off (singular values below ε·n of the largest)."""
    u, sv, _ = np.linalg.svd(K + (B.T * (INACTIVE_SPRING * k)) @ B)
    held = sv > np.finfo(float).eps * K.shape[0] * sv[0]
    return None if held.all() else u[:, held]


def _newton_steps(K, B, k, engaged: np.ndarray, grad: np.ndarray, held: np.ndarray | None) -> np.ndarray:
    """Minimum-norm solutions of (K + Bᵀ diag(s_r) B) x_r = grad_r (R, n), in the held coordinates.

    A contact in its gap adds a thousandth of its spring to the step's matrix, so the weight finds the
    railhead instead of a flat direction (the line search keeps every step downhill). s_r is thus
    k or k/1000 per contact, as ``engaged`` (R, C) says: the rows share at most 2^C matrices, far
    fewer in practice, each inverted once; a row's step is its gradient times its pattern's inverse
    (``_times``: the bits a realization has alone)."""
    patterns, which = np.unique(_pattern_codes(engaged), return_inverse=True)
    step = np.empty_like(grad)
    for p in range(patterns.size):
        rows = np.flatnonzero(which == p)
        A = K + (B.T * np.where(engaged[rows[0]], k, INACTIVE_SPRING * k)) @ B
        if held is None:
            step[rows] = _times(grad[rows], np.linalg.inv(A).T)
        else:
            inverse = np.linalg.inv(held.T @ A @ held)
            step[rows] = _times(_times(_times(grad[rows], held), inverse.T), held.T)
    return step


def _pattern_codes(engaged: np.ndarray) -> np.ndarray:
    """One label per row of the boolean (R, C): its bits as bytes (any C), compared whole."""
    packed = np.ascontiguousarray(np.packbits(engaged, axis=1))
    return packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
