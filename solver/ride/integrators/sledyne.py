"""SLEDYNE's integrator (thesis §III): AB4 predictor, AM4 corrector (PECE), started by RK4.

The 2(k+2) first-order equations y = (η, η̇), y' = (η̇, η̈(t, y)) are advanced with a fixed step
h = Δ / (10 v): ten steps per profile station (thesis §IV). The first three steps are classical
RK4; from then on, with f_n = y'(t_n, y_n):

    P   y* = y_n + h/24 (55 f_n − 59 f_{n−1} + 37 f_{n−2} − 9 f_{n−3})      (Adams–Bashforth 4)
    E   f* = y'(t_{n+1}, y*)
    C   y_{n+1} = y_n + h/24 (9 f* + 19 f_n − 5 f_{n−1} + f_{n−2})         (Adams–Moulton 4)
    E   f_{n+1} = y'(t_{n+1}, y_{n+1})

The contact states are decided from r at every evaluation, as SLEDYNE did; the gap's corners
are not located (the ``converged`` integrator does that). Stable for h·|λ|max ≤ 0.92
(``equations.PECE_STABILITY_LIMIT``). This module only advances the state; after every step it
hands the state to the driver's observer (``kernel.observe_*``: peaks, counts, divergence) and,
every ``every`` steps, its recorder (decimated histories).
"""

from __future__ import annotations

import threading

import numpy as np
from numba import njit

from solver.ride.buffers import private_zeros
from solver.ride.fma import fma
from solver.ride.kernel import (
    N_SLOTS,
    RAIL_ROWS,
    T_FRAC,
    T_X,
    evaluate,
    fill_moved_rails,
    fill_rails,
    observe_lanes,
    observe_slow,
    observe_slow_inline,
    record,
    shared_values,
    time_info,
)

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")


@_inline
def predict(p, y, f0, f1, f2, f3, c):
    """AB4: p = y + c (55 f_n − 59 f_{n−1} + 37 f_{n−2} − 9 f_{n−3}), c = h/24 (multiply-adds fused)."""
    for i in range(p.shape[0]):
        p[i] = fma(c, fma(-9.0, f3[i], fma(37.0, f2[i], fma(-59.0, f1[i], 55.0 * f0[i]))), y[i])


@_inline
def correct(y, fp, f0, f1, f2, c):
    """AM4: y ← y + c (9 f* + 19 f_n − 5 f_{n−1} + f_{n−2}), c = h/24 (multiply-adds fused)."""
    for i in range(y.shape[0]):
        y[i] = fma(c, fma(-5.0, f1[i], fma(19.0, f0[i], 9.0 * fp[i])) + f2[i], y[i])


@_inline
def rk4_stage(p, y, k, a):
    for i in range(p.shape[0]):
        p[i] = y[i] + a * k[i]


