"""Compiled core of the ride: eq. (33) solved for η̈ over a batch of rail realizations.

Layout. A batch has a compile-time number of lanes VL (realizations), given as the length of
the ``tag`` tuple; numba compiles one variant per VL and per number of modes k (the length of
the per-mode tuples), so every loop bound below is a constant. Every per-lane quantity is a row
of VL doubles in a flat array (``row * VL + lane``), and each physics function is one loop
over the lanes whose body is straight-line code (the slipper and mode loops unroll), which
LLVM vectorizes. What all lanes share — time, X̄(t), v(t), the quasi-steady loads, the profile
segment under each slipper — is computed once per time by ``time_info``.

Why it is written this way (docs/ride.md, "The compiled kernel"): nothing here allocates
(``_nrt=False``), helpers called inside lane loops are inlined, loops write few arrays, and there
is no fast-math: every lane performs the same IEEE operations in the same order whatever VL is,
so a realization gives the same bits alone or in an ensemble. Multiply-adds are fused explicitly
(``fma``), never left to the compiler's contraction. Sums on the critical path are formed in
two halves, the modal terms apart from the slipper forces.

The parameters come as named records (``records``): ``Sled`` (``Slippers``, ``Modes``, S⁻¹),
``Timeline``, ``Observer``, ``Observations``, ``Samples``; four slipper slots always (F1, F2,
A1, A2 of docs/design.md §3).

Rows of the work arrays:
``ws`` (5·4 rows): for slipper s, rows 5s … 5s+4 = spring, damper, total, state, rail height.
``rails`` (3·4 rows): for slipper s, rows 3s … 3s+2 = its segment's y_0, y_1 − y_0, (y_1 − y_0)/Δ.
``obs`` (20 + k+2 rows): running |F|max per slipper (0-3), |node acc.|max (4), contact time (5-8),
impacts (9-12), previous state (13-16), "look closer" flag (17), this step's bound on |node acc.|
(18), the exact max at the reference step (19) and that step's η̈ (20 …).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.ride.contact import contact_state, natural_slipper_force, slipper_force, without_sign_change
from solver.ride.fma import fma

N_SLOTS = 4  # slipper slots
# ws rows within a slipper's WS_ROWS
W_SPRING, W_DAMPER, W_TOTAL, W_STATE, W_RAIL = range(5)
WS_ROWS = 5
# obs rows
O_PEAK, O_NODE, O_CONTACT, O_IMPACTS, O_PREV, O_FLAG, O_NODE_NOW, O_NODE_REF, O_XREF = 0, 4, 5, 9, 13, 17, 18, 19, 20
OBS_ROWS = 20  # … plus k+2 rows from O_XREF on
# peak columns (4, 6, VL)
P_ABS, P_TOTAL, P_SPRING, P_DAMPER, P_TIME, P_STATE = range(6)
# node_max rows (4, VL)
N_ABS, N_SIGNED, N_INDEX, N_TIME = range(4)
# divergence kinds
DIV_NONE, DIV_SLIPPER, DIV_MODE, DIV_NONFINITE = range(4)
# rails rows within a slipper's RAIL_ROWS: y_0, y_1 − y_0, (y_1 − y_0)/Δ of its segment
R_Y0, R_DY, R_SLOPE = range(3)
RAIL_ROWS = 3
# tf entries: X̄, v, F_S, M_S, then the fraction of eq. (44) per slipper
T_X, T_V, T_FS, T_MS, T_FRAC = range(5)

# A track position within this many stations of a station belongs to the segment that starts
# there (eq. 45: x_0 ≤ X̄ < x_1), whatever the rounding of v·t/Δ.
STATION_SNAP = 1e-9

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")


@_inline
def track_state(t, vel):
    """(X̄(t), v(t)) from the speed table rows (t, v, X̄): v linear between rows, X̄ its integral."""
    n = vel.shape[0]
    if t <= vel[0, 0] or n == 1:
        return vel[0, 2] + vel[0, 1] * (t - vel[0, 0]), vel[0, 1]
    if t >= vel[n - 1, 0]:
        return vel[n - 1, 2] + vel[n - 1, 1] * (t - vel[n - 1, 0]), vel[n - 1, 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if vel[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    tau = t - vel[lo, 0]
    a = (vel[hi, 1] - vel[lo, 1]) / (vel[hi, 0] - vel[lo, 0])
    return vel[lo, 2] + vel[lo, 1] * tau + 0.5 * a * tau * tau, vel[lo, 1] + a * tau


@_inline
def _interp_row(t, table, col):
    n = table.shape[0]
    if t <= table[0, 0] or n == 1:
        return table[0, col]
    if t >= table[n - 1, 0]:
        return table[n - 1, col]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - table[lo, 0]) / (table[hi, 0] - table[lo, 0])
    return table[lo, col] + (table[hi, col] - table[lo, col]) * w


@_inline
def quasi_steady(t, loads, load_consts):
    """(F_S, M_S) of eq. (40): F_S = L − W, M_S = L(x_L−x_cg) + T(h_cg−h_T) + D(h_D−h_cg).

    ``loads`` rows are (t, T, D, L, x_L); ``load_consts`` = (W, h_T, h_D, h_cg, x_cg).
    """
    T = _interp_row(t, loads, 1)
    D = _interp_row(t, loads, 2)
    L = _interp_row(t, loads, 3)
    xL = _interp_row(t, loads, 4)
    W, hT, hD, hcg, xcg = load_consts[0], load_consts[1], load_consts[2], load_consts[3], load_consts[4]
    return L - W, L * (xL - xcg) + T * (hcg - hT) + D * (hD - hcg)


@_inline
def time_info(t, timeline, offsets, n_stations, seg, tf, ti):
    """What every lane shares at time t, into ``tf`` (T_*) and ``ti`` (segment per slipper).

    ``seg[s] ≥ 0`` fixes slipper s's segment (the converged integrator, inside one smooth piece).
    """
    X, v = track_state(t, timeline.velocity)
    f_s, m_s = quasi_steady(t, timeline.loads, timeline.load_consts)
    inv_spacing = timeline.inv_spacing
    tf[T_X], tf[T_V], tf[T_FS], tf[T_MS] = X, v, f_s, m_s
    for s in range(N_SLOTS):
        pos = (X + offsets[s]) * inv_spacing
        if seg[s] >= 0:
            i = seg[s]
        else:
            i = math.floor(pos)
            if pos - i > 1.0 - STATION_SNAP:
                i += 1
            i = min(max(i, 0), n_stations - 2)
        ti[s] = i
        tf[T_FRAC + s] = pos - i


@_inline
def shared_values(tf):
    """The ``shared`` tuple of ``evaluate`` from ``time_info``'s ``tf``: (v, F_S, M_S, fractions)."""
    return (tf[T_V], tf[T_FS], tf[T_MS], tf[T_FRAC], tf[T_FRAC + 1], tf[T_FRAC + 2], tf[T_FRAC + 3])


