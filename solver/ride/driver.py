"""The ride driver: owns time, profiles, initial states, peaks and decimation (scipy ``_ivp`` style).

``simulate`` validates the run against the profile and the stability bound, prepares the kernel's
inputs (a ``problem.RideProblem``), splits the realizations into lane batches, hands each batch to
the integrator its options name (``INTEGRATORS``; in threads, as the compiled code releases the
GIL), which collects the observations into an ``EnsembleResult`` (``problem.assemble``). ``ride``
is one realization with histories; it raises ``RideDivergenceError`` where an ensemble only marks
the realization.

Time (thesis §III-IV): X̄(t) is the aft-most slipper's track position, X̄(t0) = start position;
every slipper reads the profile at X̄ + (x_s − x_aft). SLEDYNE's step is h = Δ / (10 v) — ten
steps per profile station — with v the (largest) speed; the run takes ⌈t_f / h⌉ steps.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from solver.rail.profile import RailProfile
from solver.ride.buffers import private_zeros
from solver.ride.equations import RideSystem, Velocity
from solver.ride.errors import RideDivergenceError, RideInputError
from solver.ride.integrators import converged, sledyne
from solver.ride.integrators.converged import ConvergedOptions
from solver.ride.integrators.sledyne import SledyneOptions
from solver.ride.kernel import N_SLOTS, profile_lanes
from solver.ride.problem import KernelInputs, LaneBatch, RideProblem, initial_state
from solver.ride.records import Modes, NodeBound, Sled, Slippers, Timeline
from solver.ride.results import EnsembleResult, RideHistory, RideResult

BATCH_LANES = 16  # lanes of a compiled ensemble batch (one variant is compiled per lane count)

# method -> integrate(problem, options, run_lanes, seeds): each integrator module's entry
INTEGRATORS = {"sledyne": sledyne.integrate, "converged": converged.integrate}
IntegratorChoice = SledyneOptions | ConvergedOptions


def node_bounds(nodes_t: np.ndarray) -> NodeBound:
    """The observer's bounds on max_i |A_i·x| over the mass points (``kernel.observe_lanes``), from
    the node matrix transposed ((k+2) × N): (max_i|A_ij|, c, d) as three (k+2)-tuples.

    |A_i·x| = |−A_i·x|, so each row is first signed to make its largest entry positive; c is the
    centre of the box that holds the signed rows and d its half-widths, so |A_i·x| ≤ |c·x| + d·|x|
    for every i. Rows of a sled's mass points are alike (most of a node's acceleration is z̈ + x_i θ̈
    and the first modes), so the box is far tighter than Σ_j max_i|A_ij|·|x_j|. d is rounded up by
    an ulp so the inequality holds for the stored c and d, not only for exact ones.
    """
    A = nodes_t.T
    sign = np.where(A[np.arange(A.shape[0]), np.abs(A).argmax(axis=1)] < 0.0, -1.0, 1.0)
    signed = A * sign[:, None]
    centre = 0.5 * (signed.min(axis=0) + signed.max(axis=0))
    half_width = np.nextafter(np.abs(signed - centre).max(axis=0), np.inf)
    return NodeBound(*(tuple(float(x) for x in v) for v in (np.abs(nodes_t).max(axis=1), centre, half_width)))


def kernel_inputs(system: RideSystem, profile: RailProfile, velocity: Velocity) -> KernelInputs:
    sinv, coupling, dinv = system.schur()
    S = len(system.slippers)
    if S > N_SLOTS:
        raise RideInputError("slippers", f"at most {N_SLOTS} slippers (F1, F2, A1, A2), got {S}")

    def slot(values, fill):
        return tuple(values) + (fill,) * (N_SLOTS - S)

    sl = system.slippers
    slippers = Slippers(
        lever=slot((float(s.lever) for s in sl), 0.0),
        stiffness=slot((float(s.stiffness) for s in sl), 0.0),
        damping=slot((float(s.damping) for s in sl), 0.0),
        half_gap=slot((float(s.half_gap) for s in sl), 0.0),
        inv_stiffness=slot((1.0 / s.stiffness for s in sl), 0.0),
        track=slot((int(profile.track_of(s.name)) for s in sl), 0),
        offset=slot((float(s.offset) for s in sl), 0.0),
    )
    b0, b1 = coupling[0], coupling[1]

    def floats(arr):
        return tuple(float(x) for x in arr)

    modes = Modes(
        omega_sq=floats(system.modal_stiffness * dinv),
        damping=floats(system.modal_damping_coefficient * dinv),
        gravity=floats(system.modal_gravity_force * dinv),
        b0=floats(b0),
        b1=floats(b1),
        w0=floats(dinv * b0),
        w1=floats(dinv * b1),
    )
    ld = system.loads
    nodes_t = np.ascontiguousarray(system.node_matrix.T)  # (k+2) × N: mass points innermost
    return KernelInputs(
        sled=Sled(slippers, modes, floats(sinv.ravel()), bool(system.no_sign_change)),
        timeline=Timeline(
            velocity=velocity.table(),
            loads=ld.table(),
            load_consts=np.array([system.weight, ld.thrust_height, ld.drag_height, ld.cg_height, system.x_cg]),
            inv_spacing=1.0 / profile.spacing,
        ),
        nodes=nodes_t,
        node_bound=node_bounds(nodes_t),
    )


def vertical_modes(system: RideSystem) -> np.ndarray:
    """Indices (into η) of the DOFs the kernel integrates: z, θ and the modes with vertical
    participation. A mode whose φ_ij are all zero (to 10⁻¹² of the largest), with no
    generalized weight, is not coupled to anything in eq. (33): started at rest it stays at
    q ≡ 0 (docs/design.md §4: "respond with q̈ = 0"), so the kernel skips it and the results carry its
    zeros. Skipping changes no bit of the other DOFs (it removes additions of exact zeros)."""
    scale = float(np.abs(system.phi).max()) if system.phi.size else 0.0
    keep = [0, 1]
    for j in range(system.n_modes):
        nil = np.abs(system.phi[:, j]).max() <= 1e-12 * scale and system.modal_gravity_force[j] == 0.0
        if not nil:
            keep.append(2 + j)
    return np.array(keep, dtype=np.int64)


def reduced_system(system: RideSystem, keep: np.ndarray) -> tuple[RideSystem, np.ndarray]:
    """The system the kernel integrates, and for each of its DOFs the index into η (−1: none).

    A sled without vertical modes gets one inert mode (no φ, no coupling, at rest: q ≡ 0), as the
    compiled kernel is written for k ≥ 1.
    """
    modes = keep[2:] - 2
    N = len(system.stations)
    phi = np.ascontiguousarray(system.phi[:, modes]).reshape(N, len(modes))
    omega, xi, gm = system.omega[modes], system.modal_damping[modes], system.generalized_mass[modes]
    numbers = tuple(system.mode_numbers[j] for j in modes)
    index = np.asarray(keep, dtype=np.int64)
    if len(modes) == 0:
        phi, omega, xi, gm, numbers = np.zeros((N, 1)), np.ones(1), np.zeros(1), np.ones(1), (0,)
        index = np.append(index, -1)
    reduced = replace(
        system,
        phi=phi,
        omega=omega,
        modal_damping=xi,
        generalized_mass=gm,
        mode_numbers=numbers,
        gravity_on_modes=system.gravity_on_modes and len(modes) > 0,
    )
    return reduced, index


def step_for(profile: RailProfile, velocity: Velocity, steps_per_station: float) -> float:
    """h = Δ / (steps_per_station · v_max): SLEDYNE's ten steps per profile station."""
    if not steps_per_station > 0:
        raise RideInputError("integrator.steps_per_station", f"must be positive, got {steps_per_station}")
    return profile.spacing / (steps_per_station * velocity.maximum)


