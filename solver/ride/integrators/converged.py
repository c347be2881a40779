"""The converged integrator (beyond the thesis, DESIGN §7): the ride's non-smooth right-hand side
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

import numpy as np
from numba import njit

from solver.ride.contact import contact_state
from solver.ride.kernel import (
    N_SLOTS,
    OBS_ROWS,
    RAIL_ROWS,
    T_X,
    W_STATE,
    evaluate,
    fill_rails,
    observe_lanes,
    observe_slow,
    record,
    shared_values,
    time_info,
    track_state,
)

_jit = njit(cache=True, nogil=True, _nrt=False)

MAX_EVENTS_PER_STEP = 32  # past this many located changes in one step the states are taken as they come
TINY = 1e-12  # a located change within TINY·h of the step's start switches without a sub-step


@_jit
def _at(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag):
    time_info(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti)
    fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
    return shared_values(tf)


@_jit
def _rail(t, s, vel, offsets, inv_spacing, seg, prof, tracks):
    """Y_s(t) on slipper s's fixed segment (eq. 44, extended straight over the piece)."""
    X = vel[0, 2] + vel[0, 1] * (t - vel[0, 0]) if vel.shape[0] == 1 else _track_x(t, vel)
    pos = (X + offsets[s]) * inv_spacing
    i = seg[s]
    y0 = prof[tracks[s], i, 0]
    return y0 + (prof[tracks[s], i + 1, 0] - y0) * (pos - i)


@_jit
def _track_x(t, vel):
    return track_state(t, vel)[0]


@_jit
def _hermite(u0, du0, u1, du1, h, s):
    """Cubic Hermite interpolant at fraction s of a step h."""
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * u0 + (s3 - 2 * s2 + s) * h * du0 + (-2 * s3 + 3 * s2) * u1 + (s3 - s2) * h * du1


@_jit
def _crossing(t, h, u0, du0, u1, du1, edge, s, vel, offsets, inv_spacing, seg, prof, tracks):
    """First time in (t, t+h] where the interpolated r_s = u_s − Y_s reaches ``edge`` (Illinois)."""
    a, b = 0.0, 1.0
    fa = _hermite(u0, du0, u1, du1, h, 0.0) - _rail(t, s, vel, offsets, inv_spacing, seg, prof, tracks) - edge
    fb = _hermite(u0, du0, u1, du1, h, 1.0) - _rail(t + h, s, vel, offsets, inv_spacing, seg, prof, tracks) - edge
    if fa == 0.0 or fa * fb > 0.0:  # already on the new side at the start (rounding, or a twin slipper)
        return t
    side = 0
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        fc = _hermite(u0, du0, u1, du1, h, c) - _rail(t + c * h, s, vel, offsets, inv_spacing, seg, prof, tracks) - edge
        if fc == 0.0:
            return t + c * h
        if fc * fb > 0.0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
        if b - a <= 1e-15:
            break
    return t + b * h  # the bracket's end on the new side: never before the crossing