@_inline
def fill_rails(prof, tracks, ti, inv_spacing, rails, tag):
    """The rail under each slipper's segment (eq. 44) for every lane: ``fill_segment_rails``."""
    for s in range(N_SLOTS):
        fill_segment_rails(prof, tracks[s], ti[s], s, inv_spacing, rails, tag)


@_inline
def fill_segment_rails(prof, track, i, s, inv_spacing, rails, tag):
    """Rows R_Y0, R_DY, R_SLOPE of slipper (or 3-D contact) s: y_0, y_1 − y_0 and (y_1 − y_0)/Δ at stations i, i+1
    of ``track``, for every lane (``prof`` is (tracks, stations, VL)). Worked out once per segment
    rather than at every evaluation (twice a step, ten steps a segment in SLEDYNE mode)."""
    VL = len(tag)
    p0 = prof[track, i]
    p1 = prof[track, i + 1]
    for b in range(VL):
        dy = p1[b] - p0[b]
        rails[(RAIL_ROWS * s + R_Y0) * VL + b] = p0[b]
        rails[(RAIL_ROWS * s + R_DY) * VL + b] = dy
        rails[(RAIL_ROWS * s + R_SLOPE) * VL + b] = dy * inv_spacing


@_jit
def profile_lanes(heights, real, prof):
    """prof[track, station, lane] = heights[real[lane], track, station]: a batch's realizations with
    the lanes innermost, as the kernel reads them (compiled, so the threads that cut their batches
    share no lock)."""
    for tr in range(heights.shape[1]):
        for i in range(heights.shape[2]):
            for b in range(real.shape[0]):  # written in order; read as one stream per lane
                prof[tr, i, b] = heights[real[b], tr, i]


