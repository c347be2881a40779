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
hands the state to the kernel's observer (``kernel.observe_*``: peaks, counts, divergence) and,
every ``every`` steps, its recorder (decimated histories).
"""

from __future__ import annotations

import threading
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from solver.ride.fma import fma
from solver.ride.kernel import (
    N_SLOTS,
    T_FRAC,
    T_X,
    evaluate,
    evaluate_predicted,
    fill_moved_rails,
    fill_rails,
    observe_lanes,
    observe_slow,
    observe_slow_inline,
    record,
    shared_values,
    time_info,
)
from solver.ride.problem import IntegratorOptions, LaneBatch, LaneOutputs, RideProblem, assemble
from solver.ride.records import Stepper, Work
from solver.ride.results import IntegrationReport

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")


class SledyneOptions(IntegratorOptions):
    """SLEDYNE's fixed step: h = Δ / (steps_per_station · v_max)."""

    method: Literal["sledyne"] = "sledyne"
    steps_per_station: float = Field(10.0, gt=0, allow_inf_nan=False, description="10 in the thesis: h = Δ / (10 v)")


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


@_jit
def _rk4_start(y, fn, stepper, work, tag, t, h, prof, sled, timeline):
    """One classical RK4 step from t to t + h (y in place); returns the shared values at t + h.

    Its three stages (at t + h/2, t + h/2, t + h) are one loop, so that the evaluation is inlined
    once instead of three times (compile time, not speed: this runs three steps a ride)."""
    yp = stepper.yp
    rails, ws, states, tf, ti, seg = work.rails, work.ws, work.states, work.tf, work.ti, work.seg
    tracks, offsets = sled.slippers.track, sled.slippers.offset
    inv_spacing = timeline.inv_spacing
    n_st = prof.shape[1]
    slopes = (fn, stepper.k2, stepper.k3)  # k1 = f(t, y), then the stages' k2, k3
    stage_out = (stepper.k2, stepper.k3, stepper.k4)
    for stage in range(3):
        a = 0.5 * h if stage < 2 else h
        if stage != 1:  # the second stage is at the first one's time
            time_info(t + a, timeline, offsets, n_st, seg, tf, ti)
            fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
        sh = shared_values(tf)
        rk4_stage(yp, y, slopes[stage], a)
        evaluate_predicted(yp, stage_out[stage], rails, ws, states, tag, sh, sled)
    rk4_combine(y, fn, stepper.k2, stepper.k3, stepper.k4, h)
    return sh


@_jit
def _fill_schedule(t0, h, timeline, offsets, n_stations, seg, tf, ti):
    for step in range(tf.shape[0]):
        time_info(t0 + step * h, timeline, offsets, n_stations, seg, tf[step], ti[step])


_schedules = threading.local()  # each calling thread's schedule arrays, kept for its next ride


def _schedule_arrays(rows: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows × 8, rows × 4) arrays for ``step_schedule``, reused from this thread's last ride when
    they are large enough (fresh ones cost their page faults: docs/ride.md). Safe because a
    thread's ride is over before it starts the next; the largest stays allocated."""
    tf, ti = getattr(_schedules, "arrays", (None, None))
    if tf is None or tf.shape[0] < rows:
        tf = np.empty((rows, T_FRAC + N_SLOTS))
        ti = np.empty((rows, N_SLOTS), dtype=np.int64)
        _schedules.arrays = (tf, ti)
    return tf[:rows], ti[:rows]


def step_schedule(problem: RideProblem) -> tuple[np.ndarray, np.ndarray]:
    """``time_info`` at every step time t0 + step·h: what all lanes of all batches share, worked out
    once per ride instead of once per batch and step. (n_steps + 1) rows of ``tf`` and of ``ti``;
    read-only in the batches' threads."""
    K = problem.inputs
    tf, ti = _schedule_arrays(problem.n_steps + 1)
    seg = np.full(N_SLOTS, -1, dtype=np.int64)  # look every segment up
    _fill_schedule(problem.t0, problem.h, K.timeline, K.sled.slippers.offset, problem.profile.n_stations, seg, tf, ti)
    return tf, ti