@_jit
def _rk4(y, fn, hs, t, y_out, k2, k3, k4, yp, ws, modes, tag, slip, modal, sinv, no_sign_change, vel, loads,
         load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails):  # fmt: skip
    """One classical RK4 step of size hs from (t, y) with f(t, y) = fn and frozen contact states."""
    m = y.shape[0]
    sh = _at(t + 0.5 * hs, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * fn[i]
    evaluate(yp, k2, rails, ws, modes, tag, sh, slip, modal, sinv, True, False, no_sign_change)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * k2[i]
    evaluate(yp, k3, rails, ws, modes, tag, sh, slip, modal, sinv, True, False, no_sign_change)
    sh = _at(t + hs, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
    for i in range(m):
        yp[i] = y[i] + hs * k3[i]
    evaluate(yp, k4, rails, ws, modes, tag, sh, slip, modal, sinv, True, False, no_sign_change)
    for i in range(m):
        y_out[i] = y[i] + (hs / 6.0) * (fn[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def ride_lane(y, fh, work, rails, ws, modes, tf, ti, seg, tag, pieces, piece_seg, h_max, prof, vel, loads,
              load_consts, inv_spacing, slip, modal, sinv, no_sign_change, nodes, nacc, node_bound, bound, obs, peak,
              peak_acc, node_max, status, div, sample_dt, hist_t, hist_y, hist_s, counts):  # fmt: skip
    """One realization (VL = 1) over the smooth pieces [pieces[p], pieces[p+1]] with segments
    ``piece_seg[p]``; steps ≤ h_max. ``counts`` returns (steps, events, history rows)."""
    m = y.shape[0]
    n = m // 2
    lev, _, _, gap, _, tracks, offsets = slip
    n_st = prof.shape[1]
    y_new, yp, fp, k2, k3, k4 = work[0], work[1], work[2], work[3], work[4], work[5]
    t = pieces[0]
    for s in range(N_SLOTS):
        seg[s] = piece_seg[0, s]
    sh = _at(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
    # initial contact states as the state implies
    evaluate(y, fh[0], rails, ws, modes, tag, sh, slip, modal, sinv, False, True, no_sign_change)
    for s in range(N_SLOTS):
        modes[s] = ws[5 * s + W_STATE] if gap[s] > 0.0 else (1.0 if ws[5 * s + W_STATE] >= 0.0 else -1.0)
    evaluate(y, fh[0], rails, ws, modes, tag, sh, slip, modal, sinv, True, True, no_sign_change)
    observe_lanes(t, 0.0, y, fh[0], ws, obs, tag, slip, node_bound, bound)
    observe_slow(
        t, y, fh[0], ws, obs, tag, slip[4], nodes, nacc, node_bound, bound, peak, peak_acc, node_max, status, div
    )
    rows = 0
    next_sample = t
    if sample_dt > 0.0:
        record(rows, t, tf[T_X], y, fh[0], ws, tag, hist_t, hist_y, hist_s)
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
            sh = _at(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
            evaluate(y, fh[cur], rails, ws, modes, tag, sh, slip, modal, sinv, True, True, no_sign_change)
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
                _rk4(y, fn, t1 - t, t, y_new, k2, k3, k4, yp, ws, modes, tag, slip, modal, sinv, no_sign_change, vel,
                     loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails)  # fmt: skip
                sh = _at(t1, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
            else:
                f1, f2, f3 = fh[(cur + 3) % 4], fh[(cur + 2) % 4], fh[(cur + 1) % 4]
                sh = _at(t1, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
                c = h / 24.0
                for i in range(m):
                    yp[i] = y[i] + c * (55.0 * fn[i] - 59.0 * f1[i] + 37.0 * f2[i] - 9.0 * f3[i])
                evaluate(yp, fp, rails, ws, modes, tag, sh, slip, modal, sinv, True, False, no_sign_change)
                for i in range(m):
                    y_new[i] = y[i] + c * (9.0 * fp[i] + 19.0 * fn[i] - 5.0 * f1[i] + f2[i])
            nxt = (cur + 1) % 4
            evaluate(y_new, fh[nxt], rails, ws, modes, tag, sh, slip, modal, sinv, True, True, no_sign_change)
            # did a slipper change contact state inside the step? (zero gap: never, δ̄ = r either way)
            t_event, who, edge_of = t1 + 1.0, -1, 0.0
            if stuck < MAX_EVENTS_PER_STEP:
                for s in range(N_SLOTS):
                    if gap[s] <= 0.0:
                        continue
                    r1 = y_new[0] + lev[s] * y_new[1] - ws[5 * s + 4]
                    natural = contact_state(r1, gap[s])
                    if natural == modes[s]:
                        continue
                    edge = gap[s] if (modes[s] == 1.0 or (modes[s] == 0.0 and natural == 1.0)) else -gap[s]
                    u0, du0 = y[0] + lev[s] * y[1], y[n] + lev[s] * y[n + 1]
                    u1, du1 = y_new[0] + lev[s] * y_new[1], y_new[n] + lev[s] * y_new[n + 1]
                    tc = _crossing(t, t1 - t, u0, du0, u1, du1, edge, s, vel, offsets, inv_spacing, seg, prof, tracks)
                    if tc < t_event:
                        t_event, who, edge_of = tc, s, edge
            else:  # chattering on an edge: take the states the step ends in
                for s in range(N_SLOTS):
                    if gap[s] > 0.0:
                        modes[s] = ws[5 * s + W_STATE]
            if who >= 0:
                events += 1
                h_taken = 0.0
                if t_event - t > TINY * h:
                    _rk4(y, fn, t_event - t, t, y_new, k2, k3, k4, yp, ws, modes, tag, slip, modal, sinv,
                         no_sign_change, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof,
                         tracks, rails)  # fmt: skip
                    for i in range(m):
                        y[i] = y_new[i]
                    steps += 1
                    h_taken = t_event - t
                    t = t_event
                    stuck = 0
                else:
                    stuck += 1
                old = modes[who]
                modes[who] = (1.0 if edge_of > 0.0 else -1.0) if old == 0.0 else 0.0
                sh = _at(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti, prof, tracks, rails, tag)
                evaluate(y, fh[cur], rails, ws, modes, tag, sh, slip, modal, sinv, True, True, no_sign_change)
                observe_lanes(t, h_taken, y, fh[cur], ws, obs, tag, slip, node_bound, bound)
                if observe_slow(t, y, fh[cur], ws, obs, tag, slip[4], nodes, nacc, node_bound, bound, peak, peak_acc,
                                node_max, status, div):  # fmt: skip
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
            observe_lanes(t, h, y, fh[cur], ws, obs, tag, slip, node_bound, bound)
            if observe_slow(t, y, fh[cur], ws, obs, tag, slip[4], nodes, nacc, node_bound, bound, peak, peak_acc,
                            node_max, status, div):  # fmt: skip
                counts[0], counts[1], counts[2] = steps, events, rows
                return
            if sample_dt > 0.0 and t >= next_sample - TINY * h_max and rows < hist_t.shape[0]:
                record(rows, t, tf[T_X], y, fh[cur], ws, tag, hist_t, hist_y, hist_s)
                rows += 1
                next_sample += sample_dt
    counts[0], counts[1], counts[2] = steps, events, rows


# ---------------------------------------------------------------- the driver's side (numpy)


def smooth_pieces(problem) -> tuple[np.ndarray, np.ndarray]:
    """Times where a slipper crosses a profile station (plus table breakpoints), and the profile
    segment under each slipper slot in every piece between them."""
    t0, t_end = problem.t0, problem.t0 + problem.n_steps * problem.h
    vel = problem.velocity
    sp = problem.profile.spacing
    offsets = problem.inputs.slip[6]
    times = [np.array([t0, t_end])]
    tab = vel.table()
    times.append(tab[:, 0])
    times.append(problem.inputs.loads[:, 0])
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


def _one_level(problem, h_max: float, batch, sample_dt: float):
    """One refinement level for one lane batch (lanes are ridden one at a time)."""
    from solver.ride.driver import LaneOutputs

    K = problem.inputs
    pieces, piece_seg = problem.options["_pieces"]
    m = 2 * problem.kernel_system.n_dof
    n = m // 2
    n_samples = math.ceil((pieces[-1] - pieces[0]) / sample_dt) + 2 if sample_dt > 0 else 0
    outs = []
    for lane in range(batch.lanes):
        prof = np.ascontiguousarray(batch.profile[:, :, lane : lane + 1])
        y = np.ascontiguousarray(batch.y.reshape(m, batch.lanes)[:, lane]).copy()
        out = LaneOutputs(
            obs=np.zeros((OBS_ROWS + n) * 1),
            peak=np.zeros((N_SLOTS, 6, 1)),
            peak_acc=np.zeros((N_SLOTS, n, 1)),
            node_max=np.zeros((4, 1)),
            status=np.zeros(1, dtype=np.int64),
            div=np.zeros((4, 1)),
            hist_t=np.zeros((n_samples, 2)),
            hist_y=np.zeros((n_samples, 3 * n, 1)),
            hist_s=np.zeros((n_samples, N_SLOTS, 5, 1)),
        )
        counts = np.zeros(3, dtype=np.int64)
        ride_lane(y, np.zeros((4, m)), np.zeros((6, m)), np.zeros(RAIL_ROWS * N_SLOTS), np.zeros(5 * N_SLOTS),
                  np.zeros(N_SLOTS), np.zeros(4 + N_SLOTS), np.zeros(N_SLOTS, dtype=np.int64),
                  np.zeros(N_SLOTS, dtype=np.int64), (0,), pieces, piece_seg, h_max, prof, K.vel, K.loads,
                  K.load_consts, problem.inv_spacing, K.slip, K.modal, K.sinv, K.no_sign_change, K.nodes, np.zeros(K.nodes.shape[1]),
                  K.node_bound, problem.bound, out.obs, out.peak, out.peak_acc, out.node_max, out.status, out.div,
                  sample_dt, out.hist_t, out.hist_y, out.hist_s, counts)  # fmt: skip
        out.rows = int(counts[2])
        out.extra = {"steps": int(counts[0]), "events": int(counts[1])}
        outs.append(out)
    return _stack(outs)


def _stack(outs):
    """Lane outputs of single lanes side by side (one LaneOutputs of VL lanes)."""
    from solver.ride.driver import LaneOutputs

    rows = max(o.rows for o in outs)
    cat = {
        name: np.concatenate([getattr(o, name) for o in outs], axis=-1)
        for name in ("peak", "peak_acc", "node_max", "status", "div")
    }
    obs = np.stack([o.obs for o in outs], axis=-1).reshape(-1)
    hist_t = outs[0].hist_t[:rows]
    hist_y = np.concatenate([o.hist_y[:rows] for o in outs], axis=-1)
    hist_s = np.concatenate([o.hist_s[:rows] for o in outs], axis=-1)
    out = LaneOutputs(obs=obs, hist_t=hist_t, hist_y=hist_y, hist_s=hist_s, rows=rows, **cat)
    out.extra = {
        "steps": max(o.extra["steps"] for o in outs),
        "events": sum(o.extra["events"] for o in outs),
        "lane_events": [o.extra["events"] for o in outs],
    }
    return out


def integrate(problem, run_lanes, seeds):
    """The driver's entry: refine until every slipper's peak force is stable to ``tolerance``."""
    from solver.ride.driver import assemble
    from solver.ride.results import IntegrationReport

    tol = float(problem.options.get("tolerance", 0.005))
    max_levels = int(problem.options.get("max_refinements", 5))
    min_levels = int(problem.options.get("min_refinements", 1))
    problem.options["_pieces"] = smooth_pieces(problem)
    every = problem.history_every
    levels = []
    previous = None
    ens = hist = None
    for level in range(max_levels + 1):
        h_max = problem.h / 2**level
        sample_dt = every * problem.h if every > 0 else 0.0
        parts = run_lanes(lambda batch, h_max=h_max, sample_dt=sample_dt: _one_level(problem, h_max, batch, sample_dt))
        steps = max(o.extra["steps"] for _, o in parts)
        events = sum(o.extra["events"] for _, o in parts)
        report = IntegrationReport(
            method="converged",
            step=h_max,
            n_steps=steps,
            steps_per_station=problem.steps_per_station * 2**level,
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
        if change is not None and change < tol and level >= min_levels:
            break
        previous = peaks
    ens.integration.levels = levels
    ens.integration.error_estimate = levels[-1]["relative_change"]
    ens.integration.converged = bool(levels[-1]["relative_change"] is not None and levels[-1]["relative_change"] < tol)
    ens.integration.tolerance = tol
    return ens, hist
