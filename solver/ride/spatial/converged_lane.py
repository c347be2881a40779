"""The compiled converged 3-D ride of one realization at one level (``converged`` is its driver and
says what it does): frozen-state evaluations, RK4 and AB4/AM4 steps on the grid of each smooth
piece, located contact changes and located peaks. One lane (VL = 1), scalar code, no allocation;
its outputs have ``ride._assemble``'s layouts for one lane.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from solver.ride.contact import contact_state, slipper_force
from solver.ride.event_location import hermite, illinois_step
from solver.ride.fma import fma
from solver.ride.integrators.converged import MAX_EVENTS_PER_STEP, TINY
from solver.ride.kernel import W_DAMPER, W_RAIL, W_SPRING, W_STATE, W_TOTAL, WS_ROWS, quasi_steady, record, track_state
from solver.ride.spatial.kernel import (
    C_C,
    C_DOF,
    C_GAP,
    C_INVK,
    C_K,
    C_LEVER,
    C_OFFSET,
    C_ROLL,
    C_TRACK,
    DIV_CONTACT,
    DIV_NONFINITE,
    LATERAL_PEAK,
    P_ABS,
    P_SIGNED,
    P_TIME,
    VERTICAL_PEAK,
)

_jit = njit(cache=True, nogil=True, _nrt=False)
TAG = (0,)  # one lane: ``kernel.record``'s layout with VL = 1


class Model(NamedTuple):
    """What the compiled ride reads about the sled and its time functions (every lane alike)."""

    contacts: np.ndarray  # (C, CONTACT_COLUMNS) ``kernel``'s contact rows
    slipper_of: np.ndarray  # (C,) int
    lateral: np.ndarray  # (C,) int, 1 for a lateral contact
    s_inv: np.ndarray  # (nb, nb) S⁻¹
    m_bq: np.ndarray  # (nb, k)
    k_bb: np.ndarray  # (nb, nb)
    omega_sq: np.ndarray  # (k,) Λ
    modal_damping: np.ndarray  # (k,) 2ξω
    friction: np.ndarray  # (C or 0, n) μ_c X_s
    load_g: np.ndarray  # (n,) f(t) = load_g − a·load_a + L·G_z + M_y·G_θ
    load_a: np.ndarray
    load_aero: np.ndarray  # (0 or 2, n) G_z, G_θ
    velocity: np.ndarray  # ``Velocity.table()`` rows (t, v, X̄)
    aero_table: np.ndarray  # ``QuasiSteadyLoads.table()`` rows (t, T, D, L, x_L), or one zero row
    aero_consts: np.ndarray  # (0, h_T, h_D, h_cg, x_cg): ``kernel.quasi_steady`` gives (L, −M_y)
    inv_spacing: float
    bound: float  # divergence bound on a contact deflection


class Scratch(NamedTuple):
    """One realization's working arrays (one per thread)."""

    fh: np.ndarray  # (4, 2n) the last four derivatives
    yp: np.ndarray
    fp: np.ndarray
    y_new: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    acc: np.ndarray  # (n,)
    load: np.ndarray  # (n,) f(t)
    rails: np.ndarray  # (C, 3) y_0, Δy, slope of each contact's segment in the piece
    fraction: np.ndarray  # (C,)
    natural: np.ndarray  # (C,) the state r implies at the last evaluation
    states: np.ndarray  # (C,) the frozen states
    ws: np.ndarray  # (WS_ROWS·C,) ``kernel``'s contact rows (spring, damper, total, state, rail)
    forces: np.ndarray  # (4, S) each slipper's F_v, F_l, Ḟ_v, Ḟ_l at the last observation
    forces_prev: np.ndarray  # (4, S) … at the one before
    f_prev: np.ndarray  # (2n,) f there

    @classmethod
    def zeros(cls, n: int, C: int, S: int) -> Scratch:
        m = 2 * n
        z = np.zeros
        return cls(z((4, m)), z(m), z(m), z(m), z(m), z(m), z(m), z(n), z(n), z((C, 3)), z(C), z(C), z(C),
                   z(WS_ROWS * C), z((4, S)), z((4, S)), z(m))  # fmt: skip


