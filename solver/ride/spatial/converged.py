"""The converged integrator of the 3-D ride (docs/ride-3d.md, *Converged mode*; the planar scheme of
``solver.ride.integrators.converged``, docs/design.md §7).

M η̈ = f(t) + Σ_c B_cᵀF_c − Cη̇ − Kη is not smooth where

- a contact point crosses a profile station: the rail under it is straight between stations
  (eq. 44), so its slope jumps at times known from X̄(t); and where the velocity or aero tables
  have a breakpoint (a(t) jumps, L and M_y bend);
- a contact c changes state: r_c = B_c·η − Y_c reaches ±ε_c/2, at times that must be found. Every
  ``Contact`` counts — vertical, lateral, either edge of a pad.

Between consecutive known times (a *piece*) each contact's rail segment is fixed and every contact
state is frozen; AB4/AM4 PECE runs there on an equally spaced grid with its history started by RK4,
so no multistep polynomial straddles a corner. After each step the state each contact's r implies
is compared with its frozen one; on a change the crossing time t* of the earliest is located on the
cubic Hermite interpolant of u_c = B_c·η over the step (the rail is exact: X̄(t) on a straight
segment), the step is redone to t* with one RK4 step, the state switched and the history restarted.
A graze shorter than a step is not seen; refinement catches it. A zero-gap contact never changes
law (δ̄ = r either way) and is not located.

The right-hand side is ``kernel.evaluate``'s — the Schur complement of the identity modal block,
ü_b = S⁻¹(f_b − K_bb u_b + Σ_c B_cᵀF_c − M_bq g), g = f_q − Λq − Dq̇, q̈ = g − M_qb ü_b, with the
reduced system's matrices as ``ride.spatial_arrays`` gives them (friction −μ_c|F_c| X_s by its
rows, in the kernel's order) — with the contact states given instead of decided from r.

Refinement: every realization is ridden with h = h₀, h₀/2, h₀/4 … (h₀ = SLEDYNE's
Δ/(steps_per_station·v_max)) until, from one level to the next, each slipper's peak vertical,
lateral and resultant force changes by less than ``tolerance`` of that slipper's resultant peak
(``relative_change``: the resultant's own relative change, the other kinds measured on the same
scale, so a slipper with no side load does not divide by zero). Each realization refines on its
own, so it gives the same numbers alone and in any ensemble. Peaks are read at the steps' ends and
on both sides of every located change (the damper force jumps there), and between them at a
maximum located on the cubic Hermite interpolant of each slipper's force (exact values and rates at
both ends; the states are frozen between), so a peak is not cut by the sampling.

This module is the driver's side (pieces, levels, the report); the compiled ride of one
realization at one level is ``converged_lane``.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from solver.ride.integrators.converged import ConvergedOptions
from solver.ride.kernel import WS_ROWS
from solver.ride.records import Samples
from solver.ride.spatial.converged_lane import Model, Outputs, Scratch, ride_lane
from solver.ride.spatial.kernel import C_OFFSET, P_ABS

KINDS = ("vertical", "lateral", "resultant")  # ``ride.PEAK_KINDS``, the peak array's order


def smooth_pieces(velocity, offsets: np.ndarray, spacing: float, n_stations: int, t_end: float, corners=()):
    """(times, segments, accelerations): the known corners from 0 to t_end — where a contact point
    (at ``offsets`` ahead of X̄) crosses a profile station, and ``corners`` (table breakpoints) —,
    each contact's profile segment in every piece between them and a(t) there."""
    tab = velocity.table()
    times = [np.array([0.0, t_end]), tab[:, 0], np.asarray(corners, float)]
    for o in np.unique(offsets):
        x0, x1 = float(velocity.position(0.0)) + o, float(velocity.position(t_end)) + o
        stations = np.arange(math.floor(x0 / spacing) + 1, math.ceil(x1 / spacing)) * spacing
        if stations.size:
            times.append(_time_at(velocity, tab, stations - o, t_end))
    t = np.unique(np.concatenate(times))
    t = t[(t >= 0.0) & (t <= t_end)]
    t = t[np.concatenate([[True], np.diff(t) > 1e-12 * max(1.0, t_end)])]
    t[-1] = t_end
    mid = 0.5 * (t[1:] + t[:-1])
    X = velocity.position(mid)
    seg = np.floor((X[:, None] + offsets[None, :]) / spacing)
    seg = np.clip(seg, 0, n_stations - 2).astype(np.int64)
    return np.ascontiguousarray(t), np.ascontiguousarray(seg), np.ascontiguousarray(_acceleration(tab, mid))