@_inline
def rk4_combine(y, k1, k2, k3, k4, h):
    for i in range(y.shape[0]):
        y[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def scratch(n2: int, VL: int) -> tuple:
    """Work arrays of ``ride_batch`` (the compiled loop allocates nothing), each on cache lines of
    its own: batches run in threads, and these are written every step (``buffers``)."""
    flat = n2 * VL
    seg = private_zeros(N_SLOTS, dtype=np.int64)
    seg[:] = -1  # look every segment up
    return (
        private_zeros((4, flat)),  # fh: f_n, f_{n−1}, … as a ring indexed by step % 4
        private_zeros(flat),  # yp
        private_zeros(flat),  # fp
        private_zeros(flat),  # k2
        private_zeros(flat),  # k3
        private_zeros(flat),  # k4
        private_zeros(RAIL_ROWS * N_SLOTS * VL),  # rails
        private_zeros(5 * N_SLOTS * VL),  # ws
        private_zeros(N_SLOTS * VL),  # modes (unused here: contact states are not frozen)
        private_zeros(4 + N_SLOTS),  # tf
        private_zeros(N_SLOTS, dtype=np.int64),  # ti
        seg,
        private_zeros(N_SLOTS, dtype=np.int64),  # last: the segments the rails hold
    )


@_jit
def _rk4_start(y, fn, yp, k2, k3, k4, rails, ws, modes, tf, ti, seg, tag, t, h, prof, vel, loads, load_consts,
               inv_spacing, slip, modal, sinv, no_sign_change):  # fmt: skip
    """One classical RK4 step from t to t + h (y in place); returns the shared values at t + h."""
    tracks, offsets = slip[5], slip[6]
    n_st = prof.shape[1]
    time_info(t + 0.5 * h, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti)
    fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
    sh = shared_values(tf)
    rk4_stage(yp, y, fn, 0.5 * h)
    evaluate(yp, k2, rails, ws, modes, tag, sh, slip, modal, sinv, False, False, no_sign_change)
    rk4_stage(yp, y, k2, 0.5 * h)
    evaluate(yp, k3, rails, ws, modes, tag, sh, slip, modal, sinv, False, False, no_sign_change)
    time_info(t + h, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti)
    fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
    sh = shared_values(tf)
    rk4_stage(yp, y, k3, h)
    evaluate(yp, k4, rails, ws, modes, tag, sh, slip, modal, sinv, False, False, no_sign_change)
    rk4_combine(y, fn, k2, k3, k4, h)
    return sh


@_jit
def _fill_schedule(t0, h, vel, loads, load_consts, inv_spacing, offsets, n_stations, seg, tf, ti):
    for step in range(tf.shape[0]):
        time_info(t0 + step * h, vel, loads, load_consts, offsets, inv_spacing, n_stations, seg, tf[step], ti[step])


_schedules = threading.local()  # each calling thread's schedule arrays, kept for its next ride


def _schedule_arrays(rows: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows × 8, rows × 4) arrays for ``step_schedule``, reused from this thread's last ride when
    they are large enough: a fresh 4.6 MB pair cost ~2 ms of page faults, a quarter of a single ride.
    Safe because a thread's ride is over before it starts the next; the largest stays allocated."""
    tf, ti = getattr(_schedules, "arrays", (None, None))
    if tf is None or tf.shape[0] < rows:
        tf = np.empty((rows, T_FRAC + N_SLOTS))
        ti = np.empty((rows, N_SLOTS), dtype=np.int64)
        _schedules.arrays = (tf, ti)
    return tf[:rows], ti[:rows]


def step_schedule(problem) -> tuple[np.ndarray, np.ndarray]:
    """``time_info`` at every step time t0 + step·h: what all lanes of all batches share, worked out
    once per ride instead of once per batch and step. (n_steps + 1) rows of ``tf`` and of ``ti``,
    96 bytes a step (4.6 MB for the thesis ride); read-only in the batches' threads."""
    K = problem.inputs
    tf, ti = _schedule_arrays(problem.n_steps + 1)
    seg = np.full(N_SLOTS, -1, dtype=np.int64)  # look every segment up
    _fill_schedule(problem.t0, problem.h, K.vel, K.loads, K.load_consts, problem.inv_spacing, K.slip[6],
                   problem.profile.n_stations, seg, tf, ti)  # fmt: skip
    return tf, ti


@_jit
def ride_batch(y, fh, yp, fp, k2, k3, k4, rails, ws, modes, tf, ti, seg, last, tag, t0, h, n_steps, prof, vel,
               loads, load_consts, inv_spacing, slip, modal, sinv, no_sign_change, nodes, nacc, node_bound, bound,
               obs, peak, peak_acc, node_max, status, div, every, hist_t, hist_y, hist_s, sched_f, sched_i):  # fmt: skip
    """Integrate every lane of ``y`` (2n·VL, lanes innermost) over ``n_steps`` steps of ``h``.

    ``sched_f``, ``sched_i``: the shared values at every step (``step_schedule``).
    Returns the number of steps taken (fewer when every lane diverged).
    """
    VL = len(tag)
    last[:] = -1  # the segments the rails hold (none yet): fill_moved_rails
    tracks, offsets = slip[5], slip[6]
    n_st = prof.shape[1]
    n_diverged = 0

    def at(t):
        time_info(t, vel, loads, load_consts, offsets, inv_spacing, n_st, seg, tf, ti)
        fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
        return shared_values(tf)

    sh = at(t0)
    evaluate(y, fh[0], rails, ws, modes, tag, sh, slip, modal, sinv, False, True, no_sign_change)
    observe_lanes(t0, 0.0, y, fh[0], ws, obs, tag, slip, node_bound, bound)
    n_diverged += observe_slow(t0, y, fh[0], ws, obs, tag, slip[4], nodes, nacc, node_bound, bound, peak, peak_acc,
                               node_max, status, div)  # fmt: skip
    if every > 0:
        record(0, t0, tf[T_X], y, fh[0], ws, tag, hist_t, hist_y, hist_s)
    c = h / 24.0
    for step in range(1, n_steps + 1):
        t = t0 + (step - 1) * h
        t1 = t0 + step * h
        fn = fh[(step - 1) % 4]
        fnew = fh[step % 4]
        if step <= 3:  # classical RK4 start (a call: three steps a ride, and a smaller loop to compile)
            sh = _rk4_start(y, fn, yp, k2, k3, k4, rails, ws, modes, tf, ti, seg, tag, t, h, prof, vel, loads,
                            load_consts, inv_spacing, slip, modal, sinv, no_sign_change)  # fmt: skip
            X1 = tf[T_X]
        else:
            fill_moved_rails(prof, tracks, sched_i[step], inv_spacing, last, rails, tag)
            sh = shared_values(sched_f[step])
            X1 = sched_f[step, T_X]
            predict(yp, y, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], fh[(step - 4) % 4], c)
            evaluate(yp, fp, rails, ws, modes, tag, sh, slip, modal, sinv, False, False, no_sign_change)
            correct(y, fp, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], c)
        evaluate(y, fnew, rails, ws, modes, tag, sh, slip, modal, sinv, False, True, no_sign_change)
        if observe_lanes(t1, h, y, fnew, ws, obs, tag, slip, node_bound, bound):
            n_diverged += observe_slow_inline(t1, y, fnew, ws, obs, tag, slip[4], nodes, nacc, node_bound, bound, peak,
                                       peak_acc, node_max, status, div)  # fmt: skip
        if n_diverged == VL:
            return step
        if every > 0 and step % every == 0:
            record(step // every, t1, X1, y, fnew, ws, tag, hist_t, hist_y, hist_s)
    return n_steps


def integrate(problem, run_lanes, seeds):
    """The driver's entry: SLEDYNE mode over every lane batch."""
    from solver.ride.driver import assemble
    from solver.ride.results import IntegrationReport

    K = problem.inputs
    every = problem.history_every
    n_samples = problem.n_steps // every + 1 if every > 0 else 0

    sched = step_schedule(problem)

    def chunk(batch):
        n2, VL = 2 * problem.kernel_system.n_dof, batch.lanes
        out = batch.outputs(n_samples)
        steps = ride_batch(batch.y, *scratch(n2, VL), batch.tag, problem.t0, problem.h, problem.n_steps,
                           batch.profile, K.vel, K.loads, K.load_consts, problem.inv_spacing, K.slip, K.modal,
                           K.sinv, K.no_sign_change, K.nodes, private_zeros(K.nodes.shape[1]), K.node_bound, problem.bound, out.obs, out.peak, out.peak_acc,
                           out.node_max, out.status, out.div, every, out.hist_t, out.hist_y, out.hist_s, *sched)  # fmt: skip
        out.rows = steps // every + 1 if every > 0 else 0
        return out

    report = IntegrationReport(
        method="sledyne",
        step=problem.h,
        n_steps=problem.n_steps,
        steps_per_station=problem.steps_per_station,
        integrated_time=problem.n_steps * problem.h,
    )
    return assemble(problem, run_lanes(chunk), report, seeds)
