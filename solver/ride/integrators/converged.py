"""The converged integrator (beyond the thesis, docs/design.md §7): the ride's non-smooth right-hand side
is integrated piece by smooth piece, and the step is refined until the peaks stop moving.

Where eq. (33)'s right-hand side is not smooth:

- the rail is straight between profile stations (eq. 44): its slope jumps where a slipper crosses
  a station, at times known in advance from X̄(t) (and at the speed/load table breakpoints);
- a slipper changes contact state (enters or leaves its gap, eqs. 16-19) at times that must be
  found: r_s(t) = ±ε/2.

Within a piece between consecutive known times the profile segment under each slipper is fixed and
the contact states are frozen; the AB4/AM4 PECE scheme runs there with its history started by RK4
(as SLEDYNE starts), so no multistep polynomial straddles a corner. After every step the contact
states the new state implies are compared with the frozen ones; on a change, the crossing time
t* is located on the cubic Hermite interpolant of u_s = z + ℓ_sθ (the rail is exact: a straight
line in the piece), the step is redone to t* with one RK4 step, the state switched and the
history restarted there. A corner that the step enters and leaves again (a graze shorter than a
step) is not seen; refinement catches it.

Refinement: the whole ride is repeated with h = h₀, h₀/2, h₀/4 … (h₀ = SLEDYNE's Δ/(10v)) until
every slipper's peak force changes by less than ``tolerance`` (0.5 %) from the previous level;
the report carries the last change as the run's error estimate and every level's peaks.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from solver.ride.contact import contact_state
from solver.ride.event_location import hermite, illinois_step
from solver.ride.kernel import (
    N_SLOTS,
    T_X,
    W_RAIL,
    W_STATE,
    WS_ROWS,
    evaluate,
    evaluate_frozen,
    fill_rails,
    observe_lanes,
    observe_slow,
    record,
    shared_values,
    time_info,
    track_state,
)
from solver.ride.problem import IntegratorOptions, LaneBatch, LaneOutputs, RideProblem, assemble
from solver.ride.records import Observations, Samples, Stepper, Work
from solver.ride.results import IntegrationReport

_jit = njit(cache=True, nogil=True, _nrt=False)


class ConvergedOptions(IntegratorOptions):
    """Refinement of the whole ride from SLEDYNE's step until the peak forces stop moving."""

    method: Literal["converged"] = "converged"
    steps_per_station: float = Field(
        10.0, gt=0, allow_inf_nan=False, description="the coarsest level's steps a station"
    )
    tolerance: float = Field(0.005, gt=0, lt=1, description="peak-force change that stops refinement")
    max_refinements: int = Field(5, ge=0, le=10, description="halvings of the step at most")
    min_refinements: int = Field(1, ge=0, le=10, description="halvings of the step at least")


MAX_EVENTS_PER_STEP = 32  # past this many located changes in one step the states are taken as they come
TINY = 1e-12  # a located change within TINY·h of the step's start switches without a sub-step


@_jit
def _at(t, timeline, slippers, work, prof, tag):
    """The shared values at t, and the rails under the slippers' segments."""
    time_info(t, timeline, slippers.offset, prof.shape[1], work.seg, work.tf, work.ti)
    fill_rails(prof, slippers.track, work.ti, timeline.inv_spacing, work.rails, tag)
    return shared_values(work.tf)


@_jit
def _rail(t, s, timeline, slippers, seg, prof):
    """Y_s(t) on slipper s's fixed segment (eq. 44, extended straight over the piece)."""
    vel, tracks = timeline.velocity, slippers.track
    X = vel[0, 2] + vel[0, 1] * (t - vel[0, 0]) if vel.shape[0] == 1 else _track_x(t, vel)
    pos = (X + slippers.offset[s]) * timeline.inv_spacing
    i = seg[s]
    y0 = prof[tracks[s], i, 0]
    return y0 + (prof[tracks[s], i + 1, 0] - y0) * (pos - i)


@_jit
def _track_x(t, vel):
    return track_state(t, vel)[0]


@_jit
def _crossing(t, h, u0, du0, u1, du1, edge, s, timeline, slippers, seg, prof):
    """First time in (t, t+h] where the interpolated r_s = u_s − Y_s reaches ``edge`` (Illinois)."""
    a, b = 0.0, 1.0
    fa = hermite(u0, du0, u1, du1, h, 0.0) - _rail(t, s, timeline, slippers, seg, prof) - edge
    fb = hermite(u0, du0, u1, du1, h, 1.0) - _rail(t + h, s, timeline, slippers, seg, prof) - edge
    if fa == 0.0 or fa * fb > 0.0:  # already on the new side at the start (rounding, or a twin slipper)
        return t
    side = 0
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        fc = hermite(u0, du0, u1, du1, h, c) - _rail(t + c * h, s, timeline, slippers, seg, prof) - edge
        if fc == 0.0:
            return t + c * h
        a, fa, b, fb, side = illinois_step(a, fa, b, fb, c, fc, side)
        if b - a <= 1e-15:
            break
    return t + b * h  # the bracket's end on the new side: never before the crossing


