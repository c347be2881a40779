"""Plate bending with transverse shear (Reissner-Mindlin), MITC-class so thin plates do not lock.

Local DOFs per node: (w, θx, θy) with the right-hand rule, so the slopes are β_x = θy,
β_y = -θx; curvatures κx = ∂θy/∂x, κy = -∂θx/∂y, κxy = ∂θy/∂y - ∂θx/∂x; shear strains
γxz = ∂w/∂x + θy, γyz = ∂w/∂y - θx.

The transverse shear strains are not taken from the displacement interpolation directly
(which locks as t → 0) but from covariant components tied at edge points:

- MITC4 (Dvorkin & Bathe 1984): γ_ξ tied at (0, ±1), γ_η at (±1, 0), linear between;
- MITC3 (Lee & Bathe 2004): γ_r = γ_r⁽¹⁾ + c s, γ_s = γ_s⁽²⁾ − c r with tying points
  (1) = (½, 0), (2) = (0, ½), (3) = (½, ½), and c = (γ_r⁽³⁾ − γ_r⁽¹⁾) − (γ_s⁽³⁾ − γ_s⁽²⁾).

Covariant γ_a = ∂w/∂a + (∂x/∂a) θy − (∂y/∂a) θx; Cartesian γ = J⁻¹ (γ_ξ, γ_η).
Shear-rigid sections (MID3 blank) use the discrete Kirchhoff elements of ``kirchhoff_plate``.
"""

from __future__ import annotations

import numpy as np

from solver.fe.elements.membrane import GAUSS_2, plane_stress, quad_jacobian, quad_shape_derivatives, quad_shapes


def bending_rigidity(E, nu, inertia) -> np.ndarray:
    """(n_el, 3, 3) D_b = E I/(1-ν²)·[[1,ν,0],[ν,1,0],[0,0,(1-ν)/2]]; I per unit width.

    The plane-stress rigidity with I in place of t: the same matrix, on curvatures.
    """
    return plane_stress(E, nu, inertia)


def _curvature_rows(dxy: np.ndarray) -> np.ndarray:
    """(n_el, 3, 3n) B_b on (w, θx, θy) per node."""
    n_el, _, n = dxy.shape
    B = np.zeros((n_el, 3, 3 * n))
    B[:, 0, 2::3] = dxy[:, 0]
    B[:, 1, 1::3] = -dxy[:, 1]
    B[:, 2, 1::3] = -dxy[:, 0]
    B[:, 2, 2::3] = dxy[:, 1]
    return B


def _covariant_shear_row(dN_da: np.ndarray, N: np.ndarray, x_a: np.ndarray, y_a: np.ndarray) -> np.ndarray:
    """(n_el, 3n) row of γ_a = ∂w/∂a + x_a θy − y_a θx at one point."""
    n_el, n = x_a.shape[0], N.shape[-1]
    row = np.zeros((n_el, 3 * n))
    row[:, 0::3] = dN_da
    row[:, 1::3] = -y_a[:, None] * N
    row[:, 2::3] = x_a[:, None] * N
    return row


def _quad_covariant(xy: np.ndarray, xi: float, eta: float, direction: int) -> np.ndarray:
    dxi, deta = quad_shape_derivatives(xi, eta)
    d = dxi if direction == 0 else deta
    J = quad_jacobian(xy, xi, eta)[0]
    return _covariant_shear_row(
        np.broadcast_to(d, (xy.shape[0], 4)), quad_shapes(xi, eta), J[:, direction, 0], J[:, direction, 1]
    )


def mitc4(xy: np.ndarray, Db: np.ndarray, shear: np.ndarray) -> np.ndarray:
    """(n_el, 12, 12) on (w, θx, θy) × 4 nodes. ``shear`` is G·ts (force/length) per element."""
    n_el = xy.shape[0]
    tie_xi = [_quad_covariant(xy, 0.0, e, 0) for e in (-1.0, 1.0)]  # B (η=-1), D (η=+1)
    tie_eta = [_quad_covariant(xy, x, 0.0, 1) for x in (-1.0, 1.0)]  # A (ξ=-1), C (ξ=+1)
    K = np.zeros((n_el, 12, 12))
    for xi in GAUSS_2:
        for eta in GAUSS_2:
            J, det, dxy = quad_jacobian(xy, xi, eta)
            Bb = _curvature_rows(dxy)
            g_xi = 0.5 * (1 - eta) * tie_xi[0] + 0.5 * (1 + eta) * tie_xi[1]
            g_eta = 0.5 * (1 - xi) * tie_eta[0] + 0.5 * (1 + xi) * tie_eta[1]
            Bs = np.linalg.solve(J, np.stack([g_xi, g_eta], axis=1))
            w = det[:, None, None]
            K += w * np.einsum("eai,eab,ebj->eij", Bb, Db, Bb)
            K += w * shear[:, None, None] * np.einsum("eai,eaj->eij", Bs, Bs)
    return K


def mitc3(xy: np.ndarray, Db: np.ndarray, shear: np.ndarray) -> np.ndarray:
    """(n_el, 9, 9) on (w, θx, θy) × 3 nodes; nodes at (r, s) = (0,0), (1,0), (0,1)."""
    n_el = xy.shape[0]
    x, y = xy[:, :, 0], xy[:, :, 1]
    J = np.stack(
        [np.stack([x[:, 1] - x[:, 0], y[:, 1] - y[:, 0]], -1), np.stack([x[:, 2] - x[:, 0], y[:, 2] - y[:, 0]], -1)], 1
    )
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    dnat = np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])
    dxy = np.linalg.solve(J, np.broadcast_to(dnat, (n_el, 2, 3)))

    def shapes(r, s):
        return np.array([1 - r - s, r, s])

    def cov(r, s, a):
        return _covariant_shear_row(np.broadcast_to(dnat[a], (n_el, 3)), shapes(r, s), J[:, a, 0], J[:, a, 1])

    g_r1, g_s2 = cov(0.5, 0.0, 0), cov(0.0, 0.5, 1)
    c = (cov(0.5, 0.5, 0) - g_r1) - (cov(0.5, 0.5, 1) - g_s2)
    Bb = _curvature_rows(dxy)
    area = 0.5 * det
    K = area[:, None, None] * np.einsum("eai,eab,ebj->eij", Bb, Db, Bb)
    # The assumed shear is linear: the three mid-side points integrate its square exactly.
    for r, s in ((0.5, 0.0), (0.5, 0.5), (0.0, 0.5)):
        Bs = np.linalg.solve(J, np.stack([g_r1 + c * s, g_s2 - c * r], axis=1))
        K += (area / 3.0)[:, None, None] * shear[:, None, None] * np.einsum("eai,eaj->eij", Bs, Bs)
    return K
