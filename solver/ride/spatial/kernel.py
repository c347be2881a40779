"""Compiled core of the 3-D ride: M η̈ = f(t) + Σ_c B_cᵀF_c − Cη̇ − Kη for a batch of lanes.

Layout as in the planar kernel (``solver.ride.kernel``): a batch has a compile-time number of lanes
VL (the length of ``tag``), every per-lane quantity is a row of VL doubles (``row * VL + lane``),
and every loop over lanes is straight-line code LLVM vectorizes. The matrices are arrays read one
entry at a time and broadcast over the lanes, so one compiled variant serves every sled.

The mass matrix is solved by the Schur complement of its identity block (the fixed-interface modes
are mass-normalized, M_qq = I; the stiffness has no boundary–mode block, K_bq = 0 to round-off by
construction, ``solver.fe.craig_bampton``):

    g = f_q − Λq − Dq̇,   ü_b = S⁻¹ (f_b − K_bb u_b + Σ_c B_cᵀF_c − M_bq g),   q̈ = g − M_qb ü_b,

with S = M_bb − M_bq M_qb: O(n_b·k) a lane, not O(n²).

Contacts (``contacts`` rows, ``C_*`` columns): the η index of the slipper translation, of its roll
(the same index with lever 0 for a point slipper), the lever across the railhead, k, c, ε/2, 1/k,
the profile track it reads and its downtrack offset from the aft-most slipper.
``rails`` rows per contact: the planar kernel's per-slipper segment rows (``planar.fill_segment_rails``).
``ws`` rows per contact: spring, damper, total, state, rail value (``W_*``, the planar kernel's
slipper rows, so its recorder ``solver.ride.kernel.record`` serves both).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.ride import kernel as planar  # its rail-segment and contact-value rows serve the 3-D contacts
from solver.ride.contact import natural_slipper_force
from solver.ride.fma import fma

C_DOF, C_ROLL, C_LEVER, C_K, C_C, C_GAP, C_INVK, C_TRACK, C_OFFSET = range(9)
CONTACT_COLUMNS = 9
VERTICAL_PEAK, LATERAL_PEAK, RESULTANT_PEAK = range(3)
P_ABS, P_SIGNED, P_TIME = range(3)
DIV_NONE, DIV_CONTACT, DIV_NONFINITE = range(3)

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")


@_inline
def contact_segments(X, contacts, inv_spacing, n_stations, segment, fraction):
    """Each contact's profile segment and the fraction along it at aft-slipper position X̄ (eq. 44)."""
    for c in range(contacts.shape[0]):
        pos = (X + contacts[c, C_OFFSET]) * inv_spacing
        i = math.floor(pos)
        if pos - i > 1.0 - planar.STATION_SNAP:
            i += 1
        i = min(max(i, 0), n_stations - 2)
        segment[c] = i
        fraction[c] = pos - i


@_inline
def fill_moved_rails(prof, contacts, segment, inv_spacing, last, rails, tag):
    """Copy each contact's segment (y_0, Δy, slope) for every lane when it moved onto a new one."""
    for c in range(contacts.shape[0]):
        if segment[c] != last[c]:
            last[c] = segment[c]
            planar.fill_segment_rails(prof, int(contacts[c, C_TRACK]), segment[c], c, inv_spacing, rails, tag)


@_inline
def _boundary_forces(y, acc, load, k_bb, nb, VL):
    """acc rows 0 … nb−1 ← f_b − K_bb u_b."""
    for i in range(nb):
        for b in range(VL):
            acc[i * VL + b] = load[i]
        for j in range(nb):
            kij = k_bb[i, j]
            for b in range(VL):
                acc[i * VL + b] = fma(-kij, y[j * VL + b], acc[i * VL + b])


@_inline
def _contact_forces(y, rails, ws, acc, contacts, fraction, v, n, VL, full, friction, nb):
    """The gap law at every contact (eqs. 16-19), added onto the boundary rows of acc, each with its
    friction −|F_c| μ_c X_s on them (``friction`` rows; none without friction: F_c is then kept in
    ``ws`` for the modal rows, ``_modal_friction``)."""
    for c in range(contacts.shape[0]):
        dof, roll, lever = int(contacts[c, C_DOF]), int(contacts[c, C_ROLL]), contacts[c, C_LEVER]
        k, damping, gap, frac = contacts[c, C_K], contacts[c, C_C], contacts[c, C_GAP], fraction[c]
        for b in range(VL):
            rail = fma(
                rails[(planar.RAIL_ROWS * c + planar.R_DY) * VL + b],
                frac,
                rails[(planar.RAIL_ROWS * c + planar.R_Y0) * VL + b],
            )
            slope = v * rails[(planar.RAIL_ROWS * c + planar.R_SLOPE) * VL + b]
            r = fma(lever, y[roll * VL + b], y[dof * VL + b]) - rail
            rate = fma(lever, y[(n + roll) * VL + b], y[(n + dof) * VL + b]) - slope
            sp, dm, tot, st = natural_slipper_force(r, rate, k, damping, gap)
            acc[dof * VL + b] += tot
            acc[roll * VL + b] = fma(lever, tot, acc[roll * VL + b])
            if friction.shape[0] > 0:
                for i in range(nb):
                    if friction[c, i] != 0.0:
                        acc[i * VL + b] = fma(-friction[c, i], abs(tot), acc[i * VL + b])
                ws[(planar.WS_ROWS * c + planar.W_TOTAL) * VL + b] = tot
            if full:
                ws[(planar.WS_ROWS * c + planar.W_SPRING) * VL + b] = sp
                ws[(planar.WS_ROWS * c + planar.W_DAMPER) * VL + b] = dm
                ws[(planar.WS_ROWS * c + planar.W_TOTAL) * VL + b] = tot
                ws[(planar.WS_ROWS * c + planar.W_STATE) * VL + b] = st
                ws[(planar.WS_ROWS * c + planar.W_RAIL) * VL + b] = rail