@_jit
def _rk4(y, fn, hs, t, y_out, stepper, work, tag, prof, sled, timeline):
    """One classical RK4 step of size hs from (t, y) with f(t, y) = fn and frozen contact states."""
    m = y.shape[0]
    yp, k2, k3, k4 = stepper.yp, stepper.k2, stepper.k3, stepper.k4
    rails, ws, states = work.rails, work.ws, work.states
    sh = _at(t + 0.5 * hs, timeline, sled.slippers, work, prof, tag)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * fn[i]
    evaluate_frozen(yp, k2, rails, ws, states, tag, sh, sled)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * k2[i]
    evaluate_frozen(yp, k3, rails, ws, states, tag, sh, sled)
    sh = _at(t + hs, timeline, sled.slippers, work, prof, tag)
    for i in range(m):
        yp[i] = y[i] + hs * k3[i]
    evaluate_frozen(yp, k4, rails, ws, states, tag, sh, sled)
    for i in range(m):
        y_out[i] = y[i] + (hs / 6.0) * (fn[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def ride_lane(y, prof, tag, pieces, piece_seg, h_max, sample_dt, sled, timeline, observer, work, stepper, out, samples,
              counts):  # fmt: skip
    """One realization (VL = 1) over the smooth pieces [pieces[p], pieces[p+1]] with segments
    ``piece_seg[p]``; steps ≤ h_max. ``counts`` returns (steps, events, history rows)."""
    m = y.shape[0]
    n = m // 2
    slippers = sled.slippers
    lev, gap = slippers.lever, slippers.half_gap
    fh, y_new, yp, fp = stepper.fh, stepper.y_new, stepper.yp, stepper.fp
    rails, ws, states, tf, seg = work.rails, work.ws, work.states, work.tf, work.seg
    t = pieces[0]
    for s in range(N_SLOTS):
        seg[s] = piece_seg[0, s]
    sh = _at(t, timeline, slippers, work, prof, tag)
    # initial contact states as the state implies
    evaluate(y, fh[0], rails, ws, states, tag, sh, sled)
    for s in range(N_SLOTS):
        st = ws[WS_ROWS * s + W_STATE]
        states[s] = st if gap[s] > 0.0 else (1.0 if st >= 0.0 else -1.0)
    evaluate_frozen(y, fh[0], rails, ws, states, tag, sh, sled)
    observe_lanes(t, 0.0, y, fh[0], ws, tag, observer, out)
    observe_slow(t, y, fh[0], ws, tag, observer, out)
    hist_t = samples.t
    rows = 0
    next_sample = t
    if sample_dt > 0.0:
        record(rows, t, tf[T_X], y, fh[0], ws, tag, samples)
        rows += 1
        next_sample = t + sample_dt
    steps = 0
    events = 0
    stuck = 0  # consecutive changes located at the very start of a step
    cur = 0  # ring slot of f_n
    for p in range(pieces.shape[0] - 1):
        b_end = pieces[p + 1]
        for s in range(N_SLOTS):
            seg[s] = piece_seg[p, s]
        if p > 0:  # the profile corner: new segments, f re-evaluated there, history restarted
            sh = _at(t, timeline, slippers, work, prof, tag)
            evaluate_frozen(y, fh[cur], rails, ws, states, tag, sh, sled)
        restart = True
        t_base, h, n_sub, k = t, 0.0, 0, 0
        while True:
            if restart:  # an equally spaced grid from here to the piece's end; history from RK4
                t_base = t
                n_sub = math.ceil((b_end - t_base) / h_max - 1e-9)
                if n_sub < 1 or b_end - t_base <= TINY * h_max:
                    break
                h = (b_end - t_base) / n_sub
                k = 0
                restart = False
            if k >= n_sub:
                break
            t1 = b_end if k + 1 == n_sub else t_base + (k + 1) * h
            fn = fh[cur]
            if k < 3:
                _rk4(y, fn, t1 - t, t, y_new, stepper, work, tag, prof, sled, timeline)
                sh = _at(t1, timeline, slippers, work, prof, tag)
            else:
                f1, f2, f3 = fh[(cur + 3) % 4], fh[(cur + 2) % 4], fh[(cur + 1) % 4]
                sh = _at(t1, timeline, slippers, work, prof, tag)
                c = h / 24.0
                for i in range(m):
                    yp[i] = y[i] + c * (55.0 * fn[i] - 59.0 * f1[i] + 37.0 * f2[i] - 9.0 * f3[i])
                evaluate_frozen(yp, fp, rails, ws, states, tag, sh, sled)
                for i in range(m):
                    y_new[i] = y[i] + c * (9.0 * fp[i] + 19.0 * fn[i] - 5.0 * f1[i] + f2[i])
            nxt = (cur + 1) % 4
            evaluate_frozen(y_new, fh[nxt], rails, ws, states, tag, sh, sled)
            # did a slipper change contact state inside the step? (zero gap: never, δ̄ = r either way)
            t_event, who, edge_of = t1 + 1.0, -1, 0.0
            if stuck < MAX_EVENTS_PER_STEP:
                for s in range(N_SLOTS):
                    if gap[s] <= 0.0:
                        continue
                    r1 = y_new[0] + lev[s] * y_new[1] - ws[WS_ROWS * s + W_RAIL]
                    natural = contact_state(r1, gap[s])
                    if natural == states[s]:
                        continue
                    edge = gap[s] if (states[s] == 1.0 or (states[s] == 0.0 and natural == 1.0)) else -gap[s]
                    u0, du0 = y[0] + lev[s] * y[1], y[n] + lev[s] * y[n + 1]
                    u1, du1 = y_new[0] + lev[s] * y_new[1], y_new[n] + lev[s] * y_new[n + 1]
                    tc = _crossing(t, t1 - t, u0, du0, u1, du1, edge, s, timeline, slippers, seg, prof)
                    if tc < t_event:
                        t_event, who, edge_of = tc, s, edge
            else:  # chattering on an edge: take the states the step ends in
                for s in range(N_SLOTS):
                    if gap[s] > 0.0:
                        states[s] = ws[WS_ROWS * s + W_STATE]
            if who >= 0:
                events += 1
                h_taken = 0.0
                if t_event - t > TINY * h:
                    _rk4(y, fn, t_event - t, t, y_new, stepper, work, tag, prof, sled, timeline)
                    for i in range(m):
                        y[i] = y_new[i]
                    steps += 1
                    h_taken = t_event - t
                    t = t_event
                    stuck = 0
                else:
                    stuck += 1
                old = states[who]
                states[who] = (1.0 if edge_of > 0.0 else -1.0) if old == 0.0 else 0.0
                sh = _at(t, timeline, slippers, work, prof, tag)
                evaluate_frozen(y, fh[cur], rails, ws, states, tag, sh, sled)
                observe_lanes(t, h_taken, y, fh[cur], ws, tag, observer, out)
                if observe_slow(t, y, fh[cur], ws, tag, observer, out):
                    counts[0], counts[1], counts[2] = steps, events, rows
                    return
                restart = True
                continue
            for i in range(m):
                y[i] = y_new[i]
            t = t1
            cur = nxt
            steps += 1
            k += 1
            stuck = 0
            observe_lanes(t, h, y, fh[cur], ws, tag, observer, out)
            if observe_slow(t, y, fh[cur], ws, tag, observer, out):
                counts[0], counts[1], counts[2] = steps, events, rows
                return
            if sample_dt > 0.0 and t >= next_sample - TINY * h_max and rows < hist_t.shape[0]:
                record(rows, t, tf[T_X], y, fh[cur], ws, tag, samples)
                rows += 1
                next_sample += sample_dt
    counts[0], counts[1], counts[2] = steps, events, rows


# ---------------------------------------------------------------- the driver's side (numpy)


def smooth_pieces(problem: RideProblem) -> tuple[np.ndarray, np.ndarray]:
    """Times where a slipper crosses a profile station (plus table breakpoints), and the profile
    segment under each slipper slot in every piece between them."""
    t0, t_end = problem.t0, problem.t0 + problem.n_steps * problem.h
    vel = problem.velocity
    sp = problem.profile.spacing
    offsets = problem.inputs.sled.slippers.offset
    times = [np.array([t0, t_end])]
    tab = vel.table()
    times.append(tab[:, 0])
    times.append(problem.inputs.timeline.loads[:, 0])
    # X̄ on a fine grid, inverted piecewise by interpolation then polished by Newton on the exact X̄(t)
    for o in set(offsets[: len(problem.kernel_system.slippers)]):
        x0, x1 = float(vel.position(t0)) + o, float(vel.position(t_end)) + o
        stations = np.arange(math.floor(x0 / sp) + 1, math.ceil(x1 / sp)) * sp
        if stations.size == 0:
            continue
        if len(tab) == 1:
            tc = tab[0, 0] + (stations - o - tab[0, 2]) / tab[0, 1]
        else:
            grid = np.linspace(t0, t_end, max(1000, 20 * len(tab)))
            tc = np.interp(stations - o, vel.position(grid), grid)
            for _ in range(30):
                vv = np.interp(tc, tab[:, 0], tab[:, 1])
                tc = tc - (vel.position(tc) + o - stations) / vv
        times.append(tc)
    t = np.unique(np.concatenate(times))
    t = t[(t >= t0) & (t <= t_end)]
    keep = np.concatenate([[True], np.diff(t) > 1e-12 * max(1.0, abs(t_end))])
    t = t[keep]
    t[-1] = t_end
    mid = 0.5 * (t[1:] + t[:-1])
    X = vel.position(mid)
    n_st = problem.profile.n_stations
    seg = np.zeros((len(mid), N_SLOTS), dtype=np.int64)
    for s in range(N_SLOTS):
        seg[:, s] = np.clip(np.floor((X + offsets[s]) / sp), 0, n_st - 2).astype(np.int64)
    return np.ascontiguousarray(t), seg


def _one_level(problem: RideProblem, pieces: tuple, h_max: float, batch: LaneBatch, sample_dt: float) -> LaneOutputs:
    """One refinement level for one lane batch (lanes are ridden one at a time) over the smooth
    ``pieces`` (``smooth_pieces``)."""
    K = problem.inputs
    times, piece_seg = pieces
    n = problem.kernel_system.n_dof
    m = 2 * n
    n_samples = math.ceil((times[-1] - times[0]) / sample_dt) + 2 if sample_dt > 0 else 0
    outs = []
    for lane in range(batch.lanes):
        prof = np.ascontiguousarray(batch.profile[:, :, lane : lane + 1])
        y = np.ascontiguousarray(batch.y.reshape(m, batch.lanes)[:, lane]).copy()
        out = LaneOutputs.zeros(1, n, n_samples)
        counts = np.zeros(3, dtype=np.int64)
        ride_lane(y, prof, (0,), times, piece_seg, h_max, sample_dt, K.sled, K.timeline, K.observer(problem.bound),
                  Work.zeros(1), Stepper.zeros(m, 1, y_new=True), out.observed, out.samples, counts)  # fmt: skip
        out.rows, out.steps, out.events = int(counts[2]), int(counts[0]), int(counts[1])
        outs.append(out)
    return _stack(outs)


def _stack(outs: list[LaneOutputs]) -> LaneOutputs:
    """Lane outputs of single lanes side by side (one LaneOutputs of VL lanes)."""
    rows = max(o.rows for o in outs)
    lanes = [o.observed for o in outs]
    observed = Observations(
        obs=np.stack([o.obs for o in lanes], axis=-1).reshape(-1),
        **{name: np.concatenate([getattr(o, name) for o in lanes], axis=-1) for name in Observations._fields[1:]},
    )
    samples = Samples(
        t=outs[0].samples.t[:rows],
        y=np.concatenate([o.samples.y[:rows] for o in outs], axis=-1),
        slippers=np.concatenate([o.samples.slippers[:rows] for o in outs], axis=-1),
    )
    return LaneOutputs(
        observed, samples, rows=rows, steps=max(o.steps for o in outs), events=sum(o.events for o in outs)
    )


def integrate(problem: RideProblem, options: ConvergedOptions, run_lanes, seeds):
    """The driver's entry: refine until every slipper's peak force is stable to ``options.tolerance``."""
    tol = options.tolerance
    pieces = smooth_pieces(problem)
    every = problem.history_every
    levels = []
    previous = None
    ens = hist = None
    for level in range(options.max_refinements + 1):
        h_max = problem.h / 2**level
        sample_dt = every * problem.h if every > 0 else 0.0
        parts = run_lanes(
            lambda batch, h_max=h_max, sample_dt=sample_dt: _one_level(problem, pieces, h_max, batch, sample_dt)
        )
        steps = max(o.steps for _, o in parts)
        events = sum(o.events for _, o in parts)
        report = IntegrationReport(
            method="converged",
            step=h_max,
            n_steps=steps,
            steps_per_station=options.steps_per_station * 2**level,
            events=events,
            integrated_time=problem.n_steps * problem.h,
        )
        ens, hist = assemble(problem, parts, report, seeds)
        peaks = ens.peak_force.copy()
        change = None
        if previous is not None:
            scale = np.maximum(np.abs(peaks), 1e-300)
            change = float(np.max(np.abs(peaks - previous) / scale))
        levels.append(
            {"step": h_max, "steps": steps, "events": events, "peak_forces": peaks.tolist(), "relative_change": change}
        )
        if change is not None and change < tol and level >= options.min_refinements:
            break
        previous = peaks
    ens.integration.levels = levels
    ens.integration.error_estimate = levels[-1]["relative_change"]
    ens.integration.converged = bool(levels[-1]["relative_change"] is not None and levels[-1]["relative_change"] < tol)
    ens.integration.tolerance = tol
    return ens, hist
