"""The 3-D ride's driver: time, rails, the static start, lane batches and results.

``simulate`` rides every realization of a profile with the compiled integrator
(``integrator.ride_batch``) in batches of lanes run in threads (the compiled code releases the GIL),
and returns a ``SpatialEnsembleResult``; ``ride`` is one realization with histories. Vertical
contacts read their slipper's track of the profile (eq. 44); lateral contacts read the
``<rail>.alignment`` track of their rail, or a straight rail where the profile has none. Quasi-steady
aero loads (``aero``) enter as two load vectors scaled by two columns of the schedule
(``equations.AeroWrench``).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from solver.rail.profile import RailProfile
from solver.ride.buffers import private_zeros
from solver.ride.equations import PECE_STABILITY_LIMIT, QuasiSteadyLoads, Velocity
from solver.ride.errors import RideDivergenceError, RideInputError
from solver.ride.kernel import WS_ROWS
from solver.ride.problem import initial_state
from solver.ride.records import Samples
from solver.ride.spatial.converged import ride_converged
from solver.ride.spatial.equations import AERO_NOTE, AeroWrench, aero_wrench, external_load, static_state
from solver.ride.spatial.integrator import S_A, Work, ride_batch, ride_groups
from solver.ride.spatial.kernel import (
    CONTACT_COLUMNS,
    DIV_NONFINITE,
    LATERAL_PEAK,
    P_ABS,
    P_SIGNED,
    P_TIME,
    RESULTANT_PEAK,
    VERTICAL_PEAK,
)
from solver.ride.spatial.lanes_ir import WIDTH
from solver.ride.spatial.linearized import engaged_matrices
from solver.ride.spatial.system import LATERAL, SpatialSystem
from solver.units import unit_system

BATCH_LANES = 16  # lanes a compiled batch: 2 vector groups with AVX-512, 4 with AVX2 (the fastest measured)
PEAK_KINDS = ("vertical", "lateral", "resultant")


@dataclass(frozen=True)
class SpatialArrays:
    """What the compiled code reads about the sled (``kernel``'s layouts)."""

    contacts: np.ndarray  # (C, CONTACT_COLUMNS)
    slipper_of: np.ndarray  # (C,) slipper index
    lateral: np.ndarray  # (C,) 1 for a lateral contact
    mats: tuple  # (S⁻¹, M_bq, K_bb, Λ, D, friction rows (C or 0, n))


def spatial_arrays(system: SpatialSystem, tracks: list[int]) -> SpatialArrays:
    nb = system.n_boundary
    M, K = system.mass, system.stiffness
    m_bq = np.ascontiguousarray(M[:nb, nb:])
    s_inv = np.linalg.inv(M[:nb, :nb] - m_bq @ m_bq.T)
    names = [s.name for s in system.slippers]
    aft = min(c.station for c in system.contacts)
    rows = [
        (c.dof, c.roll_dof if c.roll_dof >= 0 else c.dof, c.lever, c.stiffness, c.damping, c.half_gap,
         1.0 / c.stiffness if c.stiffness > 0 else 0.0, track, c.station - aft)
        for c, track in zip(system.contacts, tracks, strict=True)
    ]  # fmt: skip
    contacts = np.ascontiguousarray(np.array(rows, dtype=float).reshape(-1, CONTACT_COLUMNS))
    mats = (
        np.ascontiguousarray(s_inv),
        m_bq,
        np.ascontiguousarray(K[:nb, :nb]),
        np.ascontiguousarray(np.diag(K)[nb:]),
        np.ascontiguousarray(np.diag(system.damping)[nb:]),
        np.ascontiguousarray(system.friction_matrix()),
    )
    slipper_of = np.array([names.index(c.slipper) for c in system.contacts], dtype=np.int64)
    lateral = np.array([c.direction == LATERAL for c in system.contacts], dtype=np.int64)
    return SpatialArrays(contacts, slipper_of, lateral, mats)


def contact_tracks(system: SpatialSystem, profile: RailProfile) -> tuple[np.ndarray, list[int], list[str]]:
    """(heights with a straight track appended where needed, each contact's track, notes)."""
    tracks, notes = _contact_tracks(system, profile)
    return _with_straight(profile.heights, tracks), tracks, notes


def _contact_tracks(system: SpatialSystem, profile: RailProfile) -> tuple[list[int], list[str]]:
    """Each contact's track in ``profile.heights``; a sideways contact on a rail without an alignment
    track gets the index one past the profile's tracks, a straight track appended only where a
    batch's rails are copied (``_with_straight``; copying the ensemble's heights costs tens of ms)."""
    straight, tracks, notes = len(profile.tracks), [], []
    for c in system.contacts:
        if c.direction == LATERAL:
            name = f"{_rail_name(system, c.slipper)}.alignment"
            if name not in profile.tracks and not notes:
                notes.append("the profile has no alignment tracks: the rails are straight sideways")
            tracks.append(profile.tracks.index(name) if name in profile.tracks else straight)
        else:
            name = c.slipper if c.slipper in profile.tracks else _rail_name(system, c.slipper)
            if name not in profile.tracks:
                raise RideInputError(
                    "profile",
                    f"slipper {c.slipper} rides the {name!r} rail but the profile has tracks {list(profile.tracks)}",
                )
            tracks.append(profile.tracks.index(name))
    return tracks, notes


def _with_straight(heights: np.ndarray, tracks: list[int]) -> np.ndarray:
    """``heights`` (R, tracks, stations), with a zero track appended where a contact's track is one past them."""
    if max(tracks, default=0) < heights.shape[1]:
        return np.ascontiguousarray(heights)
    return np.concatenate([heights, np.zeros_like(heights[:, :1])], axis=1)


def _rail_name(system: SpatialSystem, slipper: str) -> str:
    return next(s.rail for s in system.slippers if s.name == slipper)


def schedule(velocity: Velocity, t0: float, h: float, n_steps: int, aero: AeroWrench | None = None) -> np.ndarray:
    """(2·n_steps + 1, 3): X̄, v and a = dv/dt at every half step t0 + i·h/2; with ``aero``, (…, 5):
    then L and M_y, the amplitudes of its vectors G_z and G_θ."""
    t = t0 + 0.5 * h * np.arange(2 * n_steps + 1)
    times, values = np.asarray(velocity.times, float), np.asarray(velocity.values, float)
    v = np.interp(t, times, values)
    slopes = np.diff(values) / np.diff(times) if len(times) > 1 else np.zeros(0)
    seg = np.searchsorted(times, t, side="right") - 1
    inside = (seg >= 0) & (seg < len(times) - 1)
    a = np.where(inside, slopes[np.clip(seg, 0, max(len(slopes) - 1, 0))] if len(slopes) else 0.0, 0.0)
    columns = [velocity.position(t), v, a]
    if aero is not None:
        columns += list(aero.amplitudes(t))
    return np.ascontiguousarray(np.column_stack(columns))


def load_at(sched: np.ndarray, i: int, load_g: np.ndarray, load_a: np.ndarray, load_aero: np.ndarray) -> np.ndarray:
    """f(t) at half step i as ``integrator._at`` forms it, operation for operation (the static start's load)."""
    load = load_g - sched[i, S_A] * load_a
    for k in range(load_aero.shape[0]):
        load = load + sched[i, S_A + 1 + k] * load_aero[k]
    return load


@dataclass
class SpatialHistory:
    t: np.ndarray
    X: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray
    contacts: np.ndarray  # (samples, C, 5): spring, damper, total, state, rail


@dataclass
class SpatialEnsembleResult:
    """Per realization: each slipper's peak vertical, lateral and resultant force, when, and η̈ then."""

    system: SpatialSystem
    slipper_names: list[str]
    peak: np.ndarray  # (R, S, 3 kinds, 3): |F|, F, time
    peak_acc: np.ndarray  # (R, S, 3 kinds, n)
    impacts: np.ndarray  # (R, C)
    contact_fraction: np.ndarray  # (R, C)
    status: np.ndarray  # (R,)
    divergence: list[str | None]
    duration: float
    step: float
    n_steps: int
    notes: list[str] = field(default_factory=list)
    integration: object | None = None  # converged mode's ``converged.ConvergedReport`` (None: SLEDYNE mode)

    def peak_force(self, kind: str = "resultant") -> np.ndarray:
        """(R, S) largest |F| of each slipper: ``vertical``, ``lateral`` or ``resultant``."""
        return self.peak[:, :, PEAK_KINDS.index(kind), P_ABS]

    def peak_signed(self, kind: str = "resultant") -> np.ndarray:
        return self.peak[:, :, PEAK_KINDS.index(kind), P_SIGNED]

    def peak_time(self, kind: str = "resultant") -> np.ndarray:
        return self.peak[:, :, PEAK_KINDS.index(kind), P_TIME]

    def peak_accelerations(self, kind: str = "resultant") -> np.ndarray:
        """(R, S, n) η̈ at each slipper's peak."""
        return self.peak_acc[:, :, PEAK_KINDS.index(kind)]


def rigid_summary(system: SpatialSystem, eta: np.ndarray) -> np.ndarray:
    """(…, 5) y, z, roll, pitch, yaw of the cg: least squares of u_b on the rigid motions' u_b."""
    nb = system.n_boundary
    R = system.rigid_coordinates[:nb, 1:]
    return np.linalg.lstsq(R, np.moveaxis(eta[..., :nb], -1, 0).reshape(nb, -1), rcond=None)[0].T.reshape(
        *eta.shape[:-1], 5
    )


def simulate(
    system: SpatialSystem,
    profile: RailProfile,
    *,
    velocity: Velocity | float,
    duration: float,
    gravity: bool = True,
    aero: QuasiSteadyLoads | None = None,
    steps_per_station: float = 10.0,
    initial="static",
    history_every: int = 0,
    divergence_bound: float | None = None,
    threads: int | None = None,
    lanes: int | None = None,
    integrator=None,
) -> tuple[SpatialEnsembleResult, list[SpatialHistory] | None]:
    """Ride every realization of ``profile`` (model units throughout); ``aero``: the quasi-steady loads
    (thrust, drag, lift tables), their resultant applied to the rigid body (``equations.aero_wrench``);
    ``integrator``: the spec's options, ``ConvergedOptions`` for converged mode (``converged``, its
    steps_per_station then h₀'s), else SLEDYNE mode."""
    converged = getattr(integrator, "method", "sledyne") == "converged"
    if converged:
        steps_per_station = integrator.steps_per_station
    velocity = velocity if isinstance(velocity, Velocity) else Velocity.constant(float(velocity))
    if not duration > 0:
        raise RideInputError("duration", f"must be positive, got {duration}")
    if not np.all(np.asarray(velocity.values) > 0):
        raise RideInputError("velocity", "the downtrack speed must be positive throughout")
    if not steps_per_station > 0:
        raise RideInputError("integrator.steps_per_station", f"must be positive, got {steps_per_station}")
    units = unit_system(system.units)
    h = profile.spacing / (steps_per_station * velocity.maximum)
    n_steps = max(1, math.ceil(duration / h - 1e-9))
    _check_step(system, h)
    heights = profile.heights
    tracks, notes = _contact_tracks(system, profile)
    arrays = spatial_arrays(system, tracks)
    _check_covers(profile, velocity, arrays, n_steps * h, units.length)
    wrench = aero_wrench(system, aero) if aero is not None else None
    if wrench is not None:
        notes.append(AERO_NOTE)
    sched = schedule(velocity, 0.0, h, n_steps, wrench)
    g = units.gravity if gravity else 0.0
    load_g = np.ascontiguousarray(external_load(system, gravity=g))
    load_a = np.ascontiguousarray(system.downtrack_inertia)
    load_aero = np.ascontiguousarray(wrench.vectors if wrench is not None else np.zeros((0, system.n_dof)))
    y0 = _initial(system, heights, arrays, sched, load_at(sched, 0, load_g, load_a, load_aero), profile.spacing,
                  initial)  # fmt: skip
    bound = float(divergence_bound) if divergence_bound is not None else units.length_per_foot
    every = int(history_every)
    threads = threads or os.cpu_count() or 1
    loads = (load_g, load_a, load_aero)
    if converged:  # each realization refined on its own, one a thread (issue 14)
        parts, report = ride_converged(system, _with_straight(heights, tracks), profile.spacing, arrays, velocity,
                                       wrench, loads, y0, h, n_steps, every, bound, integrator, threads)  # fmt: skip
        ens, histories = _assemble(system, parts, heights.shape[0], duration, h, n_steps, every, notes, bound)
        ens.integration = report
        return ens, histories
    VL = int(lanes) if lanes else batch_lanes(heights.shape[0], threads)
    run = _batch_runner(system, heights, tracks, arrays, sched, loads, y0, h, n_steps, every, bound, profile, VL)
    starts = range(0, heights.shape[0], VL)
    workers = max(1, min(threads, len(starts)))
    if workers == 1:
        batches = [run(a) for a in starts]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            batches = list(pool.map(run, starts))
    parts = [part for batch in batches for part in batch]
    return _assemble(system, parts, heights.shape[0], duration, h, n_steps, every, notes, bound)


def batch_lanes(realizations: int, threads: int) -> int:
    """Lanes a compiled batch: 1 for a single ride, else BATCH_LANES, or a half or a quarter of it
    where that gives every thread a batch (a batch's spare lanes ride its first realization again:
    work thrown away). Each lane count is compiled once (cached on disk)."""
    if realizations == 1:
        return 1
    for lanes in (BATCH_LANES, BATCH_LANES // 2):
        if math.ceil(realizations / lanes) >= threads:
            return lanes
    return BATCH_LANES // 4


def _check_step(system: SpatialSystem, h: float) -> None:
    """PECE is stable for h·|λ| ≤ the limit: |λ| of the linearized ride with every contact engaged."""
    C, K = engaged_matrices(system)
    n = system.n_dof
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(system.mass, K), -np.linalg.solve(system.mass, C)]])
    top = float(np.abs(np.linalg.eigvals(A)).max())
    if h * top > PECE_STABILITY_LIMIT:
        raise RideInputError(
            "integrator.steps_per_station",
            f"the step h = {h:.4g} s is too long for the stiffest root |λ| = {top:.4g} 1/s of the sled on its "
            f"slippers (h·|λ| must stay ≤ {PECE_STABILITY_LIMIT}, h ≤ {PECE_STABILITY_LIMIT / top:.4g} s): "
            "raise steps_per_station or retain fewer modes",
        )