@_jit
def ride_batch(y, prof, tag, t0, h, n_steps, every, sled, timeline, observer, work, stepper, out, samples, schedule):
    """Integrate every lane of ``y`` (2n·VL, lanes innermost) over ``n_steps`` steps of ``h``,
    observing every step into ``out`` and recording every ``every``-th into ``samples``.

    ``schedule``: the shared values at every step (``step_schedule``).
    Returns the number of steps taken (fewer when every lane diverged).
    """
    VL = len(tag)
    fh, yp, fp = stepper.fh, stepper.yp, stepper.fp
    rails, ws, states, tf, ti, seg, last = work.rails, work.ws, work.states, work.tf, work.ti, work.seg, work.last
    sched_f, sched_i = schedule
    last[:] = -1  # the segments the rails hold (none yet): fill_moved_rails
    tracks, offsets = sled.slippers.track, sled.slippers.offset
    inv_spacing = timeline.inv_spacing
    n_st = prof.shape[1]
    n_diverged = 0

    def at(t):
        time_info(t, timeline, offsets, n_st, seg, tf, ti)
        fill_rails(prof, tracks, ti, inv_spacing, rails, tag)
        return shared_values(tf)

    sh = at(t0)
    evaluate(y, fh[0], rails, ws, states, tag, sh, sled)
    observe_lanes(t0, 0.0, y, fh[0], ws, tag, observer, out)
    n_diverged += observe_slow(t0, y, fh[0], ws, tag, observer, out)
    if every > 0:
        record(0, t0, tf[T_X], y, fh[0], ws, tag, samples)
    c = h / 24.0
    for step in range(1, n_steps + 1):
        t = t0 + (step - 1) * h
        t1 = t0 + step * h
        fn = fh[(step - 1) % 4]
        fnew = fh[step % 4]
        if step <= 3:  # classical RK4 start (a call: three steps a ride, and a smaller loop to compile)
            sh = _rk4_start(y, fn, stepper, work, tag, t, h, prof, sled, timeline)
            X1 = tf[T_X]
        else:
            fill_moved_rails(prof, tracks, sched_i[step], inv_spacing, last, rails, tag)
            sh = shared_values(sched_f[step])
            X1 = sched_f[step, T_X]
            predict(yp, y, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], fh[(step - 4) % 4], c)
            evaluate_predicted(yp, fp, rails, ws, states, tag, sh, sled)
            correct(y, fp, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], c)
        evaluate(y, fnew, rails, ws, states, tag, sh, sled)
        if observe_lanes(t1, h, y, fnew, ws, tag, observer, out):
            n_diverged += observe_slow_inline(t1, y, fnew, ws, tag, observer, out)
        if n_diverged == VL:
            return step
        if every > 0 and step % every == 0:
            record(step // every, t1, X1, y, fnew, ws, tag, samples)
    return n_steps


def integrate(problem: RideProblem, options: SledyneOptions, run_lanes, seeds):
    """The driver's entry: SLEDYNE mode over every lane batch."""
    K = problem.inputs
    every = problem.history_every
    n_samples = problem.n_steps // every + 1 if every > 0 else 0
    schedule = step_schedule(problem)

    def chunk(batch: LaneBatch) -> LaneOutputs:
        n2, VL = 2 * problem.kernel_system.n_dof, batch.lanes
        out = LaneOutputs.zeros(VL, problem.kernel_system.n_dof, n_samples)
        taken = ride_batch(batch.y, batch.profile, batch.tag, problem.t0, problem.h, problem.n_steps, every, K.sled,
                           K.timeline, K.observer(problem.bound), Work.zeros(VL), Stepper.zeros(n2, VL), out.observed,
                           out.samples, schedule)  # fmt: skip
        out.rows = taken // every + 1 if every > 0 else 0
        out.steps = taken
        return out

    report = IntegrationReport(
        method="sledyne",
        step=problem.h,
        n_steps=problem.n_steps,
        steps_per_station=options.steps_per_station,
        integrated_time=problem.n_steps * problem.h,
    )
    return assemble(problem, run_lanes(chunk), report, seeds)
