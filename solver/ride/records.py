"""The compiled ride code's named arguments: tuples of floats and arrays, one record per role.

numba compiles a ``NamedTuple`` like a plain tuple (its length and element types are part of the
compiled variant, so loops over its entries unroll), and its fields are read by name at no cost.
The layouts inside the arrays (rows of ``ws``, ``obs``, ``peak`` …) are the kernel's
(``kernel.py``'s docstring); outside ``solver/ride`` results are read through ``EnsembleResult``.

Every per-slipper tuple has ``kernel.N_SLOTS`` entries (F1, F2, A1, A2; a model with fewer
slippers fills the rest with inert ones, k = c = 0), every per-mode tuple k entries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from solver.ride.buffers import private_zeros
from solver.ride.kernel import N_SLOTS, RAIL_ROWS, T_FRAC, WS_ROWS


class Slippers(NamedTuple):
    """Per slipper slot: where it sits, its spring, dashpot and gap, and the rail it reads."""

    lever: tuple  # ℓ_s = x_s − x_cg
    stiffness: tuple  # k_s
    damping: tuple  # c_s
    half_gap: tuple  # ε/2
    inv_stiffness: tuple  # 1/k_s (0 for an inert slot): the deflection from the spring force
    track: tuple  # the profile's track row (int)
    offset: tuple  # x_s − x_aft: it reads the rail at X̄ + offset


class Modes(NamedTuple):
    """Per retained mode, already divided by M_jj (D⁻¹), and the rigid-elastic coupling B."""

    omega_sq: tuple  # K_jj/M_jj = ω_j²
    damping: tuple  # C_jj/M_jj = 2ξ_jω_j
    gravity: tuple  # G_j/M_jj (G_j the generalized weight, 0 in the thesis)
    b0: tuple  # B0_j = M_1,j+2
    b1: tuple  # B1_j = M_2,j+2
    w0: tuple  # B0_j/M_jj
    w1: tuple  # B1_j/M_jj


class Sled(NamedTuple):
    """What eq. (33)'s right-hand side needs besides the state, the rails and the shared values."""

    slippers: Slippers
    modes: Modes
    sinv: tuple  # (S⁻¹)₀₀, ₀₁, ₁₀, ₁₁ of equations.RideSystem.schur
    no_sign_change: bool  # docs/design.md §5's damper option


class Timeline(NamedTuple):
    """What every lane shares as a function of time: the downtrack motion and the quasi-steady loads."""

    velocity: np.ndarray  # rows (t, v, X̄): v linear between rows, X̄ its integral
    loads: np.ndarray  # rows (t, T, D, L, x_L)
    load_consts: np.ndarray  # (W, h_T, h_D, h_cg, x_cg)
    inv_spacing: float  # 1/Δ of the profile


class NodeBound(NamedTuple):
    """The box c ± d that holds the node matrix's signed rows (``driver.node_bounds``), per DOF."""

    largest: tuple  # max_i |A_ij|
    centre: tuple  # c_j
    half_width: tuple  # d_j


class Observer(NamedTuple):
    """The observer's inputs, and its scratch (one per batch: batches run in threads)."""

    nodes: np.ndarray  # the node matrix transposed, (k+2) × N: mass points innermost
    node_bound: NodeBound
    bound: float  # divergence bound on a slipper deflection or a modal displacement
    inv_stiffness: tuple  # the slippers' 1/k_s
    nacc: np.ndarray  # N: one lane's mass-point accelerations


class Observations(NamedTuple):
    """What the observer writes, for VL lanes (rows: kernel.py's docstring)."""

    obs: np.ndarray  # (OBS_ROWS + k+2)·VL running maxima, counts and flags
    peak: np.ndarray  # (N_SLOTS, 6, VL): P_* columns
    peak_acc: np.ndarray  # (N_SLOTS, k+2, VL): η̈ at each slipper's peak
    node_max: np.ndarray  # (4, VL): N_* rows
    status: np.ndarray  # (VL,) int: 0 riding, 1 diverged
    div: np.ndarray  # (4, VL): time, DIV_* kind, where, value


class Samples(NamedTuple):
    """History buffers the recorder fills (``kernel.record``)."""

    t: np.ndarray  # (samples, 2): t, X̄
    y: np.ndarray  # (samples, 3(k+2), VL): η, η̇, η̈
    slippers: np.ndarray  # (samples, N_SLOTS, 5, VL): spring, damper, total, state, rail


class Stepper(NamedTuple):
    """The integrators' step arrays, 2n·VL each (lanes innermost)."""

    fh: np.ndarray  # (4, 2n·VL): f_n, f_{n−1}, … as a ring
    yp: np.ndarray  # the predicted state, and RK4's stage states
    fp: np.ndarray  # f at the predicted state
    k2: np.ndarray  # RK4's stages
    k3: np.ndarray
    k4: np.ndarray
    y_new: np.ndarray  # the state at the step's end, where y is not advanced in place (else empty)

    @classmethod
    def zeros(cls, n2: int, lanes: int, *, y_new: bool = False) -> Stepper:
        """Fresh arrays on cache lines of their own (``buffers``): written every step by one thread."""
        flat = n2 * lanes
        stages = (private_zeros(flat) for _ in range(5))
        return cls(private_zeros((4, flat)), *stages, private_zeros(flat if y_new else 0))


class Work(NamedTuple):
    """Per-batch work arrays of the evaluation (rows: kernel.py's docstring)."""

    rails: np.ndarray  # RAIL_ROWS·N_SLOTS·VL: each slipper's segment
    ws: np.ndarray  # WS_ROWS·N_SLOTS·VL: each slipper's spring, damper, total, state, rail
    states: np.ndarray  # N_SLOTS·VL: frozen contact states (the converged integrator)
    tf: np.ndarray  # T_FRAC + N_SLOTS shared values at one time (T_*)
    ti: np.ndarray  # N_SLOTS: each slipper's segment at that time
    seg: np.ndarray  # N_SLOTS: fixed segments (−1: look each one up)
    last: np.ndarray  # N_SLOTS: the segments ``rails`` holds (``kernel.fill_moved_rails``)

    @classmethod
    def zeros(cls, lanes: int) -> Work:
        """Fresh arrays on cache lines of their own (``buffers``): written every step by one thread."""
        seg = private_zeros(N_SLOTS, dtype=np.int64)
        seg[:] = -1
        return cls(
            rails=private_zeros(RAIL_ROWS * N_SLOTS * lanes),
            ws=private_zeros(WS_ROWS * N_SLOTS * lanes),
            states=private_zeros(N_SLOTS * lanes),
            tf=private_zeros(T_FRAC + N_SLOTS),
            ti=private_zeros(N_SLOTS, dtype=np.int64),
            seg=seg,
            last=private_zeros(N_SLOTS, dtype=np.int64),
        )