def _check_covers(profile, velocity, arrays, t_end, unit) -> None:
    ahead = float(arrays.contacts[:, 8].max())
    x1 = float(velocity.position(t_end)) + ahead
    if x1 > profile.length * (1 + 1e-12):
        raise RideInputError(
            "profile", f"the profile covers {profile.length:g} {unit} of track but the run needs {x1:g} {unit}"
        )


def _rails_at(heights, arrays, X, spacing) -> tuple[np.ndarray, np.ndarray]:
    """(R, C) rail value and slope under each contact at aft position X (eq. 44); ``heights`` as
    ``profile.heights`` or with the straight track appended."""
    pos = (X + arrays.contacts[:, 8]) / spacing
    i = np.clip(np.floor(pos + 1e-9).astype(int), 0, heights.shape[2] - 2)
    frac = pos - i
    tr = arrays.contacts[:, 7].astype(int)
    near = _with_straight(heights[:, :, i.min() : i.max() + 2], list(tr))  # the stations under the contacts
    y0, y1 = near[:, tr, i - i.min()], near[:, tr, i - i.min() + 1]
    return y0 + (y1 - y0) * frac, (y1 - y0) / spacing


def _initial(system, heights, arrays, sched, load, spacing, initial) -> np.ndarray:
    def static():
        rail, _ = _rails_at(heights, arrays, sched[0, 0], spacing)
        return static_state(system, rail, load)

    return initial_state(initial, heights.shape[0], system.n_dof, static)


