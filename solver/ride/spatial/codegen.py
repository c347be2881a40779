"""Per-sled compiled 3-D ride: ``kernel.evaluate`` written out as straight-line code, constants baked.

The generic ``kernel.evaluate`` reads S⁻¹, M_bq, K_bb, Λ, D and the contact table one entry at a
time and broadcasts each over a short lane loop; those loops do not vectorize. Here the same
equations are written, for one sled, as a program (``program``): every operation of one lane's
evaluation, with the matrices' entries as literals (``repr`` of a double round-trips exactly);
entries that are zero are not written. ``lanes_ir`` emits it as LLVM IR on vectors of lanes (4, or 8 with AVX-512).

Two plans (``plan``):

- ``exact``: the generic kernel's operations in the generic kernel's order, exact zeros skipped,
  so a ride has the generic kernel's bits (but for the sign of a zero).
- ``fast`` (the default): the boundary coordinates changed to u_b = P w, P pairing the DOFs of
  slippers at the same station (z with +1, y and roll with −1: a mirror about the xz plane) into
  sums and differences. The change is exact algebra whatever the sled; the equations become
  PᵀK_bbP, PᵀM_bq and P⁻¹S⁻¹P⁻ᵀ, and for a sled that is in fact mirror-symmetric those are
  block-diagonal to round-off. Entries below ``NEGLIGIBLE`` of their matrix's largest are dropped;
  nothing else is. Where pairing saves nothing (no pairs, or an asymmetric sled), P = I. The
  state stays in the physical η: the contacts read u_b and u̇_b, and ü_b = P ẅ is stored.

The compiled loop (``integrator``'s ``_at``, ``_rk4_start``, ``_ride_batch``) is the integrator's own
source, pasted after the generated ``evaluate``, the fused step ``pece`` (``lanes_ir.pece_intrinsic``)
and ``observe`` (``observe_ir``) into a module written to disk and named by a hash
of its text, of every source file it inlines and of the vector width, so numba's ``cache=True`` serves it to the next
process and an edit of any of them gives a new module (compiled afresh, about a minute).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from solver.ride import kernel as planar
from solver.ride.spatial import kernel as spatial_kernel
from solver.ride.spatial import lanes_ir, observe_ir

NEGLIGIBLE = 1e-13  # an entry this small against its matrix's largest is dropped (``fast`` plan)
HERE = Path(__file__).resolve().parent
INLINED_SOURCES = (HERE.parent, HERE, HERE.parent / "integrators")  # folders whose code the module inlines
C = spatial_kernel


@dataclass(frozen=True)
class Plan:
    """The equations as the generated code evaluates them (boundary in coordinates w, u_b = P w)."""

    P: np.ndarray  # (nb, nb): u_b = P w
    P_inv: np.ndarray  # w = P⁻¹ u_b
    k_bb: np.ndarray  # K_bb (physical: ``k_physical``) or PᵀK_bbP
    k_physical: bool  # whether K_bb u_b is formed in the physical rows (then Pᵀ of the sum)
    m_bq: np.ndarray  # PᵀM_bq
    s_inv: np.ndarray  # P⁻¹S⁻¹P⁻ᵀ
    omega_sq: np.ndarray
    damping: np.ndarray
    pairs: tuple  # ((i, j, sign), …) boundary DOFs paired
    friction: np.ndarray | None = None  # (C, n) μ_c X_s rows (physical η), None without friction

    @property
    def identity(self) -> bool:
        return not self.pairs


def mirror_pairs(contacts: np.ndarray, slipper_of: np.ndarray, lateral: np.ndarray) -> tuple:
    """Boundary DOFs of slippers at the same station, two to a station, with the mirror's sign:
    (vertical, vertical, +1), (lateral, lateral, −1), (roll, roll, −1). A candidate only: whether it
    decouples anything is measured on the matrices."""
    dofs: dict[int, dict[str, int]] = {}
    station: dict[int, float] = {}
    for c in range(contacts.shape[0]):
        s = int(slipper_of[c])
        station[s] = float(contacts[c, C.C_OFFSET])
        kinds = dofs.setdefault(s, {})
        kinds["y" if lateral[c] else "z"] = int(contacts[c, C.C_DOF])
        if int(contacts[c, C.C_ROLL]) != int(contacts[c, C.C_DOF]):
            kinds["rx"] = int(contacts[c, C.C_ROLL])
    by_station: dict[float, list[int]] = {}
    for s, x in station.items():
        by_station.setdefault(x, []).append(s)
    pairs = []
    for group in by_station.values():
        if len(group) != 2 or dofs[group[0]].keys() != dofs[group[1]].keys():
            continue
        a, b = dofs[group[0]], dofs[group[1]]
        pairs += [(a[k], b[k], 1.0 if k == "z" else -1.0) for k in sorted(a)]
    return tuple(pairs)


def _drop(A: np.ndarray, tol: float) -> np.ndarray:
    top = np.abs(A).max() if A.size else 0.0
    return np.where(np.abs(A) > tol * top, A, 0.0)


def plan(contacts, slipper_of, lateral, mats, kind: str = "fast") -> Plan:
    """``exact`` or ``fast`` (module docstring) for the arrays ``ride_batch`` is given."""
    s_inv, m_bq, k_bb, omega_sq, damping, friction = (np.asarray(m, float) for m in mats)
    friction = friction if friction.shape[0] else None
    if kind == "exact":
        nb = m_bq.shape[0]
        return Plan(np.eye(nb), np.eye(nb), k_bb, True, m_bq, s_inv, omega_sq, damping, (), friction)
    if kind != "fast":
        raise ValueError(f"unknown plan {kind!r} (exact, fast)")
    fast = _fast_plan(contacts, slipper_of, lateral, s_inv, m_bq, k_bb, omega_sq, damping)
    return fast if friction is None else dataclasses.replace(fast, friction=_drop(friction, NEGLIGIBLE))


def _fast_plan(contacts, slipper_of, lateral, s_inv, m_bq, k_bb, omega_sq, damping) -> Plan:
    """The ``fast`` plan's mirror blocks (module docstring), or the physical coordinates where they save nothing."""
    nb = m_bq.shape[0]
    pairs = mirror_pairs(contacts, slipper_of, lateral)
    P = np.eye(nb)
    for i, j, sign in pairs:  # columns i, j: e_i + s e_j (sum), e_i − s e_j (difference)
        P[:, i] = 0.0
        P[:, j] = 0.0
        P[i, i], P[j, i], P[i, j], P[j, j] = 1.0, sign, 1.0, -sign
    P_inv = np.linalg.inv(P)  # ½ Pᵀ: exact in binary
    k_phys = _drop(k_bb, NEGLIGIBLE)
    k_w = _drop(P.T @ k_bb @ P, NEGLIGIBLE)
    m_w = _drop(P.T @ m_bq, NEGLIGIBLE)
    s_w = _drop(P_inv @ s_inv @ P_inv.T, NEGLIGIBLE)
    used = np.flatnonzero(np.any(k_w != 0, axis=0))
    cost_w = np.count_nonzero(k_w) + np.count_nonzero(P_inv[used]) + 2 * np.count_nonzero(m_w)
    cost_w += np.count_nonzero(s_w) + 2 * np.count_nonzero(P)
    cost_i = np.count_nonzero(k_phys) + 2 * np.count_nonzero(_drop(m_bq, NEGLIGIBLE))
    cost_i += np.count_nonzero(_drop(s_inv, NEGLIGIBLE))
    if not pairs or cost_w >= cost_i:
        return Plan(np.eye(nb), np.eye(nb), k_phys, True, _drop(m_bq, NEGLIGIBLE), _drop(s_inv, NEGLIGIBLE),
                    omega_sq, damping, ())  # fmt: skip
    k_physical = np.count_nonzero(k_phys) <= np.count_nonzero(k_w) + np.count_nonzero(P_inv[used])
    return Plan(P, P_inv, k_phys if k_physical else k_w, bool(k_physical), m_w, s_w, omega_sq, damping, pairs)