@_inline
def fill_moved_rails(prof, tracks, ti, inv_spacing, last, rails, tag):
    """``fill_rails`` for the slippers whose segment is not the one ``last`` says the rails hold
    (a slipper stays on a segment for 1/Δ-th of the steps: ten in SLEDYNE mode); updates ``last``."""
    for s in range(N_SLOTS):
        if ti[s] != last[s]:
            last[s] = ti[s]
            fill_segment_rails(prof, tracks[s], ti[s], s, inv_spacing, rails, tag)


# Three entries, not one with ``frozen`` and ``full`` flags: numba inlines a call's whole body, every
# branch of it, before it knows the flags are constants, so each flag doubled the code compiled at
# every call site (a third of a kernel's compile time, which is most of the test suite's).


@_inline
def evaluate(y, f, rails, ws, states, tag, shared, sled):
    """f = dy/dt for every lane, y = (η, η̇): eqs. (16)-(19), (33), (40), with the contact states
    decided from r, and each slipper's spring, damper, total, state and rail height stored in ``ws``
    (the observer's).

    ``shared`` = (v, F_S, M_S, then eq. (44)'s fraction per slipper), common to the lanes
    (``shared_values``). The common case (no sign option) runs a loop without branches, which
    vectorizes; the sign option runs ``_evaluate_general``.
    """
    if sled.no_sign_change:
        _evaluate_general(y, f, rails, ws, states, tag, shared, sled, False)
    else:
        _evaluate_natural(y, f, rails, ws, states, tag, shared, sled, True)


@_inline
def evaluate_predicted(y, f, rails, ws, states, tag, shared, sled):
    """``evaluate`` at a predicted or intermediate state: the same f, and ``ws`` left as it is where
    the natural path runs (nothing observes that state)."""
    if sled.no_sign_change:
        _evaluate_general(y, f, rails, ws, states, tag, shared, sled, False)
    else:
        _evaluate_natural(y, f, rails, ws, states, tag, shared, sled, False)


@_inline
def evaluate_frozen(y, f, rails, ws, states, tag, shared, sled):
    """``evaluate`` with the contact states taken from ``states`` instead of decided from r (the
    converged integrator between located contact changes); ``ws`` is stored."""
    _evaluate_general(y, f, rails, ws, states, tag, shared, sled, True)


@_inline
def rail_at(rails, s, b, VL, frac, v):
    """Slipper s's rail height Y_s = y_0 + (y_1 − y_0)·frac (eq. 44) and the slope term v·Y'_s of
    its damper rate, lane b, from its segment's rows (``fill_rails``)."""
    a = rails[(RAIL_ROWS * s + R_Y0) * VL + b]
    dy = rails[(RAIL_ROWS * s + R_DY) * VL + b]
    return fma(dy, frac, a), v * rails[(RAIL_ROWS * s + R_SLOPE) * VL + b]