def _batch_runner(system, heights, tracks, arrays, sched, loads, y0, h, n_steps, every, bound, profile, VL):
    """``run(a)``: the batch of VL lanes from realization a, as a list of (realizations, outputs)
    parts. Without histories a batch of several vector groups rides as that many one-group batches
    (``integrator.ride_groups``: the same bits, faster); spare lanes ride realization a again."""
    load_g, load_a, load_aero = loads
    n, C, S = system.n_dof, len(system.contacts), len(system.slippers)
    R = heights.shape[0]
    n_tracks = max(heights.shape[1], max(tracks) + 1)
    n_samples = n_steps // every + 1 if every > 0 else 0
    inv_spacing = 1.0 / profile.spacing
    common = (
        sched,
        load_g,
        load_a,
        arrays.contacts,
        arrays.slipper_of,
        arrays.lateral,
        arrays.mats,
        inv_spacing,
        bound,
    )

    def lanes(index, a):
        real = np.where(index < R, index, a)
        prof = np.zeros((n_tracks, heights.shape[2], len(index)))  # (tracks, stations, lanes)
        prof[: heights.shape[1]] = np.moveaxis(heights[real], 0, -1)  # a straight track after them stays 0
        y = private_zeros(2 * n * len(index))
        y[:] = y0[real].T.reshape(-1)
        L = len(index)
        out = dict(
            obs=private_zeros(3 * C * L), peak=private_zeros((S, 3, 3, L)), peak_acc=private_zeros((S, 3, n, L)),
            status=private_zeros(L, dtype=np.int64), div=private_zeros((4, L)), hist_t=np.zeros((n_samples, 2)),
            hist_y=np.zeros((n_samples, 3 * n, L)), hist_c=np.zeros((n_samples, C, WS_ROWS, L)), rows=0,
        )  # fmt: skip
        return np.where(index < R, index, -1), prof, y, out, Work.zeros(n, C, S, L)

    def run(a):
        index = np.arange(a, a + VL)
        if every == 0 and VL > WIDTH and VL % WIDTH == 0:
            groups = [lanes(index[g : g + WIDTH], a) for g in range(0, VL, WIDTH) if a + g < R]
            outs = [grp[3] for grp in groups]
            ride_groups(tuple(grp[2] for grp in groups), tuple(grp[1] for grp in groups), (0,) * WIDTH, 0.0, h,
                        n_steps, *common, tuple(grp[4] for grp in groups), *(tuple(o[k] for o in outs) for k in
                        ("obs", "peak", "peak_acc", "status", "div")), _samples(outs[0]), load_aero)  # fmt: skip
            return [(grp[0], grp[3]) for grp in groups]
        where, prof, y, out, work = lanes(index, a)
        taken = ride_batch(y, prof, (0,) * VL, 0.0, h, n_steps, every, *common, work, out["obs"], out["peak"],
                           out["peak_acc"], out["status"], out["div"], _samples(out), load_aero)  # fmt: skip
        out["rows"] = taken // every + 1 if every > 0 else 0
        return [(where, out)]

    return run