def _time_at(velocity, tab, x: np.ndarray, t_end: float) -> np.ndarray:
    """t where X̄(t) = x: exact at constant speed, else interpolated and polished by Newton."""
    if len(tab) == 1:
        return tab[0, 0] + (x - tab[0, 2]) / tab[0, 1]
    grid = np.linspace(0.0, t_end, max(1000, 20 * len(tab)))
    t = np.interp(x, velocity.position(grid), grid)
    for _ in range(30):
        t = t - (velocity.position(t) - x) / np.interp(t, tab[:, 0], tab[:, 1])
    return t


def _acceleration(tab: np.ndarray, t: np.ndarray) -> np.ndarray:
    """a = dv/dt of the speed table at t (0 outside it), as ``ride.schedule`` takes it."""
    if len(tab) == 1:
        return np.zeros_like(t)
    seg = np.searchsorted(tab[:, 0], t, side="right") - 1
    inside = (seg >= 0) & (seg < len(tab) - 1)
    slopes = np.diff(tab[:, 1]) / np.diff(tab[:, 0])
    return np.where(inside, slopes[np.clip(seg, 0, len(slopes) - 1)], 0.0)


def model_arrays(arrays, loads, velocity, wrench, inv_spacing: float, bound: float) -> Model:
    """The compiled ride's ``Model`` from ``ride.SpatialArrays``, the load vectors and the time tables."""
    mats = arrays.mats  # (S⁻¹, M_bq, K_bb, Λ, D, friction rows)
    if wrench is not None:
        q = wrench.loads
        table = q.table()
        consts = np.array([0.0, q.thrust_height, q.drag_height, q.cg_height, wrench.x_cg])
    else:
        table, consts = np.zeros((1, 5)), np.zeros(5)
    c = np.ascontiguousarray
    return Model(c(arrays.contacts), c(arrays.slipper_of), c(arrays.lateral), *(c(a) for a in mats),
                 *(c(a) for a in loads), c(velocity.table()), c(table), c(consts), float(inv_spacing),
                 float(bound))  # fmt: skip


@dataclass
class ConvergedReport:
    """The converged 3-D ride's account: per realization, every level's step, steps, located changes,
    peaks by kind and change (``relative_change``: the largest over slippers and kinds, each scaled
    by the slipper's resultant peak; ``relative_change_by_kind``), and the last change as its
    error estimate."""

    tolerance: float
    steps_per_station: float
    integrated_time: float
    realizations: list[dict] = field(default_factory=list)
    method: str = "converged"

    @property
    def error_estimate(self) -> float | None:
        """The largest estimate of the realizations that did not diverge (None where one of them was
        ridden at one level only, or all diverged)."""
        est = [r["error_estimate"] for r in self.realizations if not r["diverged"]]
        return None if not est or any(e is None for e in est) else max(est)

    @property
    def converged(self) -> bool:
        """Every realization that did not diverge converged (and one did not)."""
        ok = [r["converged"] for r in self.realizations if not r["diverged"]]
        return bool(ok) and all(ok)

    @property
    def levels(self) -> list[dict]:
        """A single ride's levels (the first realization's)."""
        return self.realizations[0]["levels"] if self.realizations else []

    def as_dict(self) -> dict:
        """JSON-able: a single ride's levels, an ensemble's per-realization summary."""
        out = {"method": self.method, "tolerance": self.tolerance, "steps_per_station": self.steps_per_station,
               "integrated_time": self.integrated_time, "error_estimate": self.error_estimate,
               "converged": self.converged, "error_measure": "max over slippers and kinds of |Δ peak| / resultant peak",
               "step": min(r["step"] for r in self.realizations), "n_steps": max(r["n_steps"] for r in self.realizations),
               "events": sum(r["events"] for r in self.realizations)}  # fmt: skip
        if len(self.realizations) == 1:
            return out | {"levels": self.levels}
        return out | {"realizations": [{k: v for k, v in r.items() if k != "levels"} for r in self.realizations]}


def _one_level(md, prof, pieces, y0, h_max, sample_dt, capacity, shape):
    """One realization at one level: (Outputs, history arrays, counts); the history's rows doubled
    until they hold it (the ride is the same, so its numbers are too)."""
    n, C, S = shape
    while True:
        y = y0.copy()
        out = Outputs.zeros(n, C, S)
        samples = Samples(np.zeros((capacity, 2)), np.zeros((capacity, 3 * n, 1)), np.zeros((capacity, C, WS_ROWS, 1)))
        counts = np.zeros(4, dtype=np.int64)
        ride_lane(y, prof, *pieces, h_max, sample_dt, md, Scratch.zeros(n, C, S), out, samples, counts)
        if not counts[3]:
            return out, samples, counts
        capacity *= 2