class Outputs(NamedTuple):
    """``ride._assemble``'s per-batch arrays for one lane."""

    obs: np.ndarray  # (3C,) previous state, impacts, contact time
    peak: np.ndarray  # (S, 3, 3, 1)
    peak_acc: np.ndarray  # (S, 3, n, 1)
    status: np.ndarray  # (1,)
    div: np.ndarray  # (4, 1)

    @classmethod
    def zeros(cls, n: int, C: int, S: int) -> Outputs:
        return cls(np.zeros(3 * C), np.zeros((S, 3, 3, 1)), np.zeros((S, 3, n, 1)), np.zeros(1, np.int64),
                   np.zeros((4, 1)))  # fmt: skip


# ---------------------------------------------------------------- the compiled ride (one realization)


@_jit
def _piece_rails(p, prof, piece_seg, md, sc):
    """Each contact's rail segment in piece p: y_0, y_1 − y_0 and the slope (``fill_segment_rails``)."""
    for c in range(md.contacts.shape[0]):
        track, i = int(md.contacts[c, C_TRACK]), piece_seg[p, c]
        y0 = prof[track, i]
        dy = prof[track, i + 1] - y0
        sc.rails[c, 0], sc.rails[c, 1], sc.rails[c, 2] = y0, dy, dy * md.inv_spacing


@_jit
def _shared(t, p, piece_seg, piece_acc, md, sc):
    """X̄(t) and v(t); each contact's fraction along its segment; f(t) (a is the piece's, as the
    schedule's a of a half step inside it). Returns (X̄, v)."""
    X, v = track_state(t, md.velocity)
    for c in range(md.contacts.shape[0]):
        sc.fraction[c] = (X + md.contacts[c, C_OFFSET]) * md.inv_spacing - piece_seg[p, c]
    a = piece_acc[p]
    for j in range(sc.load.shape[0]):
        sc.load[j] = md.load_g[j] - a * md.load_a[j]
    if md.load_aero.shape[0] > 0:  # L and M_y in ``integrator._at``'s order: L·G_z, then M_y·G_θ
        lift, minus_pitch = quasi_steady(t, md.aero_table, md.aero_consts)
        for j in range(sc.load.shape[0]):
            sc.load[j] += lift * md.load_aero[0, j]
        for j in range(sc.load.shape[0]):
            sc.load[j] += -minus_pitch * md.load_aero[1, j]
    return X, v


@_jit
def _evaluate(y, f, v, md, sc):
    """f = dy/dt with the frozen ``sc.states`` (a zero-gap contact: the state r gives, the same law);
    the contacts' values into ``sc.ws``, the states r implies into ``sc.natural``."""
    nb, k = md.m_bq.shape[0], md.m_bq.shape[1]
    n = nb + k
    acc, ws, friction = sc.acc, sc.ws, md.friction
    for i in range(nb):  # f_b − K_bb u_b
        acc[i] = sc.load[i]
        for j in range(nb):
            acc[i] = fma(-md.k_bb[i, j], y[j], acc[i])
    for c in range(md.contacts.shape[0]):
        row = md.contacts[c]
        dof, roll, lever, gap = int(row[C_DOF]), int(row[C_ROLL]), row[C_LEVER], row[C_GAP]
        rail = fma(sc.rails[c, 1], sc.fraction[c], sc.rails[c, 0])
        r = fma(lever, y[roll], y[dof]) - rail
        rate = fma(lever, y[n + roll], y[n + dof]) - v * sc.rails[c, 2]
        natural = contact_state(r, gap)
        state = sc.states[c] if gap > 0.0 else natural
        spring, damper, total = slipper_force(r, rate, row[C_K], row[C_C], gap, state)
        acc[dof] += total
        acc[roll] = fma(lever, total, acc[roll])
        if friction.shape[0] > 0:
            for i in range(nb):
                acc[i] = fma(-friction[c, i], abs(total), acc[i])
        sc.natural[c] = natural
        ws[WS_ROWS * c + W_SPRING], ws[WS_ROWS * c + W_DAMPER], ws[WS_ROWS * c + W_TOTAL] = spring, damper, total
        ws[WS_ROWS * c + W_STATE], ws[WS_ROWS * c + W_RAIL] = state, rail
    for j in range(k):  # g_j = f_q − ω_j² q_j − 2ξ_jω_j q̇_j (− friction)
        acc[nb + j] = fma(-md.omega_sq[j], y[nb + j], fma(-md.modal_damping[j], y[n + nb + j], sc.load[nb + j]))
        for c in range(friction.shape[0]):
            acc[nb + j] = fma(-friction[c, nb + j], abs(ws[WS_ROWS * c + W_TOTAL]), acc[nb + j])
    for i in range(nb):  # f_b − M_bq g
        for j in range(k):
            acc[i] = fma(-md.m_bq[i, j], acc[nb + j], acc[i])
    for i in range(nb):  # ü_b = S⁻¹(…)
        s = 0.0
        for j in range(nb):
            s = fma(md.s_inv[i, j], acc[j], s)
        f[n + i] = s
    for j in range(k):  # q̈ = g − M_qb ü_b
        s = acc[nb + j]
        for i in range(nb):
            s = fma(-md.m_bq[i, j], f[n + i], s)
        f[n + nb + j] = s
    for i in range(n):
        f[i] = y[n + i]


