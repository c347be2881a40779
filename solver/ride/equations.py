"""The reduced equations of motion, eq. (33): M η̈ + C η̇ + K η = F(t, η, η̇), η = (z, θ, q_1…q_k).

Built here from a ``ModalModel`` and the slipper data, in plain numpy (nothing here is hot):

- M, eq. (10): m = Σm_i, I = Σm_i(x_i−x_cg)², M12 = 0; rigid–elastic coupling M1,j+2 = Σm_iφ_ij and
  M2,j+2 = Σm_i(x_i−x_cg)φ_ij; M_{j+2,j+2} the generalized mass **as given** (over all DOFs of the
  FE model, so not Σm_iφ_ij²); elastic–elastic off-diagonals 0 (orthogonal modes).
- K, eq. (13): diag(0, 0, M_jj ω_j²).  C, eqs. (15) and (39): diag(0, 0, 2ξ_jω_jM_jj); the rigid
  body is damped only by the slipper dashpots (Appendix A), which live in F.
- F, eq. (40): F1 = ΣF_s + F_S(t), F2 = Σℓ_sF_s + M_S(t), rows 3… zero (the modes are pinned at
  the slippers, so the slipper forces do no work on them). Quasi-steady loads (docs/design.md §5, Fig. 5):
  F_S = L − W, M_S = L(x_L−x_cg) + T(h_cg−h_T) + D(h_D−h_cg).

The kernel needs M⁻¹ times a vector whose elastic rows are only −Cη̇−Kη; the Schur complement of
the diagonal elastic block does that in O(k) instead of O(k²) (``schur``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from solver.modal_model import ModalModel
from solver.ride.contact import ON_TOP, UNDER, contact_state
from solver.ride.errors import RideInputError
from solver.units import UnitSystem, unit_system

# contact_state's own (uncompiled) definition works elementwise on arrays; the compiled one takes
# scalars, and from Python each call would pay a dispatch.
_contact_states = contact_state.py_func

# The AB4/AM4 PECE scheme on y' = λy is stable for h·|λ| ≤ 0.89 whatever the damping ratio of λ
# between 0.02 and 1 (0.92 for ξ = 0.02-0.05; 1.28 on the real axis); beyond, a spurious root
# leaves the unit circle (12 % growth a step at h·ω = 1). Below ξ = 0.02 the region pinches
# towards the imaginary axis (0.76 at ξ = 0.01): an undamped motion grows slowly at any step
# (10⁻⁷ a step at h·ω = 0.1). So the step check computes the scheme's own growth for every
# eigenvalue of the ride (``PECE_GROWTH_LIMIT`` over the run), and this is the bound it quotes.
PECE_STABILITY_LIMIT = 0.89
PECE_GROWTH_LIMIT = 1e-3  # largest spurious amplitude growth over a whole ride


def pece_root_modulus(z):
    """Largest |root| of AB4/AM4 PECE's characteristic polynomial on y' = λy, z = hλ
    (a number, or an array of them: then an array)."""
    z = np.asarray(z, dtype=complex)
    b = [c * z / 24 for c in (55.0, -59.0, 37.0, -9.0)]
    c0 = 1 + 19 * z / 24 + 9 * z / 24 * (1 + b[0])
    c1 = -5 * z / 24 + 9 * z / 24 * b[1]
    c2 = z / 24 + 9 * z / 24 * b[2]
    c3 = 9 * z / 24 * b[3]
    # ζ⁴ = c0 ζ³ + c1 ζ² + c2 ζ + c3: the companion matrices' eigenvalues are the roots
    comp = np.zeros((*z.shape, 4, 4), dtype=complex)
    comp[..., 0, :] = np.stack([c0, c1, c2, c3], axis=-1)
    comp[..., 1, 0] = comp[..., 2, 1] = comp[..., 3, 2] = 1.0
    rho = np.abs(np.linalg.eigvals(comp)).max(axis=-1)
    return float(rho) if rho.ndim == 0 else rho


@dataclass(frozen=True)
class SlipperSupport:
    """One slipper as the ride sees it (eqs. 16-19)."""

    name: str
    station: float  # x_s
    lever: float  # ℓ_s = x_s − x_cg (ℓ_F > 0 forward, −ℓ_A aft)
    stiffness: float  # k_s
    gap: float  # ε, the full gap; the half-gap ε/2 enters δ̄
    damping: float  # c_s
    offset: float  # track position relative to X̄ (0 for the aft slippers, ℓ = ℓ_F + ℓ_A forward)

    @property
    def half_gap(self) -> float:
        return 0.5 * self.gap


@dataclass(frozen=True)
class QuasiSteadyLoads:
    """Thrust T, drag D, lift L (time tables) and the Fig. 5 heights above the railhead.

    Between table times every quantity is interpolated linearly; outside, the end values hold.
    """

    times: np.ndarray = field(default_factory=lambda: np.zeros(1))
    thrust: np.ndarray = field(default_factory=lambda: np.zeros(1))
    drag: np.ndarray = field(default_factory=lambda: np.zeros(1))
    lift: np.ndarray = field(default_factory=lambda: np.zeros(1))
    lift_station: np.ndarray = field(default_factory=lambda: np.zeros(1))  # x_L
    thrust_height: float = 0.0  # h_T
    drag_height: float = 0.0  # h_D
    cg_height: float = 0.0  # h_cg

    def table(self) -> np.ndarray:
        """(n, 5) rows of (t, T, D, L, x_L) for the kernel."""
        return np.ascontiguousarray(np.column_stack([self.times, self.thrust, self.drag, self.lift, self.lift_station]))

    def at(self, t: float, *, weight: float, x_cg: float) -> tuple[float, float]:
        """(F_S, M_S) at time t (docs/design.md §5)."""
        T, D, L, xL = (
            float(np.interp(t, self.times, a)) for a in (self.thrust, self.drag, self.lift, self.lift_station)
        )
        f_s = L - weight
        m_s = L * (xL - x_cg) + T * (self.cg_height - self.thrust_height) + D * (self.drag_height - self.cg_height)
        return f_s, m_s


@dataclass(frozen=True)
class Velocity:
    """Downtrack speed v(t) as a table (a constant is a one-row table) and X̄(t) = X̄0 + ∫v dt.

    v is linear between table times (constant outside), so X̄ is exactly piecewise quadratic.
    """

    times: np.ndarray
    values: np.ndarray
    start_position: float = 0.0

    @classmethod
    def constant(cls, v: float, start_position: float = 0.0) -> Velocity:
        return cls(np.array([0.0]), np.array([float(v)]), start_position)

    def table(self) -> np.ndarray:
        """(n, 3) rows of (t, v, X̄) at the table times, X̄ integrated exactly (trapezoids)."""
        t, v = np.asarray(self.times, float), np.asarray(self.values, float)
        x = np.empty_like(t)
        x[0] = self.start_position + v[0] * t[0]  # constant v before the first entry, from t = 0
        x[1:] = x[0] + np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))
        return np.ascontiguousarray(np.column_stack([t, v, x]))

    def position(self, t):
        """X̄(t): aft slipper's track position."""
        tab = self.table()
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(tab[:, 0], t, side="right") - 1, 0, len(tab) - 1)
        tau = t - tab[i, 0]
        nxt = np.minimum(i + 1, len(tab) - 1)
        dt = tab[nxt, 0] - tab[i, 0]
        a = np.where(dt > 0, (tab[nxt, 1] - tab[i, 1]) / np.where(dt > 0, dt, 1.0), 0.0)
        a = np.where(tau >= 0, a, 0.0)
        a = np.where(t >= tab[-1, 0], 0.0, a)
        return tab[i, 2] + tab[i, 1] * tau + 0.5 * a * tau**2

    @property
    def maximum(self) -> float:
        return float(np.max(self.values))


