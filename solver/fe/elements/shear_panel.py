"""Shear panel (CSHEAR): NASTRAN-95's shear-only quadrilateral (Garvey's panel).

The panel carries a single generalized strain: the shear flow q, taken as constant in the
panel. Its corner forces act along the diagonals with magnitudes a_i q, and its compliance Z
comes from the shear strain energy of the panel, with Garvey's correction for non-parallel
sides (NASTRAN Theoretical Manual §5.3; the four cases below — parallelogram, one pair of
parallel sides, the other pair, general — are those of the manual). The stiffness is rank
one: K = b bᵀ / (2Z), b stacking a_i × (unit diagonal direction at corner i).
NASTRAN-95's panel has no extensional stiffness (its edges are carried by rods).
For a rectangle a×b this reduces to U = ½ G t a b γ² for a uniform shear strain γ.
"""

from __future__ import annotations

import numpy as np

from solver.fe.elements.base import (
    ElementBlock,
    check_coincident,
    lumped_translational,
    material_table,
    node_indices,
    require_positive,
)
from solver.fe.errors import ModelError
from solver.fe.model import StructuralModel

_PARALLEL_TOLERANCE = 0.1  # NASTRAN's test for "nearly parallel" sides


def _panel_frame(P: np.ndarray):
    """Local in-plane coordinates of the four corners (corner 1 at the origin, side 12 along x)."""
    d13, d24 = P[2] - P[0], P[3] - P[1]
    k = np.cross(d13, d24)
    kl = np.linalg.norm(k)
    if kl == 0:
        return None
    k /= kl
    v12 = P[1] - P[0]
    i = v12 - (v12 @ k) * k
    if np.linalg.norm(i) == 0:
        return None
    i /= np.linalg.norm(i)
    j = np.cross(k, i)
    xy = np.array([[(p - P[0]) @ i, (p - P[0]) @ j] for p in P])
    return xy, i, j, 0.5 * kl


def _compliance_factor(xy: np.ndarray, area: float, nuc: float) -> float:
    """Z·(2Gt): the panel's shear compliance per unit 1/(2Gt), Garvey's non-parallel-side terms included."""
    (x1, y1), (x2, _), (x3, y3), (x4, y4) = xy
    c23 = 2.0 / 3.0
    side12_34 = abs(y3 - y4) < abs(x3 - x4) * _PARALLEL_TOLERANCE
    side14_23 = abs(y4 * (x3 - x2) - y3 * x4) < abs(x4 * (x3 - x2) + y4 * y3) * _PARALLEL_TOLERANCE
    if side12_34 and side14_23:  # a parallelogram
        d = -0.5 * (x4 / y4 + (x3 - x2) / y3 + (y3 - y4) / (x3 - x4))
        return area * (1.0 + 2.0 * d * d * nuc)
    if side12_34:  # sides 12 and 34 parallel
        temp = y3 * x4 - y4 * (x3 - x2)
        yp = x2 * y3 * y4 / temp
        p = yp - np.array([y1, 0.0, y3, y4])
        xp = x2 * y3 * x4 / temp
        sa, c = (x2 - xp) / yp, (x1 - xp) / yp
        return p[0] * p[1] * area / (p[2] * p[3]) * (1.0 + c23 * nuc * (sa * sa + sa * c + c * c))
    if side14_23:  # sides 14 and 23 parallel
        d = -0.5 * (x4 / y4 + (x3 - x2) / y3)
        xq = x4 - y4 * (x3 - x4) / (y3 - y4)
        scale = 1.0 / np.sqrt(1.0 + d * d)
        p = (xq - np.array([x1, x2, x3, x4]) - d * np.array([y1, 0.0, y3, y4])) * scale
        b = ((xq - x4) * d + y4) / ((xq - x4) - y4 * d)
        return p[0] * p[1] * area / (p[2] * p[3]) * (1.0 + c23 * nuc * (b * b + b * d + d * d))
    xq = x4 - (x3 - x4) / (y3 - y4) * y4
    temp = y3 * x4 - y4 * (x3 - x2)
    xp, yp = x2 * y3 * x4 / temp, x2 * y3 * y4 / temp
    xl = np.hypot(xq - xp, yp)
    d = (xq - xp) / yp
    p = yp / xl * (xq - np.array([x1, x2, x3, x4]) - d * np.array([y1, 0.0, y3, y4]))
    c = xl / p[0] - d
    b = xl / p[3] - c
    a = xl / p[1] - d

    def g(u, w):
        return (u + w + c23 * (u**3 + w**3) + 0.2 * (u**5 + w**5)) * np.log(abs(u + w))

    f = (
        0.5
        * np.prod(p)
        / xl**2
        * (
            g(a, b)
            + g(c, d)
            - g(b, c)
            - g(d, a)
            + 0.1 * ((a * a - c * c) * (b**3 - d**3) + (b * b - d * d) * (a**3 - c**3))
            - 0.2 * ((a - c) * (b**4 - d**4) + (b - d) * (a**4 - c**4))
        )
    )
    return p[0] * p[1] / (p[2] * p[3]) * (area + 4.0 * nuc * (f - c23 * area))