def n_steps_for(duration: float, h: float) -> int:
    """⌈t_f / h⌉ (a step that would end within 10⁻⁹ h of t_f ends the run)."""
    return max(1, math.ceil(duration / h - 1e-9))


def check_profile_covers(system: RideSystem, profile: RailProfile, velocity: Velocity, t0: float, t_end: float):
    x0 = float(velocity.position(t0))
    ahead = max(s.offset for s in system.slippers)
    x1 = float(velocity.position(t_end)) + ahead
    u = system.units.length
    if x0 < 0:
        raise RideInputError(
            "start_position", f"the aft slipper starts at X̄ = {x0:g} {u}, before the profile's first station"
        )
    if x1 > profile.length * (1 + 1e-12):
        raise RideInputError(
            "profile",
            f"the profile covers {profile.length:g} {u} of track but the run needs {x1:g} {u} "
            f"(X̄ reaches {float(velocity.position(t_end)):g} {u} at t = {t_end:g} s and the forward slippers "
            f"ride {ahead:g} {u} ahead)",
        )


def rail_under_slippers(system: RideSystem, profile: RailProfile, velocity: Velocity, t: float) -> np.ndarray:
    """(R, S) rail heights Y_s at time t (eq. 44)."""
    X = float(velocity.position(t))
    out = np.empty((profile.n_realizations, len(system.slippers)))
    for s, sl in enumerate(system.slippers):
        tr = profile.track_of(sl.name)
        out[:, s] = profile.heights_at(X + sl.offset, track=tr)
    return out