@_inline
def rails_lane(rails, b, VL, shared):
    """(rail heights, slope terms) under the four slippers for lane b (``rail_at``)."""
    v, _, _, fr_0, fr_1, fr_2, fr_3 = shared
    r0, s0 = rail_at(rails, 0, b, VL, fr_0, v)
    r1, s1 = rail_at(rails, 1, b, VL, fr_1, v)
    r2, s2 = rail_at(rails, 2, b, VL, fr_2, v)
    r3, s3 = rail_at(rails, 3, b, VL, fr_3, v)
    return (r0, r1, r2, r3), (s0, s1, s2, s3)


@_inline
def _accelerations(y, f, b, VL, sf0, sf1, shared, modes, sinv):
    """M η̈ = (F1, F2, G − Cq̇ − Kq) by the Schur complement of the diagonal elastic block:
    g = D⁻¹f_e, a_r = S⁻¹(f_r − Bg), a_e = g − D⁻¹Bᵀa_r — O(k), not O(k²). Writes f for lane b.

    ``sf0``, ``sf1`` are ΣF_s and Σℓ_sF_s; F1 = F_S + ΣF_s, F2 = M_S + Σℓ_sF_s (eq. 40). The
    evaluation's critical path runs through the slipper forces, so (f_r − Bg) is summed as
    (F_S − Bg) + ΣF_s, with Bg in two interleaved partial sums: the k modal terms are ready before
    the slippers' and add only one addition to the path."""
    wq, cq, gq, b0, b1, w0, w1 = modes.omega_sq, modes.damping, modes.gravity, modes.b0, modes.b1, modes.w0, modes.w1
    k = len(wq)
    n = k + 2
    bg0a = bg0b = bg1a = bg1b = 0.0
    for j in range(k):  # g_j = D⁻¹f_e = G_j/M_jj − 2ξ_jω_j q̇_j − ω_j² q_j
        ge = fma(-wq[j], y[(2 + j) * VL + b], fma(-cq[j], y[(n + 2 + j) * VL + b], gq[j]))
        f[(n + 2 + j) * VL + b] = ge
        if j % 2 == 0:
            bg0a = fma(b0[j], ge, bg0a)
            bg1a = fma(b1[j], ge, bg1a)
        else:
            bg0b = fma(b0[j], ge, bg0b)
            bg1b = fma(b1[j], ge, bg1b)
    fr0 = (shared[1] - (bg0a + bg0b)) + sf0
    fr1 = (shared[2] - (bg1a + bg1b)) + sf1
    az = fma(sinv[0], fr0, sinv[1] * fr1)
    ath = fma(sinv[2], fr0, sinv[3] * fr1)
    f[n * VL + b] = az
    f[(n + 1) * VL + b] = ath
    for j in range(k):
        f[(n + 2 + j) * VL + b] = fma(-w1[j], ath, fma(-w0[j], az, f[(n + 2 + j) * VL + b]))
    for i in range(n):
        f[i * VL + b] = y[(n + i) * VL + b]


