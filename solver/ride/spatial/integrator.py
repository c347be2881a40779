"""SLEDYNE's integrator for the 3-D ride: AB4 predictor, AM4 corrector (PECE), started by RK4.

The same scheme and step as the planar ride (``solver.ride.integrators.sledyne``, whose AB4/AM4
and RK4 stages it uses): h = Δ/(steps_per_station·v), contact states decided from r at every
evaluation. What all lanes share at each half step — X̄, v, a, the aero loads' amplitudes and the
load vector f(t) — is tabulated once per ride (``schedule``); each contact's rail segment is copied
when it moves on.

``ride_batch`` runs this loop with the evaluation ``KERNEL`` names (or $SLEDYNE_RIDE3D_KERNEL):
``fast`` (default) and ``exact`` are the sled's generated straight-line evaluation compiled into
this module's loop (``codegen``), with the AB4/AM4 step fused a group of lanes at a time
(``lanes_ir.pece_intrinsic`` in place of ``pece``) and the vector observer (``observe_ir``);
``unfused`` is ``fast``'s evaluation in the phase-by-phase ``pece`` with ``kernel.observe`` (the same
bits, kept to measure against); ``generic`` is ``kernel.evaluate``, one compiled variant for every
sled.
"""

from __future__ import annotations

import functools
import inspect
import os
from typing import NamedTuple

import numpy as np
from numba import njit

from solver.ride.buffers import private_zeros
from solver.ride.integrators.sledyne import correct, predict, rk4_combine, rk4_stage
from solver.ride.kernel import RAIL_ROWS, WS_ROWS, record
from solver.ride.spatial import codegen
from solver.ride.spatial.kernel import contact_segments, evaluate, fill_moved_rails, observe

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")
KERNELS = ("fast", "exact", "generic", "unfused")
KERNEL = os.environ.get("SLEDYNE_RIDE3D_KERNEL", "fast")  # which ``ride_batch`` runs (module docstring)

CHUNK_STEPS = 32  # steps one batch rides before the next takes over (``_ride_groups``)
S_X, S_V, S_A = range(3)  # schedule columns: X̄, v, a at t0 + i·h/2; then one per aero vector (L, M_y)


class Work(NamedTuple):
    """Per-batch scratch (each on cache lines of its own: batches run in threads)."""

    f: np.ndarray  # (4, 2n·VL) the last four derivatives
    yp: np.ndarray
    fp: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    rails: np.ndarray  # (3·C·VL)
    ws: np.ndarray  # (5·C·VL)
    acc: np.ndarray  # (n·VL)
    segment: np.ndarray  # (C,) int
    fraction: np.ndarray  # (C,)
    last: np.ndarray  # (C,) int: the segment ``rails`` holds
    load: np.ndarray  # (n,)
    per_slipper: np.ndarray  # (3·S·VL,): ``observe``'s sums (2·S), ``observe_ir``'s rows

    @classmethod
    def zeros(cls, n: int, n_contacts: int, n_slippers: int, VL: int) -> Work:
        flat = 2 * n * VL
        return cls(
            private_zeros((4, flat)), private_zeros(flat), private_zeros(flat), private_zeros(flat),
            private_zeros(flat), private_zeros(flat), private_zeros(RAIL_ROWS * n_contacts * VL),
            private_zeros(WS_ROWS * n_contacts * VL), private_zeros(n * VL),
            private_zeros(n_contacts, dtype=np.int64), private_zeros(n_contacts),
            private_zeros(n_contacts, dtype=np.int64), private_zeros(n), private_zeros(3 * n_slippers * VL),
        )  # fmt: skip


@_inline
def shared_values(i, sched, load_g, load_a, load_aero, n_stations, contacts, inv_spacing, segment, fraction, load):
    """What every lane shares at half step i: each contact's segment and fraction, and f(t) = load_g −
    a·load_a + Σ_k s_k·load_aero[k] (the aero loads L·G_z + M_y·G_θ, s_k = ``sched[i, S_A + 1 + k]``)."""
    contact_segments(sched[i, S_X], contacts, inv_spacing, n_stations, segment, fraction)
    a = sched[i, S_A]
    for j in range(load.shape[0]):
        load[j] = load_g[j] - a * load_a[j]
    # without aero load_aero has no rows: f(t) is the two terms above, bit for bit (no + 0.0). The
    # columns are found from S_A: the generated kernels paste this source with S_X, S_V, S_A only
    for k in range(load_aero.shape[0]):
        s = sched[i, S_A + 1 + k]
        for j in range(load.shape[0]):
            load[j] += s * load_aero[k, j]


@_inline  # a call would pass every array of ``work`` field by field, twice a step
def _at(i, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, work, tag):
    """``shared_values`` at half step i into ``work``, and the rails of the contacts that moved on; returns v."""
    shared_values(i, sched, load_g, load_a, load_aero, prof.shape[1], contacts, inv_spacing, work.segment,
                  work.fraction, work.load)  # fmt: skip
    fill_moved_rails(prof, contacts, work.segment, inv_spacing, work.last, work.rails, tag)
    return sched[i, S_V]