def initial_states(system: RideSystem, profile: RailProfile, velocity: Velocity, t0: float, initial) -> np.ndarray:
    """(R, 2n): ``"static"`` (at rest on the slippers), ``"rest"`` (η = 0) or explicit values."""
    return initial_state(initial, profile.n_realizations, system.n_dof,
                         lambda: system.static_equilibria(rail_under_slippers(system, profile, velocity, t0), t0))  # fmt: skip


def simulate(
    system: RideSystem,
    profile: RailProfile,
    *,
    velocity: Velocity | float,
    duration: float,
    integrator: IntegratorChoice | None = None,
    realizations=None,
    initial="static",
    t0: float = 0.0,
    history_every: int = 0,
    divergence_bound: float | None = None,
    threads: int | None = None,
    lanes: int | None = None,
    seeds: list[dict] | None = None,
) -> tuple[EnsembleResult, list[RideHistory] | None]:
    """Ride every realization of ``profile`` (or the chosen ``realizations``) with ``integrator``'s
    method and options (default: SLEDYNE's, ten steps a station)."""
    options = integrator if integrator is not None else SledyneOptions()
    if options.method not in INTEGRATORS:
        raise RideInputError(
            "integrator.method", f"unknown integrator {options.method!r}; known: {sorted(INTEGRATORS)}"
        )
    if not duration > 0:
        raise RideInputError("duration", f"must be positive, got {duration}")
    if not isinstance(velocity, Velocity):
        velocity = Velocity.constant(float(velocity))
    if not np.all(np.asarray(velocity.values) > 0):
        raise RideInputError("velocity", "the downtrack speed must be positive throughout")
    if realizations is not None:
        idx = np.atleast_1d(np.asarray(realizations, dtype=int))
        if idx.min() < 0 or idx.max() >= profile.n_realizations:
            raise RideInputError("realizations", f"the profile has {profile.n_realizations} realizations")
        if seeds is None and profile.seeds:
            seeds = [profile.seeds[i].as_dict() for i in idx]
        elif seeds is not None:
            seeds = [seeds[i] for i in idx]
        profile = RailProfile(profile.kind, profile.spacing, profile.heights[idx], profile.tracks, (), profile.notes)
    elif seeds is None and profile.seeds:
        seeds = [s.as_dict() for s in profile.seeds]
    for s in system.slippers:
        try:
            profile.track_of(s.name)
        except (KeyError, ValueError):
            raise RideInputError(
                "profile", f"the profile has no track for slipper {s.name} (tracks {profile.tracks})"
            ) from None
    h = step_for(profile, velocity, options.steps_per_station)
    n_steps = n_steps_for(duration, h)
    system.check_step(h, n_steps)
    check_profile_covers(system, profile, velocity, t0, t0 + n_steps * h)
    bound = float(divergence_bound) if divergence_bound is not None else system.units.length_per_foot
    if not bound > 0:
        raise RideInputError("divergence_bound", f"must be positive, got {bound}")
    keep = vertical_modes(system)
    y_full = initial_states(system, profile, velocity, t0, initial)
    n = system.n_dof
    skipped = np.setdiff1d(np.arange(n), keep)
    if skipped.size and np.any(y_full[:, np.concatenate([skipped, n + skipped])] != 0.0):
        keep = np.arange(n)  # started away from rest: integrate them after all
    kernel_system, keep = reduced_system(system, keep)
    problem = RideProblem(
        system=system,
        kernel_system=kernel_system,
        keep=keep,
        inputs=kernel_inputs(kernel_system, profile, velocity),
        profile=profile,
        velocity=velocity,
        t0=t0,
        duration=duration,
        h=h,
        n_steps=n_steps,
        y0=_reduce_state(y_full, keep, n),
        bound=bound,
        history_every=int(history_every),
    )
    VL = int(lanes) if lanes else (1 if profile.n_realizations == 1 else BATCH_LANES)
    integrate = INTEGRATORS[options.method]
    return integrate(problem, options, run_lanes=lambda fn: run_batches(problem, fn, VL, threads), seeds=seeds)