@_inline
def _evaluate_lane(y, f, rails, ws, states, b, VL, shared, sled, full, frozen, no_sign_change):
    """f = dy/dt of lane b: eqs. (16)-(19), (33), (40). The contact states are r's, or taken from
    ``states`` when ``frozen``; ``no_sign_change`` is docs/design.md §5's option. When ``full``, each
    slipper's spring, damper, total, state and rail height go into ``ws`` (the observer's and the
    recorder's; the evaluations inside a step need none of them)."""
    slip = sled.slippers
    lev, kst, cst, gap = slip.lever, slip.stiffness, slip.damping, slip.half_gap
    n = len(sled.modes.omega_sq) + 2
    rail, slope = rails_lane(rails, b, VL, shared)
    z, th, zd, thd = y[b], y[VL + b], y[n * VL + b], y[(n + 1) * VL + b]
    sa0 = sb0 = sa1 = sb1 = 0.0  # ΣF_s and Σℓ_sF_s, F1-F2 and A1-A2 apart: a shorter chain
    for s in range(N_SLOTS):
        r = fma(lev[s], th, z) - rail[s]
        rate = fma(lev[s], thd, zd) - slope[s]
        if frozen or no_sign_change:
            st = states[s * VL + b] if frozen else contact_state(r, gap[s])
            sp, dm, tot = slipper_force(r, rate, kst[s], cst[s], gap[s], st)
            if no_sign_change:
                lim = without_sign_change(sp, tot)
                dm = sp - lim
                tot = lim
        else:  # the state r decides, as SLEDYNE did: the same forces by a shorter path
            sp, dm, tot, st = natural_slipper_force(r, rate, kst[s], cst[s], gap[s])
        if full:
            ws[(WS_ROWS * s + W_SPRING) * VL + b] = sp
            ws[(WS_ROWS * s + W_DAMPER) * VL + b] = dm
            ws[(WS_ROWS * s + W_STATE) * VL + b] = st
            ws[(WS_ROWS * s + W_RAIL) * VL + b] = rail[s]
            ws[(WS_ROWS * s + W_TOTAL) * VL + b] = tot
        if s < 2:
            sa0 += tot
            sa1 = fma(lev[s], tot, sa1)
        else:
            sb0 += tot
            sb1 = fma(lev[s], tot, sb1)
    _accelerations(y, f, b, VL, sa0 + sb0, sa1 + sb1, shared, sled.modes, sled.sinv)


@_inline
def _evaluate_natural(y, f, rails, ws, states, tag, shared, sled, full):
    VL = len(tag)
    for b in range(VL):
        _evaluate_lane(y, f, rails, ws, states, b, VL, shared, sled, full, False, False)


@_jit
def _evaluate_general(y, f, rails, ws, states, tag, shared, sled, frozen):
    """``evaluate`` with frozen contact states and/or the sign option (same operations otherwise)."""
    VL = len(tag)
    no_sign_change = sled.no_sign_change
    for b in range(VL):
        _evaluate_lane(y, f, rails, ws, states, b, VL, shared, sled, True, frozen, no_sign_change)


@_inline
def observe_lanes(t, h, y, f, ws, tag, observer, out):
    """Vector pass of the observer: counts, and a flag for lanes that need a closer look.

    A lane is flagged when a slipper force beats its peak, when a cheap bound on every mass
    point's acceleration could beat the largest one so far, when an acceleration is not finite,
    or when a slipper deflection or a modal displacement (|q_j|·max_i|φ_ij|) exceeds ``bound``.
    ``observer.node_bound`` (``driver.node_bounds``): every row A_i of the node matrix, signed,
    lies in the box c ± d, so |A_i·x| ≤ |c·x| + d·|x|. The bound on max_i|A_i·η̈| is the smaller
    of that at x = η̈ and of max_i|A_i·η̈_ref| plus it at x = η̈ − η̈_ref, with η̈_ref the last step
    where the exact max was taken (how often that leaves the exact products to do: docs/ride.md).
    Returns whether any lane is flagged.
    """
    VL = len(tag)
    obs, invk, bound = out.obs, observer.inv_stiffness, observer.bound
    largest, centre, half_width = (
        observer.node_bound.largest,
        observer.node_bound.centre,
        observer.node_bound.half_width,
    )
    n = len(largest)
    counting = (h > 0.0) * 1.0
    flagged = 0
    for b in range(VL):
        dot = spread = dot_step = spread_step = 0.0
        for j in range(n):
            fj = f[(n + j) * VL + b]
            dj = fj - obs[(O_XREF + j) * VL + b]
            dot += centre[j] * fj
            spread += half_width[j] * abs(fj)
            dot_step += centre[j] * dj
            spread_step += half_width[j] * abs(dj)
        plain = abs(dot) + spread
        est = obs[O_NODE_REF * VL + b] + (abs(dot_step) + spread_step)
        est = plain if plain < est else est  # both bound max_i|A_i·η̈|: the tighter one
        worst = 0.0
        for s in range(N_SLOTS):
            d = abs(ws[(WS_ROWS * s + W_SPRING) * VL + b]) * invk[s]
            worst = d if d > worst else worst
        for j in range(2, n):
            d = abs(y[j * VL + b]) * largest[j]
            worst = d if d > worst else worst
        obs[O_NODE_NOW * VL + b] = est
        # comparisons combined as masks and turned into numbers by selects: a product of a
        # comparison costs five conversion instructions a lane in vector code
        look = not (est <= obs[O_NODE * VL + b])  # also when an η̈_j is not finite: est is not
        look |= not (worst <= bound)
        for s in range(N_SLOTS):
            tot = ws[(WS_ROWS * s + W_TOTAL) * VL + b]
            st = abs(ws[(WS_ROWS * s + W_STATE) * VL + b])  # 1 in contact, 0 in the gap
            look |= abs(tot) > obs[(O_PEAK + s) * VL + b]
            obs[(O_CONTACT + s) * VL + b] += counting * h * st
            new_contact = ws[(WS_ROWS * s + W_STATE) * VL + b] != obs[(O_PREV + s) * VL + b]
            obs[(O_IMPACTS + s) * VL + b] += counting * (st if new_contact else 0.0)
            obs[(O_PREV + s) * VL + b] = ws[(WS_ROWS * s + W_STATE) * VL + b]
        flag = 1.0 if look else 0.0
        obs[O_FLAG * VL + b] = flag
        flagged += look
    return flagged > 0