def _samples(out: dict) -> Samples:
    return Samples(out["hist_t"], out["hist_y"], out["hist_c"])


def _assemble(system, parts, R, duration, h, n_steps, every, notes, bound):
    n, C, S = system.n_dof, len(system.contacts), len(system.slippers)
    peak, peak_acc = np.zeros((R, S, 3, 3)), np.zeros((R, S, 3, n))
    impacts, contact = np.zeros((R, C), dtype=np.int64), np.zeros((R, C))
    status, div = np.zeros(R, dtype=np.int64), np.zeros((R, 4))
    histories = [None] * R if every > 0 else None
    for index, out in parts:
        obs = out["obs"].reshape(C, 3, -1)
        for b, r in enumerate(index):
            if r < 0:
                continue
            peak[r], peak_acc[r] = out["peak"][..., b], out["peak_acc"][..., b]
            impacts[r], contact[r] = obs[:, 1, b].astype(np.int64), obs[:, 2, b] / (n_steps * h)
            status[r], div[r] = out["status"][b], out["div"][:, b]
            if histories is not None:
                rows = out["rows"]
                hy = out["hist_y"][:rows, :, b]
                histories[r] = SpatialHistory(out["hist_t"][:rows, 0].copy(), out["hist_t"][:rows, 1].copy(),
                                              hy[:, :n].copy(), hy[:, n : 2 * n].copy(), hy[:, 2 * n :].copy(),
                                              out["hist_c"][:rows, :, :, b].copy())  # fmt: skip
    messages = [_divergence_message(system, div[r], bound) if status[r] else None for r in range(R)]
    names = [s.name for s in system.slippers]
    ens = SpatialEnsembleResult(system, names, peak, peak_acc, impacts, contact, status, messages, duration, h,
                                n_steps, list(system.notes) + notes)  # fmt: skip
    return ens, histories