def _corner_force_vector(P: np.ndarray, nu: float, source: str):
    """(b, Z·2Gt, area): b is the 12-vector of corner force directions per unit shear flow."""
    frame = _panel_frame(P)
    if frame is None:
        raise ModelError(f"{source}: degenerate panel geometry (collinear or coincident corners)")
    xy, i, j, area = frame
    (_, _), (x2, _), (x3, y3), (x4, y4) = xy
    # Interior angles must be below 180°: NASTRAN's convexity checks on the local corners.
    if y3 <= 0 or y4 <= 0 or x3 <= y3 * x4 / y4 or x4 >= x2 - (x2 - x3) * y4 / y3:
        raise ModelError(f"{source}: panel is not convex (an interior angle is 180° or more)")
    zf = _compliance_factor(xy, area, 1.0 / (1.0 + nu))
    l13, l24 = np.hypot(x3, y3), np.hypot(x4 - x2, y4)
    u = np.array([x3 / l13, (x4 - x2) / l24])
    w = np.array([y3 / l13, y4 / l24])
    temp = x4 * y3 - x3 * y4
    a1 = -0.5 * x2 * y4 * l13 / temp
    a2 = 0.5 * x2 * y3 * l24 / (temp - x2 * (y3 - y4))
    a = np.array([a1, a2, -a1, -a2])
    b = np.concatenate([a[c] * (u[c % 2] * i + w[c % 2] * j) for c in range(4)])
    return b, zf, area


def _panel_table(model: StructuralModel) -> tuple[np.ndarray, np.ndarray, list]:
    """The shear panels' node indices, ids, and each one's property."""
    panels = model.shear_panels
    props = {p.id: p for p in model.shear_properties}
    return (
        node_indices(model, [p.grids for p in panels]),
        np.array([p.id for p in panels]),
        [props[p.pid] for p in panels],
    )


def stiffness(model: StructuralModel) -> list[ElementBlock]:
    if not model.shear_panels:
        return []
    panels = model.shear_panels
    nodes, ids, prop = _panel_table(model)
    mat = material_table(model, [q.mid for q in prop], "shear")
    require_positive(mat["G"], ids, [p.source for p in panels], "shear panel material G")
    check_coincident(model.xyz[nodes], [p.grids for p in panels], [p.source or f"CSHEAR {p.id}" for p in panels])
    K = np.zeros((len(panels), 24, 24))
    t = np.array([q.t for q in prop])
    for e, panel in enumerate(panels):
        b, zf, _ = _corner_force_vector(model.xyz[nodes[e]], mat["nu"][e], panel.source or f"CSHEAR {panel.id}")
        z = zf / (2.0 * mat["G"][e] * t[e])
        bb = np.zeros(24)
        for c in range(4):
            bb[6 * c : 6 * c + 3] = b[3 * c : 3 * c + 3]
        K[e] = np.outer(bb, bb) / (2.0 * z)
    return [ElementBlock("shear", ids, nodes, K)]


def corner_areas(P: np.ndarray) -> np.ndarray:
    """(n_el, 4): area of the triangle at each corner and its two neighbours (NASTRAN's mass rule)."""
    areas = np.empty(P.shape[:2])
    for c in range(4):
        prev, here, nxt = P[:, (c - 1) % 4], P[:, c], P[:, (c + 1) % 4]
        areas[:, c] = 0.5 * np.linalg.norm(np.cross(nxt - here, prev - here), axis=1)
    return areas


def lumped_corner_masses(P: np.ndarray, mass_per_area: np.ndarray) -> np.ndarray:
    """NASTRAN-95's lumped quadrilateral mass: corner i gets μ (A_i + A)/6, A = total area."""
    Ai = corner_areas(P)
    A = 0.5 * Ai.sum(axis=1)  # the four corner triangles cover the quad twice
    return mass_per_area[:, None] * (Ai + A[:, None]) / 6.0


def mass(model: StructuralModel, lumped: bool = True) -> list[ElementBlock]:
    if not model.shear_panels:
        return []
    nodes, ids, prop = _panel_table(model)
    rho = material_table(model, [q.mid for q in prop], "shear")["rho"]
    mu = rho * np.array([q.t for q in prop]) + np.array([q.nsm for q in prop])
    # The panel's mass is lumped in NASTRAN-95 whatever COUPMASS says.
    return [ElementBlock("shear", ids, nodes, lumped_translational(lumped_corner_masses(model.xyz[nodes], mu)))]