@_jit
def _rk4_start(y, fn, step, h, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, mats, work, tag):
    """One classical RK4 step (y in place) over half steps 2(step−1) … 2·step.

    Its three stages (at half steps 2·step − 1, 2·step − 1, 2·step) are one loop, so that the
    evaluation is inlined once instead of three times (compile time: this runs three steps a ride)."""
    yp = work.yp
    slopes = (fn, work.k2, work.k3)  # k1 = f(t, y), then the stages' k2, k3
    stage_out = (work.k2, work.k3, work.k4)
    v = 0.0
    for stage in range(3):
        a = 0.5 * h if stage < 2 else h
        if stage != 1:  # the second stage is at the first one's time
            v = _at(2 * step - 1 + stage // 2, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, work, tag)
        rk4_stage(yp, y, slopes[stage], a)
        evaluate(yp, stage_out[stage], work.rails, work.ws, work.acc, tag, v, work.fraction, work.load, contacts, mats,
                 False)  # fmt: skip
    rk4_combine(y, fn, work.k2, work.k3, work.k4, h)


@_inline
def pece(y, yp, fp, f0, f1, f2, f3, rails, ws, acc, tag, v, c, fraction, load, contacts, mats):
    """One AB4/AM4 step of every lane, phase by phase (y in place; f_{n+1} into f3, f_{n−3}'s slot, after
    the predictor has read it). The generated kernels replace it by ``lanes_ir.pece_intrinsic``: the
    same operations a group of lanes at a time."""
    predict(yp, y, f0, f1, f2, f3, c)
    evaluate(yp, fp, rails, ws, acc, tag, v, fraction, load, contacts, mats, False)
    correct(y, fp, f0, f1, f2, c)
    evaluate(y, f3, rails, ws, acc, tag, v, fraction, load, contacts, mats, True)


@_jit
def _ride_batch(y, prof, tag, t0, h, n_steps, every, sched, load_g, load_a, contacts, slipper_of, lateral, mats,
               inv_spacing, bound, work, obs, peak, peak_acc, status, div, samples, load_aero):  # fmt: skip
    """Integrate every lane of ``y`` (2n·VL, lanes innermost) over ``n_steps`` steps of ``h``, observing
    each step and recording every ``every``-th into ``samples`` (``records.Samples``). Returns the steps taken (fewer if every lane diverged).
    ``load_aero`` (k, n): the aero vectors whose amplitudes are ``sched``'s columns after S_A (k = 0
    without aero); last, so the arguments before it keep their places."""
    VL = len(tag)
    fh, ws = work.f, work.ws
    work.last[:] = -1
    diverged = 0
    v = _at(0, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, work, tag)
    evaluate(y, fh[0], work.rails, ws, work.acc, tag, v, work.fraction, work.load, contacts, mats, True)
    diverged += observe(t0, 0.0, y, fh[0], ws, tag, contacts, slipper_of, lateral, bound, obs, work.per_slipper,
                        peak, peak_acc, status, div)  # fmt: skip
    if every > 0:
        record(0, t0, sched[0, S_X], y, fh[0], ws, tag, samples)
    c = h / 24.0
    for step in range(1, n_steps + 1):
        t1 = t0 + step * h
        fn, fnew = fh[(step - 1) % 4], fh[step % 4]
        if step <= 3:
            _rk4_start(y, fn, step, h, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, mats, work, tag)
            v = sched[2 * step, S_V]
            evaluate(y, fnew, work.rails, ws, work.acc, tag, v, work.fraction, work.load, contacts, mats, True)
        else:  # fnew is f_{n−3}'s slot
            v = _at(2 * step, sched, load_g, load_a, load_aero, prof, contacts, inv_spacing, work, tag)
            pece(y, work.yp, work.fp, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], fnew, work.rails, ws, work.acc, tag,
                 v, c, work.fraction, work.load, contacts, mats)  # fmt: skip
        diverged += observe(t1, h, y, fnew, ws, tag, contacts, slipper_of, lateral, bound, obs, work.per_slipper,
                            peak, peak_acc, status, div)  # fmt: skip
        if diverged == VL:
            return step
        if every > 0 and step % every == 0:
            record(step // every, t1, sched[2 * step, S_X], y, fnew, ws, tag, samples)
    return n_steps


@_jit
def _ride_groups(ys, profs, tag, t0, h, n_steps, sched, load_g, load_a, contacts, slipper_of, lateral, mats,
                 inv_spacing, bound, works, obss, peaks, peak_accs, statuses, divs, samples, load_aero, table):  # fmt: skip
    """``_ride_batch`` without histories for the batches ``ys[g]`` (one vector group of lanes each),
    ``CHUNK_STEPS`` steps of one batch before the next: a batch's rows stay in L1 for the chunk, and
    what all lanes share at a step (``shared_values``) is worked out once a chunk for all of them
    into ``table`` = (segments (CHUNK_STEPS, C) int, fractions (CHUNK_STEPS, C), loads (CHUNK_STEPS, n)).
    Every lane does the operations it does in ``_ride_batch``, so it has the same bits."""
    VL = len(tag)
    G = len(ys)
    segments, fractions, loads = table
    left = 0
    for g in range(G):  # steps 0 … 3 (the first evaluation and the RK4 start) as _ride_batch takes them
        work = works[g]
        _ride_batch(ys[g], profs[g], tag, t0, h, min(n_steps, 3), 0, sched, load_g, load_a, contacts, slipper_of,
                    lateral, mats, inv_spacing, bound, work, obss[g], peaks[g], peak_accs[g], statuses[g], divs[g],
                    samples, load_aero)  # fmt: skip
        left += VL - statuses[g].sum()
    c = h / 24.0
    for first in range(4, n_steps + 1, segments.shape[0]):
        if left == 0:
            return
        last = min(first + segments.shape[0], n_steps + 1)
        for step in range(first, last):
            r = step - first
            shared_values(2 * step, sched, load_g, load_a, load_aero, profs[0].shape[1], contacts, inv_spacing,
                          segments[r], fractions[r], loads[r])  # fmt: skip
        for g in range(G):
            work, y, status = works[g], ys[g], statuses[g]
            diverged = status.sum()
            if diverged == VL:
                continue
            fh, ws = work.f, work.ws
            for step in range(first, last):
                r = step - first
                fn, fnew = fh[(step - 1) % 4], fh[step % 4]  # fnew is f_{n−3}'s slot
                fill_moved_rails(profs[g], contacts, segments[r], inv_spacing, work.last, work.rails, tag)
                pece(y, work.yp, work.fp, fn, fh[(step - 2) % 4], fh[(step - 3) % 4], fnew, work.rails, ws, work.acc,
                     tag, sched[2 * step, S_V], c, fractions[r], loads[r], contacts, mats)  # fmt: skip
                fresh = observe(t0 + step * h, h, y, fnew, ws, tag, contacts, slipper_of, lateral, bound, obss[g],
                                work.per_slipper, peaks[g], peak_accs[g], status, divs[g])  # fmt: skip
                diverged += fresh
                left -= fresh
                if diverged == VL:
                    break


@functools.cache
def _loop_sources() -> tuple[str, ...]:
    """This loop's source, which ``codegen`` compiles again around a generated evaluation."""
    return tuple(inspect.getsource(fn.py_func) for fn in (shared_values, _at, _rk4_start, _ride_batch, _ride_groups))


@functools.cache
def _pece_source() -> str:
    return inspect.getsource(pece.py_func)


def _module(contacts, slipper_of, lateral, mats, kernel: str):
    """The generated module of ``kernel`` (not ``generic``) for this sled."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown 3-D ride kernel {kernel!r} (one of {', '.join(KERNELS)})")
    loop = _loop_sources() if kernel != "unfused" else (_pece_source(), *_loop_sources())
    return codegen.load(contacts, slipper_of, lateral, mats, kernel, loop)


def ride_batch(y, prof, tag, t0, h, n_steps, every, sched, load_g, load_a, contacts, slipper_of, lateral, mats,
               inv_spacing, bound, work, obs, peak, peak_acc, status, div, samples, load_aero=None,
               kernel=None):  # fmt: skip
    """``_ride_batch`` with the evaluation ``kernel`` (default ``KERNEL``) selects: ``generic`` is
    ``kernel.evaluate``; ``exact`` and ``fast`` are the sled's generated straight-line evaluation
    (``codegen``: ``exact`` has the generic kernel's bits, ``fast`` its mirror-symmetric blocks).
    ``load_aero``: the aero vectors (k, n), none by default."""
    kernel = kernel or KERNEL
    if load_aero is None:
        load_aero = np.zeros((0, load_g.shape[0]))
    run = _ride_batch if kernel == "generic" else _module(contacts, slipper_of, lateral, mats, kernel)._ride_batch
    return run(y, prof, tag, t0, h, n_steps, every, sched, load_g, load_a, contacts, slipper_of, lateral, mats,
               inv_spacing, bound, work, obs, peak, peak_acc, status, div, samples, load_aero)  # fmt: skip


def ride_groups(ys, profs, tag, t0, h, n_steps, sched, load_g, load_a, contacts, slipper_of, lateral, mats,
                inv_spacing, bound, works, obss, peaks, peak_accs, statuses, divs, samples, load_aero,
                kernel=None):  # fmt: skip
    """``_ride_groups`` (tuples of batches of one vector group each) with ``ride_batch``'s choice of
    ``kernel``; the shared table is made here."""
    kernel = kernel or KERNEL
    n, C = load_g.shape[0], contacts.shape[0]
    table = (np.zeros((CHUNK_STEPS, C), dtype=np.int64), np.zeros((CHUNK_STEPS, C)), np.zeros((CHUNK_STEPS, n)))
    run = _ride_groups if kernel == "generic" else _module(contacts, slipper_of, lateral, mats, kernel)._ride_groups
    run(ys, profs, tag, t0, h, n_steps, sched, load_g, load_a, contacts, slipper_of, lateral, mats, inv_spacing,
        bound, works, obss, peaks, peak_accs, statuses, divs, samples, load_aero, table)  # fmt: skip