@_inline
def _modal_friction(ws, acc, friction, nb, k, VL):
    """g_j −= Σ_c |F_c| μ_c X_s,j, contact by contact (F_c from ``_contact_forces``)."""
    for j in range(k):
        for c in range(friction.shape[0]):
            fr = friction[c, nb + j]
            if fr != 0.0:
                for b in range(VL):
                    total = ws[(planar.WS_ROWS * c + planar.W_TOTAL) * VL + b]
                    acc[(nb + j) * VL + b] = fma(-fr, abs(total), acc[(nb + j) * VL + b])


@_inline
def evaluate(y, f, rails, ws, acc, tag, v, fraction, load, contacts, mats, full):
    """f = dy/dt for every lane, y = (η, η̇). ``acc`` is scratch of n rows; ``load`` is f(t) (n,);
    ``mats`` = (S⁻¹, M_bq, K_bb, Λ, D, friction rows) (``SpatialArrays``); ``full`` stores the
    contacts in ``ws``."""
    VL = len(tag)
    s_inv, m_bq, k_bb, omega_sq, damping, friction = mats
    nb, k = m_bq.shape[0], m_bq.shape[1]
    n = nb + k
    _boundary_forces(y, acc, load, k_bb, nb, VL)
    _contact_forces(y, rails, ws, acc, contacts, fraction, v, n, VL, full, friction, nb)
    for j in range(k):  # g_j = f_q − ω_j² q_j − 2ξ_jω_j q̇_j
        w2, d = omega_sq[j], damping[j]
        for b in range(VL):
            acc[(nb + j) * VL + b] = fma(-w2, y[(nb + j) * VL + b], fma(-d, y[(n + nb + j) * VL + b], load[nb + j]))
    if friction.shape[0] > 0:
        _modal_friction(ws, acc, friction, nb, k, VL)
    for i in range(nb):  # f_b − M_bq g
        for j in range(k):
            m = m_bq[i, j]
            for b in range(VL):
                acc[i * VL + b] = fma(-m, acc[(nb + j) * VL + b], acc[i * VL + b])
    for i in range(nb):  # ü_b = S⁻¹(…)
        for b in range(VL):
            f[(n + i) * VL + b] = 0.0
        for j in range(nb):
            s = s_inv[i, j]
            for b in range(VL):
                f[(n + i) * VL + b] = fma(s, acc[j * VL + b], f[(n + i) * VL + b])
    for j in range(k):  # q̈ = g − M_qb ü_b
        for b in range(VL):
            f[(n + nb + j) * VL + b] = acc[(nb + j) * VL + b]
        for i in range(nb):
            m = m_bq[i, j]
            for b in range(VL):
                f[(n + nb + j) * VL + b] = fma(-m, f[(n + i) * VL + b], f[(n + nb + j) * VL + b])
    for i in range(n):
        for b in range(VL):
            f[i * VL + b] = y[(n + i) * VL + b]


@_jit
def observe(t, h, y, f, ws, tag, contacts, slipper_of, lateral, bound, obs, per_slipper, peak, peak_acc, status, div):
    """After a step: each slipper's vertical, lateral and resultant force against its peaks (with η̈
    at a new peak), contact time and impacts per contact, divergence. Returns the lanes that
    diverged now. ``obs`` rows per contact: previous state, impacts, contact time; ``per_slipper``
    is (2 × slippers) scratch for the vertical and lateral sums."""
    VL = len(tag)
    C = contacts.shape[0]
    S = peak.shape[0]
    n = f.shape[0] // VL // 2
    fresh = 0
    for b in range(VL):
        if status[b] != 0:
            continue
        total = 0.0
        for i in range(n):
            total += abs(f[(n + i) * VL + b])
        worst, where = 0.0, 0
        for c in range(C):
            d = abs(ws[(planar.WS_ROWS * c + planar.W_SPRING) * VL + b]) * contacts[c, C_INVK]
            if d > worst:
                worst, where = d, c
        if not total < np.inf or not worst <= bound:
            status[b] = 1
            div[0, b] = t
            div[1, b] = DIV_NONFINITE if not total < np.inf else DIV_CONTACT
            div[2, b] = where
            div[3, b] = total if not total < np.inf else worst
            fresh += 1
            continue
        for s in range(S):
            per_slipper[s] = 0.0
            per_slipper[S + s] = 0.0
        for c in range(C):
            tot = ws[(planar.WS_ROWS * c + planar.W_TOTAL) * VL + b]
            st = ws[(planar.WS_ROWS * c + planar.W_STATE) * VL + b]
            per_slipper[lateral[c] * S + slipper_of[c]] += tot
            if h > 0.0:
                engaged = abs(st)
                obs[(3 * c + 2) * VL + b] += h * engaged
                if st != obs[(3 * c) * VL + b]:
                    obs[(3 * c + 1) * VL + b] += engaged
            obs[(3 * c) * VL + b] = st
        for s in range(S):
            fv, fl = per_slipper[s], per_slipper[S + s]
            for kind in range(3):
                value = fv if kind == VERTICAL_PEAK else (fl if kind == LATERAL_PEAK else math.hypot(fv, fl))
                if abs(value) > peak[s, kind, P_ABS, b]:
                    peak[s, kind, P_ABS, b] = abs(value)
                    peak[s, kind, P_SIGNED, b] = value
                    peak[s, kind, P_TIME, b] = t
                    for i in range(n):
                        peak_acc[s, kind, i, b] = f[(n + i) * VL + b]
    return fresh