def _changes(peaks: np.ndarray, previous: np.ndarray) -> dict:
    """|Δ peak| of each kind over the slipper's resultant peak, the largest per kind (peaks (S, 3))."""
    scale = np.maximum(peaks[:, 2], 1e-300)
    return {
        kind: float(np.max(np.abs(peaks[:, k] - previous[:, k]) / scale, initial=0.0)) for k, kind in enumerate(KINDS)
    }


def _realization(md, prof, pieces, y0, h0, every, options, shape):
    """Refine one realization until its peaks stop moving: (Outputs, samples, rows, its report)."""
    span, n_pieces = pieces[0][-1] - pieces[0][0], len(pieces[0])
    sample_dt = 0.0 if every == 1 else every * h0
    levels, previous, events = [], None, 0
    for level in range(options.max_refinements + 1):
        h_max = h0 / 2**level
        # rows: a step's end each, two a located change (as many as the last level's, and a margin)
        capacity = int(1.1 * (span / h_max + n_pieces) + 3 * events + 256) if every == 1 else 0
        capacity = int(span / sample_dt) + 16 if every > 1 else capacity
        out, samples, counts = _one_level(md, prof, pieces, y0, h_max, sample_dt, capacity, shape)
        peaks, events = out.peak[:, :, P_ABS, 0].copy(), int(counts[1])
        by_kind = _changes(peaks, previous) if previous is not None else None
        change = max(by_kind.values()) if by_kind else None
        levels.append({"step": h_max, "steps": int(counts[0]), "events": int(counts[1]),
                       "peak_forces": {kind: peaks[:, k].tolist() for k, kind in enumerate(KINDS)},
                       "relative_change": change, "relative_change_by_kind": by_kind})  # fmt: skip
        if out.status[0] or (change is not None and change < options.tolerance and level >= options.min_refinements):
            break
        previous = peaks
    last = levels[-1]
    done = {"error_estimate": last["relative_change"], "step": last["step"], "n_steps": last["steps"],
            "events": last["events"], "levels": levels, "diverged": bool(out.status[0]),
            "converged": bool(not out.status[0] and last["relative_change"] is not None
                              and last["relative_change"] < options.tolerance)}  # fmt: skip
    return out, samples, int(counts[2]), done


def ride_converged(system, heights, spacing, arrays, velocity, wrench, loads, y0, h, n_steps, every, bound, options,
                   threads):  # fmt: skip
    """Every realization of ``heights`` (R, tracks, stations Δ = ``spacing`` apart) refined on its own
    (``options``: ``ConvergedOptions``), in threads; h is h₀ and n_steps·h the time ridden, as SLEDYNE
    mode's; ``loads`` = (load_g, load_a, load_aero). Returns (``ride._assemble``'s parts, one
    realization each; ``ConvergedReport``)."""
    if not isinstance(options, ConvergedOptions):
        options = ConvergedOptions.model_validate(options)
    t_end = n_steps * h
    corners = wrench.loads.times if wrench is not None else ()
    pieces = smooth_pieces(velocity, arrays.contacts[:, C_OFFSET], spacing, heights.shape[2], t_end, corners)
    md = model_arrays(arrays, loads, velocity, wrench, 1.0 / spacing, bound)
    shape = (system.n_dof, len(system.contacts), len(system.slippers))

    def one(r):
        prof = np.ascontiguousarray(heights[r])
        return _realization(md, prof, pieces, np.array(y0[r], dtype=float), h, every, options, shape)

    R = heights.shape[0]
    workers = max(1, min(threads or 1, R))
    if workers == 1:
        done = [one(r) for r in range(R)]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(one, range(R)))
    parts = [(np.array([r]), _part(out, samples, rows)) for r, (out, samples, rows, _) in enumerate(done)]
    report = ConvergedReport(options.tolerance, options.steps_per_station, t_end, [d[3] for d in done])
    return parts, report


def _part(out: Outputs, samples: Samples, rows: int) -> dict:
    """``ride._batch_runner``'s dictionary of one lane's arrays."""
    return {"obs": out.obs, "peak": out.peak, "peak_acc": out.peak_acc, "status": out.status, "div": out.div,
            "hist_t": samples.t, "hist_y": samples.y, "hist_c": samples.slippers, "rows": rows}  # fmt: skip
