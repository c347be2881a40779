"""How each mode moves: kinetic-energy fractions by direction, and a plain-words kind.

The fractions use the lumped translational masses (the diagonal of M in basic), so for mode
j and direction d: f_d = Σ_i m_i φ_id² / Σ_i Σ_d m_i φ_id². The *vertical participation* of
the CLI and of the modal model is f_z (basic z is up, docs/design.md §3).
"""

from __future__ import annotations

import numpy as np

from solver.fe.modal import ModalResult

KIND_THRESHOLD = 0.6


def direction_fractions(result: ModalResult) -> np.ndarray:
    """(k, 3) translational kinetic-energy fractions along basic x, y, z for each mode."""
    m = result.system.mass_diagonal_basic.reshape(-1, 6)[:, :3]
    phi = result.shapes.reshape(-1, 6, result.n_modes)[:, :3, :]
    energy = np.einsum("gd,gdk->kd", m, phi**2)
    total = energy.sum(axis=1, keepdims=True)
    return np.divide(energy, total, out=np.zeros_like(energy), where=total > 0)


def mode_kinds(result: ModalResult) -> list[str]:
    """'vertical bending', 'torsion', 'lateral (in-plane)', 'axial', 'rigid' or 'mixed' per mode.

    The label is the direction holding at least ``KIND_THRESHOLD`` of the mode's translational
    kinetic energy ("vertical bending" for z: the sled's vertical modes; "lateral (in-plane)"
    for y: the thesis's in-plane modes). A mostly vertical mode whose vertical motion is
    antisymmetric across the sled's centre plane (``vertical_symmetry`` < -0.5) is "torsion":
    on a symmetric sled it does not couple to bounce or pitch, so the ride cannot excite it.
    """
    fr = direction_fractions(result)
    symmetry = vertical_symmetry(result)
    kinds = []
    for j in range(result.n_modes):
        fx, fy, fz = fr[j]
        if result.rigid[j]:
            kinds.append("rigid")
        elif fz >= KIND_THRESHOLD:
            kinds.append("torsion" if symmetry[j] < -0.5 else "vertical bending")
        elif fy >= KIND_THRESHOLD:
            kinds.append("lateral (in-plane)")
        elif fx >= KIND_THRESHOLD:
            kinds.append("axial")
        else:
            kinds.append("mixed")
    return kinds


def vertical_symmetry(result: ModalResult) -> np.ndarray:
    """Per mode, Σ m w(p) w(p') / Σ m w² over grids p and their mirror images p' across the
    mass-weighted centre plane y = y_c: +1 symmetric vertical motion, -1 antisymmetric; NaN
    when the model is not mirror-symmetric (fewer than 90 % of the massive grids have a mirror)."""
    model = result.system.model
    m = result.system.mass_diagonal_basic.reshape(-1, 6)[:, 2]
    xyz = model.xyz
    massive = np.flatnonzero(m > 0)
    nan = np.full(result.n_modes, np.nan)
    if massive.size == 0:
        return nan
    yc = np.average(xyz[massive, 1], weights=m[massive])
    size = float(np.ptp(xyz, axis=0).max()) or 1.0
    key = {tuple(np.round(p / (1e-6 * size)).astype(np.int64)): i for i, p in enumerate(xyz)}
    mirror = np.full(len(xyz), -1)
    for i in massive:
        p = xyz[i].copy()
        p[1] = 2 * yc - p[1]
        mirror[i] = key.get(tuple(np.round(p / (1e-6 * size)).astype(np.int64)), -1)
    paired = massive[mirror[massive] >= 0]
    if paired.size < 0.9 * massive.size:
        return nan
    w = result.shapes.reshape(-1, 6, result.n_modes)[:, 2, :]
    num = np.einsum("p,pk,pk->k", m[paired], w[paired], w[mirror[paired]])
    den = np.einsum("p,pk->k", m[paired], w[paired] ** 2)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)