@_jit
def _rk4(y, fn, hs, t, p, piece_seg, piece_acc, md, sc):
    """One classical RK4 step of size hs from (t, y), f(t, y) = fn, frozen states, into ``sc.y_new``."""
    m = y.shape[0]
    yp, k2, k3, k4, out = sc.yp, sc.k2, sc.k3, sc.k4, sc.y_new
    _, v = _shared(t + 0.5 * hs, p, piece_seg, piece_acc, md, sc)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * fn[i]
    _evaluate(yp, k2, v, md, sc)
    for i in range(m):
        yp[i] = y[i] + 0.5 * hs * k2[i]
    _evaluate(yp, k3, v, md, sc)
    _, v = _shared(t + hs, p, piece_seg, piece_acc, md, sc)
    for i in range(m):
        yp[i] = y[i] + hs * k3[i]
    _evaluate(yp, k4, v, md, sc)
    for i in range(m):
        out[i] = y[i] + (hs / 6.0) * (fn[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def _rail(t, c, p, piece_seg, md, sc):
    """Y_c(t) on contact c's segment of piece p (eq. 44, the evaluation's operations)."""
    X = track_state(t, md.velocity)[0]
    frac = (X + md.contacts[c, C_OFFSET]) * md.inv_spacing - piece_seg[p, c]
    return fma(sc.rails[c, 1], frac, sc.rails[c, 0])


@_jit
def _crossing(t, h, u, edge, c, p, piece_seg, md, sc):
    """First time in (t, t+h] where the interpolated r_c = u_c − Y_c reaches ``edge`` (Illinois);
    ``u`` = (u_c, u̇_c) at both ends. The bracket's end on the new side: never before the crossing."""
    u0, du0, u1, du1 = u
    a, b = 0.0, 1.0
    fa = u0 - _rail(t, c, p, piece_seg, md, sc) - edge
    fb = u1 - _rail(t + h, c, p, piece_seg, md, sc) - edge
    if fa == 0.0 or fa * fb > 0.0:  # on the new side already at the start (rounding)
        return t
    side = 0
    for _ in range(100):
        x = (a * fb - b * fa) / (fb - fa)
        fx = hermite(u0, du0, u1, du1, h, x) - _rail(t + x * h, c, p, piece_seg, md, sc) - edge
        if fx == 0.0:
            return t + x * h
        a, fa, b, fb, side = illinois_step(a, fa, b, fb, x, fx, side)
        if b - a <= 1e-15:
            break
    return t + b * h


@_jit
def _contact_motion(y, c, md, n):
    """(u_c, u̇_c) = (B_c·η, B_c·η̇)."""
    dof, roll, lever = int(md.contacts[c, C_DOF]), int(md.contacts[c, C_ROLL]), md.contacts[c, C_LEVER]
    return fma(lever, y[roll], y[dof]), fma(lever, y[n + roll], y[n + dof])


@_jit
def _next_event(t, t1, y, y_new, p, piece_seg, md, sc):
    """(t*, contact, edge) of the earliest located state change in the step (t, t1]; contact −1: none."""
    n = y.shape[0] // 2
    t_event, who, edge_of = t1 + 1.0, -1, 0.0
    for c in range(md.contacts.shape[0]):
        gap, state, natural = md.contacts[c, C_GAP], sc.states[c], sc.natural[c]
        if gap <= 0.0 or natural == state:
            continue
        edge = gap if (state == 1.0 or (state == 0.0 and natural == 1.0)) else -gap
        u0, du0 = _contact_motion(y, c, md, n)
        u1, du1 = _contact_motion(y_new, c, md, n)
        tc = _crossing(t, t1 - t, (u0, du0, u1, du1), edge, c, p, piece_seg, md, sc)
        if tc < t_event:
            t_event, who, edge_of = tc, c, edge
    return t_event, who, edge_of


@_jit
def _diverged(t, y, f, md, sc, out):
    """``kernel.observe``'s test: η̈ not finite, or a contact deflection past the bound."""
    n = y.shape[0] // 2
    total = 0.0
    for i in range(n):
        total += abs(f[n + i])
    worst, where = 0.0, 0
    for c in range(md.contacts.shape[0]):
        d = abs(sc.ws[WS_ROWS * c + W_SPRING]) * md.contacts[c, C_INVK]
        if d > worst:
            worst, where = d, c
    if total < np.inf and worst <= md.bound:
        return False
    out.status[0] = 1
    out.div[0, 0], out.div[2, 0] = t, where
    out.div[1, 0] = DIV_NONFINITE if not total < np.inf else DIV_CONTACT
    out.div[3, 0] = total if not total < np.inf else worst
    return True


@_jit
def _slipper_forces(y, f, v, a, md, sc):
    """Each slipper's vertical and lateral force and its rate into ``sc.forces`` (4, S): F_v, F_l,
    Ḟ_v, Ḟ_l, summed over its contacts in order; Ḟ_c = −|s|(k ṙ + c r̈) in a frozen state s, with
    ṙ = B·η̇ − v Y′ and r̈ = B·η̈ − a Y′ (the rail straight in the piece)."""
    n = y.shape[0] // 2
    F, ws = sc.forces, sc.ws
    for i in range(4):
        for s in range(F.shape[1]):
            F[i, s] = 0.0
    for c in range(md.contacts.shape[0]):
        row = md.contacts[c]
        dof, roll, lever, slope = int(row[C_DOF]), int(row[C_ROLL]), row[C_LEVER], sc.rails[c, 2]
        rate = fma(lever, y[n + roll], y[n + dof]) - v * slope
        rate_of_rate = fma(lever, f[n + roll], f[n + dof]) - a * slope
        side, s = md.lateral[c], md.slipper_of[c]
        F[side, s] += ws[WS_ROWS * c + W_TOTAL]
        F[2 + side, s] += -abs(ws[WS_ROWS * c + W_STATE]) * (row[C_K] * rate + row[C_C] * rate_of_rate)


@_jit
def _cubic(f0, d0, f1, d1, x):
    """The cubic Hermite interpolant of a step (end slopes d already times h) and its slope at x."""
    x2, x3 = x * x, x * x * x
    value = (2 * x3 - 3 * x2 + 1) * f0 + (x3 - 2 * x2 + x) * d0 + (-2 * x3 + 3 * x2) * f1 + (x3 - x2) * d1
    slope = (6 * x2 - 6 * x) * f0 + (3 * x2 - 4 * x + 1) * d0 + (6 * x - 6 * x2) * f1 + (3 * x2 - 2 * x) * d1
    return value, slope


@_jit
def _rise(x, e, wv, wl):
    """½ d/dx of wv·F_v² + wl·F_l² on the step's interpolants, e = (F_v, Ḟ_v·h, F_l, Ḟ_l·h at 0 and 1)."""
    fv, dv = _cubic(e[0], e[1], e[4], e[5], x)
    fl, dl = _cubic(e[2], e[3], e[6], e[7], x)
    return wv * fv * dv + wl * fl * dl


@_jit
def _interior_peak(e, wv, wl):
    """(x, |F|) of a maximum of wv·F_v² + wl·F_l² inside the step where its slope falls through zero
    (Illinois); x = −1 where it does not."""
    a, b = 0.0, 1.0
    ga, gb = _rise(0.0, e, wv, wl), _rise(1.0, e, wv, wl)
    if not (ga > 0.0 and gb < 0.0):
        return -1.0, 0.0
    side = 0
    for _ in range(60):
        x = (a * gb - b * ga) / (gb - ga)
        gx = _rise(x, e, wv, wl)
        if gx > 0.0:
            a, ga = x, gx
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b, gb = x, gx
            if side == -1:
                ga *= 0.5
            side = -1
        if b - a <= 1e-13:
            break
    x = 0.5 * (a + b)
    fv = _cubic(e[0], e[1], e[4], e[5], x)[0]
    fl = _cubic(e[2], e[3], e[6], e[7], x)[0]
    return x, math.sqrt(wv * fv * fv + wl * fl * fl)


@_jit
def _new_peak(s, kind, value, signed, t, f0, f1, x, out):
    """Slipper s's peak of ``kind`` is now |value| at t, with η̈ = (1 − x) f0 + x f1 (the step's ends)."""
    n = f1.shape[0] // 2
    out.peak[s, kind, P_ABS, 0], out.peak[s, kind, P_SIGNED, 0], out.peak[s, kind, P_TIME, 0] = value, signed, t
    for i in range(n):
        out.peak_acc[s, kind, i, 0] = f1[n + i] if x >= 1.0 else (1.0 - x) * f0[n + i] + x * f1[n + i]


@_jit
def _peaks(t, h, f, sc, out):
    """Each slipper's vertical, lateral and resultant force against its peaks: at the step's end and,
    after a step (h > 0), at a maximum inside it located on the cubic Hermite interpolants of F_v and
    F_l (exact values and rates at both ends, the states frozen between)."""
    S = out.peak.shape[0]
    F, P = sc.forces, sc.forces_prev
    for s in range(S):
        fv, fl = F[0, s], F[1, s]
        ends = (fv, fl, math.hypot(fv, fl))
        for kind in range(3):
            if abs(ends[kind]) > out.peak[s, kind, P_ABS, 0]:
                _new_peak(s, kind, abs(ends[kind]), ends[kind], t, f, f, 1.0, out)
        if h <= 0.0:
            continue
        e = (P[0, s], h * P[2, s], P[1, s], h * P[3, s], fv, h * F[2, s], fl, h * F[3, s])
        for kind in range(3):
            wv = 0.0 if kind == LATERAL_PEAK else 1.0
            wl = 0.0 if kind == VERTICAL_PEAK else 1.0
            x, value = _interior_peak(e, wv, wl)
            if x >= 0.0 and value > out.peak[s, kind, P_ABS, 0]:
                fv_x = _cubic(e[0], e[1], e[4], e[5], x)[0]
                fl_x = _cubic(e[2], e[3], e[6], e[7], x)[0]
                signed = fv_x if kind == VERTICAL_PEAK else (fl_x if kind == LATERAL_PEAK else value)
                _new_peak(s, kind, value, signed, t - h + x * h, sc.f_prev, f, x, out)


@_jit
def _observe(t, h, y, f, v, a, md, sc, out):
    """After a step of h (0: the other side of a located change, or a corner): divergence, contact
    time (h at the step's frozen state) and onsets, the peaks (``_peaks``), as ``kernel.observe``
    does at a step's end. Returns True where the ride diverged."""
    if _diverged(t, y, f, md, sc, out):
        return True
    for c in range(md.contacts.shape[0]):
        st = sc.ws[WS_ROWS * c + W_STATE]
        out.obs[3 * c + 2] += h * abs(st)
        if st != out.obs[3 * c]:
            out.obs[3 * c + 1] += abs(st)
        out.obs[3 * c] = st
    _slipper_forces(y, f, v, a, md, sc)
    _peaks(t, h, f, sc, out)
    for i in range(4):
        for s in range(sc.forces.shape[1]):
            sc.forces_prev[i, s] = sc.forces[i, s]
    for i in range(f.shape[0]):
        sc.f_prev[i] = f[i]
    return False


@_jit
def _sample(rows, due, t, X, y, f, sc, samples, counts):
    """Record a history row where one is due and there is room (else flag the overflow)."""
    if not due or samples.t.shape[0] == 0:
        return rows
    if rows >= samples.t.shape[0]:
        counts[3] = 1
        return rows
    record(rows, t, X, y, f, sc.ws, TAG, samples)
    return rows + 1


@_jit
def _start(y, prof, pieces, piece_seg, piece_acc, md, sc, out, samples, counts):
    """The states r implies at the start, f there, the first observation and sample."""
    _piece_rails(0, prof, piece_seg, md, sc)
    X, v = _shared(pieces[0], 0, piece_seg, piece_acc, md, sc)
    _evaluate(y, sc.fh[0], v, md, sc)
    for c in range(md.contacts.shape[0]):
        sc.states[c] = sc.natural[c]
        out.obs[3 * c] = sc.natural[c]  # the starting state is no onset
    _evaluate(y, sc.fh[0], v, md, sc)
    if _observe(pieces[0], 0.0, y, sc.fh[0], v, piece_acc[0], md, sc, out):
        return -1
    return _sample(0, True, pieces[0], X, y, sc.fh[0], sc, samples, counts)


@_jit
def _step(y, k, cur, t, t1, p, piece_seg, piece_acc, md, sc):
    """From (t, y, f_n = fh[cur]) to t1 into ``sc.y_new`` and fh[cur + 1], frozen states: RK4 for the
    first three steps of a grid (the history's start), then AB4/AM4 PECE. Returns (X̄, v) at t1."""
    m = y.shape[0]
    fh, yp, fp, y_new = sc.fh, sc.yp, sc.fp, sc.y_new
    fn = fh[cur]
    if k < 3:
        _rk4(y, fn, t1 - t, t, p, piece_seg, piece_acc, md, sc)
        X, v = _shared(t1, p, piece_seg, piece_acc, md, sc)
    else:
        f1, f2, f3 = fh[(cur + 3) % 4], fh[(cur + 2) % 4], fh[(cur + 1) % 4]
        X, v = _shared(t1, p, piece_seg, piece_acc, md, sc)
        c24 = (t1 - t) / 24.0
        for i in range(m):
            yp[i] = y[i] + c24 * (55.0 * fn[i] - 59.0 * f1[i] + 37.0 * f2[i] - 9.0 * f3[i])
        _evaluate(yp, fp, v, md, sc)
        for i in range(m):
            y_new[i] = y[i] + c24 * (9.0 * fp[i] + 19.0 * fn[i] - 5.0 * f1[i] + f2[i])
    _evaluate(y_new, fh[(cur + 1) % 4], v, md, sc)
    return X, v


@_jit
def _located(y, t, t_event, who, edge, h, cur, p, piece_seg, piece_acc, md, sc, out, samples, counts, rows, every):
    """A located change of contact ``who`` at t* (``edge`` its face): the step redone to t* with one
    RK4 step (frozen states) and read there, the state switched and read again, f at t* into fh[cur].
    Returns (t, rows, steps taken, diverged)."""
    m, fh, a = y.shape[0], sc.fh, piece_acc[p]
    taken = 0
    if t_event - t > TINY * h:  # else the change is at the step's start: switch without a sub-step
        _rk4(y, fh[cur], t_event - t, t, p, piece_seg, piece_acc, md, sc)
        h_taken, t, taken = t_event - t, t_event, 1
        for i in range(m):
            y[i] = sc.y_new[i]
        X, v = _shared(t, p, piece_seg, piece_acc, md, sc)
        _evaluate(y, fh[cur], v, md, sc)
        if _observe(t, h_taken, y, fh[cur], v, a, md, sc, out):
            return t, rows, taken, True
        rows = _sample(rows, every, t, X, y, fh[cur], sc, samples, counts)
    X, v = _shared(t, p, piece_seg, piece_acc, md, sc)
    sc.states[who] = (1.0 if edge > 0.0 else -1.0) if sc.states[who] == 0.0 else 0.0
    _evaluate(y, fh[cur], v, md, sc)
    if _observe(t, 0.0, y, fh[cur], v, a, md, sc, out):
        return t, rows, taken, True
    return t, _sample(rows, every, t, X, y, fh[cur], sc, samples, counts), taken, False


@_jit
def _chatter(v, md, sc, nxt):
    """Past MAX_EVENTS_PER_STEP changes located at a step's start (chattering on an edge): take the
    states the step ends in, and f there with them."""
    for c in range(sc.states.shape[0]):
        if md.contacts[c, C_GAP] > 0.0:
            sc.states[c] = sc.natural[c]
    _evaluate(sc.y_new, sc.fh[nxt], v, md, sc)


@_jit
def _corner(y, t, cur, p, prof, piece_seg, piece_acc, md, sc, out):
    """A known corner: piece p's segments and f there again (the damper's rate jumps), read at h = 0.
    Returns True where the ride diverged."""
    _piece_rails(p, prof, piece_seg, md, sc)
    _, v = _shared(t, p, piece_seg, piece_acc, md, sc)
    _evaluate(y, sc.fh[cur], v, md, sc)
    return _observe(t, 0.0, y, sc.fh[cur], v, piece_acc[p], md, sc, out)


@_jit
def ride_lane(y, prof, pieces, piece_seg, piece_acc, h_max, sample_dt, md, sc, out, samples, counts):
    """One realization over the smooth pieces [pieces[p], pieces[p+1]] (segments ``piece_seg[p]``,
    downtrack acceleration ``piece_acc[p]``), steps ≤ h_max on a grid that restarts at every corner
    and located change; a history row at every step's end and both sides of every located change
    (``sample_dt`` 0) or every ``sample_dt``. ``counts`` returns (steps, located changes, history
    rows, 1 where the history ran out of rows)."""
    m = y.shape[0]
    every_step = sample_dt <= 0.0
    rows = _start(y, prof, pieces, piece_seg, piece_acc, md, sc, out, samples, counts)
    t, next_sample = pieces[0], pieces[0] + sample_dt
    steps, events, stuck, cur = 0, 0, 0, 0  # stuck: changes in a row located at a step's very start
    diverged = rows < 0
    for p in range(pieces.shape[0] - 1):
        if diverged or (p > 0 and _corner(y, t, cur, p, prof, piece_seg, piece_acc, md, sc, out)):
            diverged = True
            break
        b_end, a = pieces[p + 1], piece_acc[p]
        restart, t_base, h, n_sub, k = True, t, 0.0, 0, 0
        while not diverged:
            if restart:  # an equally spaced grid from here to the piece's end; history from RK4
                t_base, k, restart = t, 0, False
                n_sub = math.ceil((b_end - t_base) / h_max - 1e-9)
                if n_sub < 1 or b_end - t_base <= TINY * h_max:
                    break
                h = (b_end - t_base) / n_sub
            if k >= n_sub:
                break
            t1 = b_end if k + 1 == n_sub else t_base + (k + 1) * h
            X, v = _step(y, k, cur, t, t1, p, piece_seg, piece_acc, md, sc)
            nxt = (cur + 1) % 4
            who, t_event, edge = -1, 0.0, 0.0
            if stuck < MAX_EVENTS_PER_STEP:
                t_event, who, edge = _next_event(t, t1, y, sc.y_new, p, piece_seg, md, sc)
            else:
                _chatter(v, md, sc, nxt)
            if who >= 0:
                events += 1
                t, rows, taken, diverged = _located(y, t, t_event, who, edge, h, cur, p, piece_seg, piece_acc, md, sc,
                                                    out, samples, counts, rows, every_step)  # fmt: skip
                steps += taken
                stuck = 0 if taken else stuck + 1
                restart = True
                continue
            for i in range(m):
                y[i] = sc.y_new[i]
            t, cur, k, stuck = t1, nxt, k + 1, 0
            steps += 1
            diverged = _observe(t, h, y, sc.fh[cur], v, a, md, sc, out)
            due = every_step or t >= next_sample - TINY * h_max
            rows = _sample(rows, due and not diverged, t, X, y, sc.fh[cur], sc, samples, counts)
            if due and not every_step:
                next_sample += sample_dt
    counts[0], counts[1], counts[2] = steps, events, max(rows, 0)