class _Program:
    """A lane's evaluation as a list of operations on named values (``lane_intrinsic`` emits it)."""

    def __init__(self):
        self.ops: list[tuple] = []
        self.count = 0

    def tmp(self) -> str:
        self.count += 1
        return f"t{self.count}"

    def op(self, name, *args) -> str:
        dest = self.tmp()
        self.ops.append((name, dest, *args))
        return dest

    def chain(self, init, terms):
        """init + Σ c·x as fused multiply-adds in ``terms``' order (c = ±1: an add or a subtraction;
        init None: the first term is a product)."""
        acc = init
        for c, x in terms:
            if acc is None:
                acc = x if c == 1.0 else self.op("neg", x) if c == -1.0 else self.op("mul", float(c), x)
            elif c == 1.0:
                acc = self.op("add", acc, x)
            elif c == -1.0:
                acc = self.op("sub", acc, x)
            else:
                acc = self.op("fma", float(c), x, acc)
        return acc


def program(p: Plan, contacts: np.ndarray) -> list[tuple]:
    """Every operation of one lane's ``evaluate`` under plan ``p``, in order. Operands: names, floats,
    and the shared scalars ``v``, ``fr<c>`` (fraction[c]) and ``l<i>`` (load[i]); ("load", dest, array,
    row) reads array[row·VL + lane], ("store", "", array, row, value) writes it ("ws" only when full)."""
    nb, k = p.m_bq.shape
    n = nb + k
    R, W = planar.RAIL_ROWS, planar.WS_ROWS
    g = _Program()
    u = [g.op("load", "y", i) for i in range(nb)]
    ud = [g.op("load", "y", n + i) for i in range(nb)]
    for i in range(nb):  # u̇_b passes through: stored now, so u̇_b is not held to the end (register pressure)
        g.ops.append(("store", "", "f", i, ud[i]))
    e_terms: dict[int, list] = {i: [] for i in range(nb)}
    q_terms: dict[int, list] = {j: [] for j in range(k)}  # the modal rows' friction terms
    for c in range(contacts.shape[0]):
        dof, roll, lever = int(contacts[c, C.C_DOF]), int(contacts[c, C.C_ROLL]), float(contacts[c, C.C_LEVER])
        rail = g.op(
            "fma", g.op("load", "rails", R * c + planar.R_DY), f"fr{c}", g.op("load", "rails", R * c + planar.R_Y0)
        )
        slope = g.op("mul", "v", g.op("load", "rails", R * c + planar.R_SLOPE))
        if lever != 0.0:
            r = g.op("sub", g.op("fma", lever, u[roll], u[dof]), rail)
            rate = g.op("sub", g.op("fma", lever, ud[roll], ud[dof]), slope)
        else:
            r, rate = g.op("sub", u[dof], rail), g.op("sub", ud[dof], slope)
        sp, dm, tot, st = g.tmp(), g.tmp(), g.tmp(), g.tmp()
        g.ops.append(
            ("slipper", (sp, dm, tot, st), r, rate, *(float(contacts[c, col]) for col in (C.C_K, C.C_C, C.C_GAP)))
        )
        for row, x in ((planar.W_SPRING, sp), (planar.W_DAMPER, dm), (planar.W_TOTAL, tot), (planar.W_STATE, st),
                       (planar.W_RAIL, rail)):  # fmt: skip
            g.ops.append(("store", "", "ws", W * c + row, x))
        e_terms[dof].append((None, tot))
        if lever != 0.0:
            e_terms[roll].append((lever, tot))
        if p.friction is not None and np.any(p.friction[c] != 0.0):  # −|F_c| μ_c X_s, as kernel._contact_forces
            slide = g.op("abs", tot)
            for i in np.flatnonzero(p.friction[c, :nb]):
                e_terms[int(i)].append((-float(p.friction[c, i]), slide))
            for j in np.flatnonzero(p.friction[c, nb:]):
                q_terms[int(j)].append((-float(p.friction[c, nb + j]), slide))
    e = []
    for i in range(nb):  # e_i = f_b − K_bb u_b + Σ_c B_cᵀF_c (the generic order), or f_b + Σ_c B_cᵀF_c
        acc = f"l{i}"
        if p.k_physical:
            acc = g.chain(acc, [(-p.k_bb[i, j], u[j]) for j in range(nb) if p.k_bb[i, j] != 0.0])
        for lever, tot in e_terms[i]:
            acc = g.op("add", acc, tot) if lever is None else g.op("fma", lever, tot, acc)
        e.append(acc)
    w = {}
    if not p.k_physical:  # before g: u_b is not held through it (register pressure)
        for j in (j for j in range(nb) if np.any(p.k_bb[:, j] != 0)):  # w = P⁻¹ u_b
            w[j] = g.chain(None, [(p.P_inv[j, i], u[i]) for i in range(nb) if p.P_inv[j, i]])
    gq = []
    for j in range(k):  # g_j = f_q − ω_j² q_j − 2ξ_jω_j q̇_j
        qd = g.op("load", "y", n + nb + j)
        g.ops.append(("store", "", "f", nb + j, qd))  # q̇ passes through: stored now, not held to the end
        acc = g.op("fma", float(-p.damping[j]), qd, f"l{nb + j}") if p.damping[j] else f"l{nb + j}"
        acc = g.op("fma", float(-p.omega_sq[j]), g.op("load", "y", nb + j), acc) if p.omega_sq[j] else acc
        gq.append(g.chain(acc, q_terms[j]))  # then friction, contact by contact (kernel._modal_friction)
    h = []
    for i in range(nb):  # h_i = (Pᵀ e)_i − (K̃ w)_i − (M̃_bq g)_i
        acc = e[i] if p.identity else g.chain(None, [(p.P[j, i], e[j]) for j in range(nb) if p.P[j, i]])
        if not p.k_physical:
            acc = g.chain(acc, [(-p.k_bb[i, j], w[j]) for j in range(nb) if p.k_bb[i, j] != 0.0])
        h.append(g.chain(acc, [(-p.m_bq[i, j], gq[j]) for j in range(k) if p.m_bq[i, j] != 0.0]))
    a = [g.chain(None, [(p.s_inv[i, j], h[j]) for j in range(nb) if p.s_inv[i, j]]) for i in range(nb)]  # S̃⁻¹ h
    for i in range(nb):  # ü_b = P ẅ
        g.ops.append(
            (
                "store",
                "",
                "f",
                n + i,
                a[i] if p.identity else g.chain(None, [(p.P[i, j], a[j]) for j in range(nb) if p.P[i, j]]),
            )
        )
    for j in range(k):  # q̈ = g − M̃_qb ẅ
        g.ops.append(
            (
                "store",
                "",
                "f",
                n + nb + j,
                g.chain(gq[j], [(-p.m_bq[i, j], a[i]) for i in range(nb) if p.m_bq[i, j] != 0.0]),
            )
        )
    return g.ops