@_inline
def _abs_max(x, N):
    """max_i |x_i| (0 for N = 0) without a branch per element: four running maxima side by side
    (independent, so they overlap), then the largest of them. The order does not change a max."""
    m0 = m1 = m2 = m3 = 0.0
    i = 0
    while i + 4 <= N:
        a0, a1, a2, a3 = abs(x[i]), abs(x[i + 1]), abs(x[i + 2]), abs(x[i + 3])
        m0 = a0 if a0 > m0 else m0
        m1 = a1 if a1 > m1 else m1
        m2 = a2 if a2 > m2 else m2
        m3 = a3 if a3 > m3 else m3
        i += 4
    while i < N:
        a0 = abs(x[i])
        m0 = a0 if a0 > m0 else m0
        i += 1
    m0 = m1 if m1 > m0 else m0
    m2 = m3 if m3 > m2 else m2
    return m2 if m2 > m0 else m0


@_inline
def _node_accelerations(nodes_t, f, b, VL, nacc, node_bound):
    """nacc_i = A_i·η̈ of lane b at every mass point; returns max_i |nacc_i|. ``node_bound`` only
    gives the compile-time k+2, so the inner loop unrolls."""
    n, N = len(node_bound.largest), nodes_t.shape[1]
    for i in range(N):  # vectorized over the mass points; the k+2 terms unroll
        a = 0.0
        for j in range(n):
            a += nodes_t[j, i] * f[(n + j) * VL + b]
        nacc[i] = a
    return _abs_max(nacc, N)