def _divergence_message(system, row, bound) -> str:
    t, kind, where, value = float(row[0]), int(row[1]), int(row[2]), float(row[3])
    u = unit_system(system.units).length
    if kind == DIV_NONFINITE:
        return f"diverged at t = {t:.6g} s in the accelerations (not finite: NaN or overflow)"
    c = system.contacts[where]
    return (
        f"diverged at t = {t:.6g} s in slipper {c.slipper} {c.direction} "
        f"(deflection {value:.4g} {u} exceeds the {bound:g} {u} bound)"
    )


def ride(system: SpatialSystem, profile: RailProfile, *, realization: int = 0, history_every: int = 10, **kwargs):
    """One realization with histories; raises ``RideDivergenceError`` where an ensemble only marks it."""
    one = RailProfile(profile.kind, profile.spacing, profile.heights[realization : realization + 1], profile.tracks,
                      profile.seeds[realization : realization + 1], profile.notes)  # fmt: skip
    ens, hist = simulate(system, one, history_every=history_every, **kwargs)
    if ens.status[0]:
        message = ens.divergence[0]
        raise RideDivergenceError(message, time=float(message.split("t = ")[1].split(" s")[0]), where=message)
    return ens, hist[0] if hist else None


__all__ = ["LATERAL_PEAK", "PEAK_KINDS", "RESULTANT_PEAK", "VERTICAL_PEAK", "ride", "rigid_summary", "simulate"]