HEADER = '''"""Generated by solver.ride.spatial.codegen for one sled (plan: {kind}); do not edit."""
import math

from numba import njit

from solver.ride.spatial.integrator import (
    S_A, S_V, S_X, contact_segments, correct, fill_moved_rails, observe, predict, record, rk4_combine, rk4_stage,
)
from solver.ride.spatial.lanes_ir import lane_intrinsic, pece_intrinsic
from solver.ride.spatial.kernel import P_ABS, P_SIGNED, P_TIME, RESULTANT_PEAK
from solver.ride.spatial.observe_ir import observe_intrinsic

_jit = njit(cache=True, nogil=True, _nrt=False)
_inline = njit(cache=True, nogil=True, _nrt=False, inline="always")

'''

EVALUATE = """
_lean = lane_intrinsic(PROGRAM, full=False)
_full = lane_intrinsic(PROGRAM, full=True)


@_inline
def evaluate(y, f, rails, ws, acc, tag, v, fraction, load, contacts, mats, full):
    if full:
        _full(y, f, rails, ws, tag, v, fraction, load)
    else:
        _lean(y, f, rails, ws, tag, v, fraction, load)

"""

PECE = """
_step = pece_intrinsic(PROGRAM, {rows})


@_inline
def pece(y, yp, fp, f0, f1, f2, f3, rails, ws, acc, tag, v, c, fraction, load, contacts, mats):
    _step(y, fp, f0, f1, f2, f3, rails, ws, tag, v, c, fraction, load)

"""