@_inline
def observe_slow_inline(t, y, f, ws, tag, observer, out):
    """Scalar pass for flagged lanes: Table 2's peaks with η̈, the largest node acceleration,
    divergence. The observer's node matrix is transposed ((k+2) × N) and ``nacc`` an N-scratch,
    so the N accelerations of a lane are computed mass points innermost (vectorized). Returns the
    number of lanes that diverged now."""
    VL = len(tag)
    obs, peak, peak_acc, node_max, status, div = out.obs, out.peak, out.peak_acc, out.node_max, out.status, out.div
    invk, bound, node_bound = observer.inv_stiffness, observer.bound, observer.node_bound
    nodes_t, nacc = observer.nodes, observer.nacc
    largest = node_bound.largest
    n = len(largest)
    fresh = 0
    for b in range(VL):
        if obs[O_FLAG * VL + b] == 0.0 or status[b] != 0:
            continue
        acc = 0.0
        for j in range(n):
            acc += abs(f[(n + j) * VL + b])
        kind, where, value = DIV_NONE, 0, 0.0
        if not acc < np.inf:
            kind, value = DIV_NONFINITE, acc
        else:
            for s in range(N_SLOTS):
                d = abs(ws[(WS_ROWS * s + W_SPRING) * VL + b]) * invk[s]
                if not d <= bound:
                    kind, where, value = DIV_SLIPPER, s, d
                    break
            if kind == DIV_NONE:
                for j in range(2, n):
                    d = abs(y[j * VL + b]) * largest[j]
                    if not d <= bound:
                        kind, where, value = DIV_MODE, j - 2, d
                        break
        if kind != DIV_NONE:
            status[b] = 1
            div[0, b], div[1, b], div[2, b], div[3, b] = t, kind, where, value
            fresh += 1
            continue
        for s in range(N_SLOTS):
            tot = ws[(WS_ROWS * s + W_TOTAL) * VL + b]
            if abs(tot) > obs[(O_PEAK + s) * VL + b]:
                obs[(O_PEAK + s) * VL + b] = abs(tot)
                peak[s, P_ABS, b] = abs(tot)
                peak[s, P_TOTAL, b] = tot
                peak[s, P_SPRING, b] = ws[(WS_ROWS * s + W_SPRING) * VL + b]
                peak[s, P_DAMPER, b] = ws[(WS_ROWS * s + W_DAMPER) * VL + b]
                peak[s, P_TIME, b] = t
                peak[s, P_STATE, b] = ws[(WS_ROWS * s + W_STATE) * VL + b]
                for j in range(n):
                    peak_acc[s, j, b] = f[(n + j) * VL + b]
        if obs[O_NODE_NOW * VL + b] > obs[O_NODE * VL + b]:
            best = _node_accelerations(nodes_t, f, b, VL, nacc, node_bound)
            if best > node_max[N_ABS, b]:
                where = 0
                while abs(nacc[where]) != best:  # the first mass point with it
                    where += 1
                node_max[N_ABS, b] = best
                node_max[N_SIGNED, b] = nacc[where]
                node_max[N_INDEX, b] = where
                node_max[N_TIME, b] = t
            obs[O_NODE * VL + b] = node_max[N_ABS, b]
            obs[O_NODE_REF * VL + b] = best
            for j in range(n):
                obs[(O_XREF + j) * VL + b] = f[(n + j) * VL + b]
    return fresh


@_jit
def observe_slow(t, y, f, ws, tag, observer, out):
    """``observe_slow_inline`` as a call: where it is entered seldom (the first step, the converged
    integrator), a call costs less compile time than another inlined copy."""
    return observe_slow_inline(t, y, f, ws, tag, observer, out)


@_jit
def record(row, t, X, y, f, ws, tag, samples):
    """One history sample: (t, X̄), (η, η̇, η̈), per slipper (spring, damper, total, state, rail)."""
    hist_t, hist_y, hist_s = samples.t, samples.y, samples.slippers
    VL = len(tag)
    n2 = y.shape[0] // VL
    n = n2 // 2
    hist_t[row, 0] = t
    hist_t[row, 1] = X
    for i in range(n2):
        for b in range(VL):
            hist_y[row, i, b] = y[i * VL + b]
    for i in range(n):
        for b in range(VL):
            hist_y[row, n2 + i, b] = f[(n + i) * VL + b]
    for s in range(hist_s.shape[1]):
        for c in range(WS_ROWS):
            for b in range(VL):
                hist_s[row, s, c, b] = ws[(WS_ROWS * s + c) * VL + b]