@dataclass(frozen=True)
class RideSystem:
    """Everything eq. (33) needs, in the model's consistent units."""

    units: UnitSystem
    stations: np.ndarray  # x_i (N,)
    masses: np.ndarray  # m_i (N,)
    phi: np.ndarray  # φ_ij (N, k)
    omega: np.ndarray  # ω_j (k,)
    modal_damping: np.ndarray  # ξ_j (k,)
    generalized_mass: np.ndarray  # M_jj (k,)
    mode_numbers: tuple[int, ...]  # 1-based numbers of the retained modes in the modal model
    slippers: tuple[SlipperSupport, ...]
    gravity: float  # g in the model's length unit per s², 0 when gravity is off
    loads: QuasiSteadyLoads
    gravity_on_modes: bool = False  # beyond the thesis: weight's generalized force −g·M1,j+2 on q_j
    no_sign_change: bool = False  # docs/design.md §5's damper option

    # ---- eq. (10) and friends

    @property
    def n_modes(self) -> int:
        return len(self.omega)

    @property
    def n_dof(self) -> int:
        return self.n_modes + 2

    @cached_property
    def mass(self) -> float:
        return float(self.masses.sum())

    @cached_property
    def x_cg(self) -> float:
        return float((self.masses * self.stations).sum() / self.mass)

    @cached_property
    def inertia(self) -> float:
        return float((self.masses * (self.stations - self.x_cg) ** 2).sum())

    @property
    def weight(self) -> float:
        return self.mass * self.gravity

    @cached_property
    def coupling(self) -> np.ndarray:
        """(2, k): rows M1,j+2 = Σm_iφ_ij and M2,j+2 = Σm_i(x_i−x_cg)φ_ij of eq. (10)."""
        # exactly rounded sums (math.fsum): a mode's coupling must not depend on which other modes
        # are retained (BLAS products may round differently for different k, and the ride is
        # sensitive to the last bit, see docs/ride.md)
        lever = self.stations - self.x_cg
        out = np.empty((2, self.n_modes))
        for j in range(self.n_modes):
            out[0, j] = math.fsum(self.masses * self.phi[:, j])
            out[1, j] = math.fsum(self.masses * lever * self.phi[:, j])
        return out

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        n, k = self.n_dof, self.n_modes
        M = np.zeros((n, n))
        M[0, 0], M[1, 1] = self.mass, self.inertia
        M[:2, 2:] = self.coupling
        M[2:, :2] = self.coupling.T
        M[2:, 2:] = np.diag(self.generalized_mass) if k else np.zeros((0, 0))
        return M

    @cached_property
    def modal_stiffness(self) -> np.ndarray:
        """K_jj = M_jj ω_j² (eq. 13)."""
        return self.generalized_mass * self.omega**2

    @cached_property
    def modal_damping_coefficient(self) -> np.ndarray:
        """C_jj = 2 ξ_j ω_j M_jj (eq. 39)."""
        return 2.0 * self.modal_damping * self.omega * self.generalized_mass

    @cached_property
    def modal_gravity_force(self) -> np.ndarray:
        """Generalized weight on each mode, −g Σm_iφ_ij, when ``gravity_on_modes``; else 0 (eq. 40)."""
        if not self.gravity_on_modes:
            return np.zeros(self.n_modes)
        return -self.gravity * self.coupling[0]

    @cached_property
    def node_matrix(self) -> np.ndarray:
        """(N, k+2): vertical acceleration of mass point i is row i · η̈ (eq. 4 differentiated twice)."""
        return np.column_stack([np.ones_like(self.stations), self.stations - self.x_cg, self.phi])

    def schur(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(S⁻¹ (2×2), B (2×k), D⁻¹ (k)) with S = R − B D⁻¹ Bᵀ, R = diag(m, I), D = diag(M_jj).

        For M η̈ = f: a_r = S⁻¹ (f_r − B D⁻¹ f_e), a_e = D⁻¹ (f_e − Bᵀ a_r).
        """
        B = self.coupling
        dinv = 1.0 / self.generalized_mass
        s00 = self.mass - math.fsum(B[0] * B[0] * dinv)
        s01 = -math.fsum(B[0] * B[1] * dinv)
        s11 = self.inertia - math.fsum(B[1] * B[1] * dinv)
        det = s00 * s11 - s01 * s01
        return np.array([[s11 / det, -s01 / det], [-s01 / det, s00 / det]]), B, dinv

    # ---- linearized all-contact system: the stability bound

    def contact_stiffness(self) -> np.ndarray:
        """K + Σ_s k_s e_s e_sᵀ with e_s = (1, ℓ_s, 0…): every slipper in contact."""
        K = np.diag(np.concatenate([[0.0, 0.0], self.modal_stiffness]))
        Cd = np.diag(np.concatenate([[0.0, 0.0], self.modal_damping_coefficient]))
        for s in self.slippers:
            e = np.zeros(self.n_dof)
            e[0], e[1] = 1.0, s.lever
            K += s.stiffness * np.outer(e, e)
            Cd += s.damping * np.outer(e, e)
        return K, Cd

    @cached_property
    def _eigenvalues(self) -> np.ndarray:
        return np.concatenate([self.eigenvalues_in_contact(), self.eigenvalues_free()])

    def eigenvalues_in_contact(self) -> np.ndarray:
        """Eigenvalues λ of the first-order system with every slipper in contact (rad/s)."""
        K, Cd = self.contact_stiffness()
        Minv = np.linalg.inv(self.mass_matrix)
        n = self.n_dof
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ Cd]])
        return np.linalg.eigvals(A)

    def highest_rate(self) -> tuple[float, str]:
        """max |λ| over the all-contact system (adding contact only raises frequencies), and its name.

        The name is the DOF that carries most of the fastest mode's kinetic energy: an elastic mode
        ("mode 6") or the rigid sled bouncing/pitching on its slipper springs.
        """
        top = float(np.max(np.abs(self.eigenvalues_in_contact())))
        K, _ = self.contact_stiffness()
        _, vectors = scipy.linalg.eigh(K, self.mass_matrix)
        fastest = vectors[:, -1]
        energy = fastest**2 * np.diag(self.mass_matrix)
        dof = int(np.argmax(energy))
        what = f"mode {self.mode_numbers[dof - 2]}" if dof >= 2 else "the sled on its slipper springs"
        return top, what

    def eigenvalues_free(self) -> np.ndarray:
        """Eigenvalues of the first-order system with no slipper in contact (free flight)."""
        K = np.diag(np.concatenate([[0.0, 0.0], self.modal_stiffness]))
        Cd = np.diag(np.concatenate([[0.0, 0.0], self.modal_damping_coefficient]))
        Minv = np.linalg.inv(self.mass_matrix)
        n = self.n_dof
        return np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ Cd]]))

    @cached_property
    def _worst_roots(self) -> dict[float, float]:
        return {}

    def _worst_root(self, h: float) -> float:
        """max(1, max over λ of ρ(hλ)), kept per step: a system rides many times at one step, and the
        companion eigenvalues cost a third of a millisecond."""
        if h not in self._worst_roots:
            self._worst_roots[h] = max(1.0, float(pece_root_modulus(h * self._eigenvalues).max()))
        return self._worst_roots[h]

    def check_step(self, h: float, n_steps: int = 1, *, field: str = "integrator.steps_per_station") -> None:
        """Refuse a step the PECE scheme would not integrate stably.

        For every eigenvalue λ of the ride linearized with all slippers in contact and with none,
        the scheme's largest root ρ(hλ) must not grow a motion by more than ``PECE_GROWTH_LIMIT``
        over the run: ρⁿ ≤ 1 + 10⁻³. For damping ratios ≥ 0.02 that is h·|λ| ≲ 0.89.
        """
        worst = self._worst_root(h)
        growth = math.exp(min(700.0, n_steps * math.log(worst)))
        if growth > 1.0 + PECE_GROWTH_LIMIT:
            top, what = self.highest_rate()
            raise RideInputError(
                field,
                f"the step h = {h:.4g} s is too coarse for {what}: |λ|max = {top:.6g} rad/s "
                f"({top / (2 * np.pi):.5g} Hz), h·|λ| = {h * top:.3g}; AB4/AM4 PECE would amplify a motion "
                f"{growth:.4g}-fold over the {n_steps} steps (allowed {1 + PECE_GROWTH_LIMIT:g}). "
                f"It is stable for h·|λ| ≤ {PECE_STABILITY_LIMIT} at damping ratios ≥ 0.02, "
                f"i.e. h ≤ {PECE_STABILITY_LIMIT / top:.4g} s here; lightly damped modes need less",
            )

    # ---- initial state

    def static_equilibrium(self, rail_heights: np.ndarray, t0: float = 0.0) -> np.ndarray:
        """η at rest on the slippers over one set of rail heights (S,); see ``static_equilibria``."""
        return self.static_equilibria(np.asarray(rail_heights, dtype=float)[None, :], t0)[0]

    def static_equilibria(self, rail_heights: np.ndarray, t0: float = 0.0) -> np.ndarray:
        """η (R, n) at rest on the slippers under weight and the quasi-steady loads at t0, for R sets
        of rail heights Y_s (R, S) at once (an ensemble's realizations).

        Solved by an active set on the contact states: K_rigid (z, θ) balances F_S, M_S with the
        slippers that touch, q_j = F_j / K_jj. Every realization's row takes the same operations
        whatever R is, so a realization starts from the same bits alone or in an ensemble.
        """
        Y = np.asarray(rail_heights, dtype=float)
        R = Y.shape[0]
        f_s, m_s = self.loads.at(t0, weight=self.weight, x_cg=self.x_cg)
        eta = np.zeros((R, self.n_dof))
        if self.n_modes:
            eta[:, 2:] = self.modal_gravity_force / self.modal_stiffness
        lever = np.array([s.lever for s in self.slippers])
        k = np.array([s.stiffness for s in self.slippers])
        g = np.array([s.half_gap for s in self.slippers])
        if f_s == 0.0 and m_s == 0.0:
            state = _contact_states(-Y, g)
            todo = state.any(axis=1)  # unloaded and free inside every gap: the gaps' centres
        else:
            state = np.full(Y.shape, float(ON_TOP if f_s < 0 else UNDER))
            todo = np.ones(R, dtype=bool)
        tol = 1e-12 * np.maximum(np.maximum(1.0, np.abs(Y).max(axis=1)), g.max())
        for _ in range(50):
            rows = np.flatnonzero(todo)
            if rows.size == 0:
                return eta
            st, Yr = state[rows], Y[rows]
            ka = k * (st != 0)
            A = np.empty((rows.size, 2, 2))
            A[:, 0, 0] = ka.sum(axis=1)
            A[:, 0, 1] = A[:, 1, 0] = (ka * lever).sum(axis=1)
            A[:, 1, 1] = (ka * lever * lever).sum(axis=1)
            if np.any(np.abs(np.linalg.det(A)) <= 1e-12 * np.maximum(1.0, np.abs(A).max(axis=(1, 2))) ** 2):
                break  # the touching slippers of some realization cannot hold both force and moment
            # ΣF_s + F_S = 0 and Σℓ_sF_s + M_S = 0 with F_s = −k_s (z + ℓ_sθ − Y_s − σ_s g_s)
            target = Yr + st * g
            rhs = np.stack([(ka * target).sum(axis=1) + f_s, (ka * lever * target).sum(axis=1) + m_s], axis=1)
            z, th = np.linalg.solve(A, rhs[:, :, None])[:, :, 0].T
            r = z[:, None] + lever * th[:, None] - Yr
            new = _contact_states(r, g)
            new = np.where(np.abs(np.abs(r) - g) <= tol[rows, None], st, new)  # exactly at the gap edge: keep
            settled = (new == st).all(axis=1)
            eta[rows[settled], 0], eta[rows[settled], 1] = z[settled], th[settled]
            todo[rows[settled]] = False
            state[rows] = new
        raise RideInputError(
            "initial", "no static equilibrium of the sled on its slippers was found; use initial: rest"
        )


def retained(modal: ModalModel, modes: int | list[int] | None) -> list[int]:
    """0-based indices of the retained modes: the first k, or a 1-based list (thesis: 6)."""
    k_all = modal.n_modes
    if modes is None:
        return list(range(k_all))
    if isinstance(modes, int):
        if modes < 0 or modes > k_all:
            raise RideInputError("modes", f"{modes} modes asked for but the modal model has {k_all}")
        return list(range(modes))
    bad = [j for j in modes if not 1 <= j <= k_all]
    if bad:
        raise RideInputError("modes", f"mode numbers {bad} are not in the modal model (1…{k_all})")
    if len(set(modes)) != len(modes):
        raise RideInputError("modes", f"mode numbers repeat: {modes}")
    return [j - 1 for j in modes]


def build_system(
    modal: ModalModel,
    *,
    slipper_stiffness: dict[str, float],
    slipper_gap: dict[str, float],
    slipper_damping: dict[str, float],
    modes: int | list[int] | None = None,
    modal_damping: float | list[float] = 0.0,
    gravity: bool = True,
    loads: QuasiSteadyLoads | None = None,
    gravity_on_modes: bool = False,
    no_sign_change: bool = False,
) -> RideSystem:
    """Assemble eq. (33) for a modal model. Per-slipper dicts are keyed by slipper name."""
    keep = retained(modal, modes)
    x, m = modal.x, modal.m
    phi = modal.phi_matrix[:, keep]
    omega = modal.omega[keep]
    gm = np.asarray(modal.generalized_mass, dtype=float)[keep]
    xi = (
        np.broadcast_to(np.asarray(modal_damping, dtype=float), (modal.n_modes,))
        if np.ndim(modal_damping) == 0
        else np.asarray(modal_damping, float)
    )
    if len(xi) == modal.n_modes:
        xi = xi[keep]
    if len(xi) != len(keep):
        raise RideInputError("modal_damping", f"{len(xi)} damping ratios given for {len(keep)} retained modes")
    if np.any(xi < 0) or np.any(xi >= 1):
        raise RideInputError("modal_damping", "every ξ_j must be in [0, 1)")
    names = [s.name for s in modal.slippers]
    if not names:
        raise RideInputError("slippers", "the modal model has no slippers")
    for what, table in (("stiffness", slipper_stiffness), ("gap", slipper_gap), ("damping", slipper_damping)):
        unknown = sorted(set(table) - set(names))
        if unknown:
            raise RideInputError(f"slippers.{what}", f"slippers {unknown} are not in the model (it has {names})")
    lo, hi = float(x.min()), float(x.max())
    mass, xcg = float(m.sum()), float((m * x).sum() / m.sum())
    x_aft = min(s.x for s in modal.slippers)
    supports = []
    for s in modal.slippers:
        k, eps, c = slipper_stiffness[s.name], slipper_gap[s.name], slipper_damping[s.name]
        if not s.x >= lo - 1e-9 * max(1.0, abs(lo)) or not s.x <= hi + 1e-9 * max(1.0, abs(hi)):
            raise RideInputError(
                f"slippers.{s.name}", f"station x = {s.x:g} lies outside the model's mass points [{lo:g}, {hi:g}]"
            )
        if not k > 0:
            raise RideInputError(f"slippers.{s.name}.stiffness", f"must be positive, got {k}")
        if not eps >= 0:
            raise RideInputError(f"slippers.{s.name}.gap", f"must be ≥ 0, got {eps}")
        if not c >= 0:
            raise RideInputError(f"slippers.{s.name}.damping", f"must be ≥ 0, got {c}")
        supports.append(SlipperSupport(s.name, s.x, s.x - xcg, float(k), float(eps), float(c), s.x - x_aft))
    system = RideSystem(
        units=unit_system(modal.units),
        stations=x,
        masses=m,
        phi=np.ascontiguousarray(phi),
        omega=omega,
        modal_damping=np.asarray(xi, dtype=float),
        generalized_mass=gm,
        mode_numbers=tuple(j + 1 for j in keep),
        slippers=tuple(supports),
        gravity=unit_system(modal.units).gravity if gravity else 0.0,
        loads=loads or QuasiSteadyLoads(),
        gravity_on_modes=gravity_on_modes,
        no_sign_change=no_sign_change,
    )
    _check_mass_matrix(system, mass)
    return system


def _check_mass_matrix(system: RideSystem, mass: float) -> None:
    """M must be positive definite: M_jj must exceed the vertical part the coupling implies."""
    try:
        np.linalg.cholesky(system.mass_matrix)
    except np.linalg.LinAlgError:
        B = system.coupling
        need = B[0] ** 2 / mass + B[1] ** 2 / system.inertia
        worst = int(np.argmax(need / system.generalized_mass))
        raise RideInputError(
            "generalized_mass",
            f"the mass matrix of eq. (10) is not positive definite: mode {system.mode_numbers[worst]} has "
            f"M_jj = {system.generalized_mass[worst]:.6g} but its coupling to bounce and pitch alone needs more than "
            f"{need[worst]:.6g}; M_jj, φ and the lumped masses are inconsistent",
        ) from None