def module_source(p: Plan, contacts: np.ndarray, slipper_of, lateral, kind: str, loop: tuple[str, ...]) -> str:
    """The generated module: the program, its ``evaluate``, the fused ``pece`` step (but for the
    ``unfused`` kernel, whose ``loop`` brings the integrator's phase-by-phase one), the vector
    ``observe`` (``observe_ir``; ``unfused`` keeps ``kernel.observe``) and ``loop`` (the
    integrator's source of ``_at``, ``_rk4_start`` and ``_ride_batch``) around them."""
    ops = ",\n    ".join(repr(op) for op in program(p, contacts))
    n = p.m_bq.shape[0] + p.m_bq.shape[1]
    fused = ""
    if kind != "unfused":
        fused = PECE.format(rows=2 * n) + observe_ir.observe_source(
            slipper_of, lateral, contacts[:, C.C_INVK], int(np.max(slipper_of, initial=-1)) + 1, n
        )
    return HEADER.format(kind=kind) + f"PROGRAM = [\n    {ops},\n]\n" + EVALUATE + fused + "\n\n".join(loop)


def inlined_fingerprint() -> str:
    digest = hashlib.sha256(f"numba {numba.__version__} {sys.version} width {lanes_ir.WIDTH}".encode())
    for folder in INLINED_SOURCES:
        for path in sorted(folder.glob("*.py")):
            digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def module_dir() -> Path:
    """Where generated modules (and numba's caches of them, in their __pycache__) are kept:
    $SLEDYNE_KERNEL_DIR, else this package's __pycache__/generated, else the temporary directory."""
    for candidate in (os.environ.get("SLEDYNE_KERNEL_DIR"), HERE / "__pycache__" / "generated",
                      Path(tempfile.gettempdir()) / "sledyne-kernels"):  # fmt: skip
        if not candidate:
            continue
        path = Path(candidate)
        try:
            path.mkdir(parents=True, exist_ok=True)
            if os.access(path, os.W_OK):
                return path
        except OSError:
            continue
    raise OSError("no writable directory for the generated ride kernels")


_modules: dict[str, object] = {}
_lock = threading.Lock()


def load(contacts, slipper_of, lateral, mats, kind: str, loop: tuple[str, ...]):
    """The generated module for these arrays with ``loop`` pasted (its ``_ride_batch`` has
    ``integrator.ride_batch``'s signature), written and imported once per process, compiled once per
    sled, lane width and version of the sources."""
    key_material = hashlib.sha256("".join(loop).encode())
    for a in (contacts, slipper_of, lateral, *mats):
        key_material.update(np.ascontiguousarray(a).tobytes() + b"|")
    memo = kind + key_material.hexdigest()
    with _lock:
        if memo in _modules:
            return _modules[memo]
        p = plan(contacts, slipper_of, lateral, mats, "fast" if kind == "unfused" else kind)
        text = module_source(p, contacts, slipper_of, lateral, kind, loop)
        name = "sledyne_ride3d_" + hashlib.sha256((text + inlined_fingerprint()).encode()).hexdigest()[:24]
        path = module_dir() / f"{name}.py"
        if not path.exists() or path.read_text() != text:
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)  # atomic: another process may be reading it
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        module.plan = p
        _modules[memo] = module
        return module