def _reduce_state(y_full: np.ndarray, keep: np.ndarray, n: int) -> np.ndarray:
    m = len(keep)
    y = np.zeros((y_full.shape[0], 2 * m))
    real = keep >= 0
    y[:, :m][:, real] = y_full[:, keep[real]]
    y[:, m:][:, real] = y_full[:, n + keep[real]]
    return y


def batch(problem: RideProblem, VL: int, a: int, heights: np.ndarray, profile: np.ndarray | None = None) -> LaneBatch:
    """The VL lanes from realization a on; a last batch is padded with copies of its first lane.
    ``heights``: the problem's rail heights, C-contiguous; ``profile``: a (tracks, stations, VL)
    array to cut this batch's rails into (else a new one)."""
    R, n = problem.profile.n_realizations, problem.kernel_system.n_dof
    index = np.arange(a, a + VL)
    real = np.minimum(index, R - 1)
    real = np.where(index < R, real, a)
    shape = (heights.shape[1], heights.shape[2], VL)
    prof = profile if profile is not None and profile.shape == shape else np.empty(shape)
    profile_lanes(heights, real, prof)
    y = private_zeros(VL * problem.y0.shape[1])  # the state, written every step by the batch's thread
    y[:] = problem.y0[real].T.reshape(-1)
    return LaneBatch(np.where(index < R, index, -1), prof, y, n)


def run_batches(problem: RideProblem, integrate_batch, VL: int, threads: int | None):
    """Call ``integrate_batch(batch) -> LaneOutputs`` for every batch, in threads, and return
    [(batch, outputs)] in realization order; the batches' ``profile`` is dropped (None) then.

    Each thread cuts its own batches out of the profile (compiled, without the GIL), into one
    array it reuses (a fresh one per batch costs its page faults: docs/ride.md)."""
    starts = range(0, problem.profile.n_realizations, VL)
    workers = max(1, min(threads or os.cpu_count() or 1, len(starts)))
    local = threading.local()
    heights = np.ascontiguousarray(problem.profile.heights)  # once: a copy if it is not already

    def one(a):
        b = batch(problem, VL, a, heights, getattr(local, "profile", None))
        local.profile = b.profile
        out = integrate_batch(b)
        b.profile = None  # the array goes on to the thread's next batch
        return b, out

    if workers == 1:
        return [one(a) for a in starts]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, starts))


def ride(
    system: RideSystem, profile: RailProfile, *, realization: int = 0, history_every: int = 10, **kwargs
) -> RideResult:
    """One realization with histories every ``history_every`` steps; raises on divergence."""
    ens, hist = simulate(system, profile, realizations=[realization], history_every=history_every, **kwargs)
    if ens.status[0]:
        message = ens.divergence[0]
        raise RideDivergenceError(message, time=float(ens.divergence_time[0]), where=message.split(" in ", 1)[1])
    return RideResult.from_ensemble(ens, 0, hist[0] if hist else None)
