"""Normal modes: K φ = ω² M φ on the constrained model, by shift-invert Lanczos.

ARPACK (``scipy.sparse.linalg.eigsh``, mode 3) works with (K − σM)⁻¹M, factored once by our
own SuperLU call so the factor's singularity diagnostics apply. A small negative shift keeps
K − σM factorizable for free-free models (rigid-body modes come out near zero) and lets M be
semi-definite (massless rotations of a lumped-mass model are fine). Every result is checked:
mass-orthogonality of the modes and the residual ‖Kφ − ω²Mφ‖/‖Kφ‖ are reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.fe.assembly import AssembledSystem, assemble
from solver.fe.constraints import Constraints, build_constraints
from solver.fe.errors import ModelError
from solver.fe.factor import factorize
from solver.fe.model import StructuralModel
from solver.fe.static import reduced_dof_names

DEFAULT_MODES = 10
NEGATIVE_SHIFT_HZ = 0.1  # σ = −(2π·0.1 Hz)²: below any structural mode, away from rigid ones
MAX_RESIDUAL = 1.0e-6  # a mode worse than this is not a mode (see _result)
RIGID_RATIO = 1.0e-12  # |ω²| below this × the stiffness/mass scale of the model counts as rigid (round-off is ~1e-16)


@dataclass(frozen=True)
class ModalResult:
    frequencies_hz: np.ndarray  # (k,), rigid-body modes reported as 0
    eigenvalues: np.ndarray  # ω² (k,), as computed (rigid ones may be ±tiny)
    shapes_cd: np.ndarray  # (n_dof, k) displacement-system components
    shapes: np.ndarray  # (n_dof, k) basic components
    generalized_mass: np.ndarray  # φᵀ M φ over all DOFs
    rigid: np.ndarray  # bool (k,)
    orthogonality_error: float  # max |φ_iᵀ M φ_j| / √(M_ii M_jj), i ≠ j
    residuals: np.ndarray  # ‖Kφ − ω²Mφ‖ / ‖Kφ‖ per mode
    normalization: str
    constraints: Constraints
    system: AssembledSystem
    notes: list[str] = field(default_factory=list)

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_hz)

    def grid_shape(self, j: int) -> np.ndarray:
        """(n_grids, 6) basic components of mode j."""
        return self.shapes[:, j].reshape(-1, 6)


def solve_modes(
    model: StructuralModel,
    n_modes: int | None = None,
    *,
    spc_set: int | None = None,
    method: int | None = None,
    constrained: dict[int, str] | None = None,
    use_case_spc: bool = True,
    normalization: str | None = None,
    system: AssembledSystem | None = None,
) -> ModalResult:
    """The lowest modes of the model (or those of an EIGR/EIGRL window).

    Defaults come from the deck: case control SPC and METHOD, the method's count, window and
    normalization; ``n_modes`` overrides the count. ``constrained`` adds constraints
    (grid → components), e.g. the slipper support points → "123".
    """
    system = system or assemble(model)
    spc = spc_set if spc_set is not None else (model.case.spc if use_case_spc else None)
    cons = build_constraints(model, system.K, system.M, spc_set=spc, extra=constrained)
    method_id = method if method is not None else model.case.method
    eig = model.eigen_methods.get(method_id) if method_id is not None else None
    if method_id is not None and eig is None:
        raise ModelError(f"eigenvalue method {method_id} (case control METHOD) is not defined by an EIGR/EIGRL card")
    # NASTRAN's INV semantics: ND roots from F1 up (F2 does not cut them off); with no ND,
    # every root in [F1, F2].
    count = n_modes or (eig.n_modes if eig else None)
    f_min = eig.f_min_hz if eig and eig.f_min_hz else None
    f_max = eig.f_max_hz if eig and eig.f_max_hz and count is None else None
    if count is None and f_max is None:
        count = DEFAULT_MODES
    norm = normalization or (eig.normalization if eig else "max")

    K, M = cons.reduce(system.K), cons.reduce(system.M)
    if M.nnz == 0 or not np.any(M.diagonal() > 0):
        raise ModelError("the model has no mass on its free DOFs: modes need mass (MAT1 RHO, NSM, CONM2)")
    lam, vec = _lanczos(K, M, count, f_min, f_max, reduced_dof_names(model, cons))
    return _result(model, system, cons, K, M, lam, vec, norm)


def _shift(f_min: float | None) -> float:
    if f_min and f_min > 0:
        return (2 * np.pi * f_min) ** 2 * 0.99
    return -((2 * np.pi * NEGATIVE_SHIFT_HZ) ** 2)


def _lanczos(K, M, count, f_min, f_max, describe):
    n = K.shape[0]
    n_mass = int(np.count_nonzero(M.diagonal() > 0))
    want = min(count or DEFAULT_MODES, n_mass, n)
    if want < 1:
        raise ModelError("the model has too few free, massive DOFs for a modal analysis")
    sigma = _shift(f_min)
    lam, vec = _window(K, M, want, sigma, f_min, f_max, n_mass, describe)
    rigid = np.abs(lam) < RIGID_RATIO * _stiffness_mass_scale(K, M)
    if rigid.any() and not rigid.all() and not f_min:
        # Rigid modes have 1/(λ−σ) ≈ 1/|σ|, far above the elastic ones: a Krylov basis then
        # carries the elastic components only to round-off × that ratio. Re-shift to a tenth
        # of the first elastic root so both are resolved.
        sigma = -0.1 * lam[~rigid][0]
        lam, vec = _window(K, M, want, sigma, f_min, f_max, n_mass, describe)
    if f_max is not None:
        keep = lam <= (2 * np.pi * f_max) ** 2
        lam, vec = lam[keep], vec[:, keep]
    if count:
        lam, vec = lam[:count], vec[:, :count]
    return lam, vec


def _stiffness_mass_scale(K, M) -> float:
    d = M.diagonal() > 0
    return float(np.median(K.diagonal()[d] / M.diagonal()[d]))


def _window(K, M, want, sigma, f_min, f_max, n_mass, describe):
    """Roots nearest σ, sorted; grown until an EIGR window's upper frequency is passed."""
    n = K.shape[0]
    factor = factorize(K - sigma * M, describe, check=False, what="shifted stiffness (K − σM)")
    while True:
        lam, vec = _eigsh(K, M, want, sigma, factor, n)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        if f_min:
            keep = lam >= (2 * np.pi * f_min) ** 2 * (1 - 1e-9)
            lam, vec = lam[keep], vec[:, keep]
        if f_max is None or lam.size == 0 or lam[-1] >= (2 * np.pi * f_max) ** 2 or want >= min(n_mass, n):
            return lam, vec
        want = min(2 * want, n_mass, n)  # the window holds more roots: ask for more


DENSE_FALLBACK_DOFS = 3000  # a dense n × n solve of at most 72 MB when ARPACK fails


def _eigsh(K, M, k, sigma, factor, n):
    if k >= n - 1 or n <= 60:
        return _dense(K, M, k, sigma, factor)
    try:
        # A fixed starting vector: ARPACK's default is random, and modes that differ in their last
        # bits would make rides differ too — results must be reproducible bit for bit.
        v0 = np.random.default_rng(0).standard_normal(n)
        return spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=factor.operator(), tol=1e-12, v0=v0)
    except spla.ArpackError as exc:  # ArpackNoConvergence too
        # Asked for nearly as many roots as the operator's rank (the massive DOFs), ARPACK cannot
        # build its Arnoldi basis (error -9999); a problem this size is solved dense instead.
        if n <= DENSE_FALLBACK_DOFS:
            return _dense(K, M, k, sigma, factor)
        raise ModelError(f"eigenvalue extraction failed for {k} modes ({exc}); ask for fewer") from None


def _dense(K, M, k, sigma, factor):
    """Small problems: the shift-inverted operator in dense form, then M-orthonormalized modes."""
    Md = M.toarray()
    C = factor.solve(Md)
    mu, X = np.linalg.eig(C)
    order = np.argsort(-np.abs(mu))[:k]
    X = np.real(X[:, order])
    # Re-orthonormalize in the M inner product (eig does not for repeated roots).
    G = X.T @ Md @ X
    L = np.linalg.cholesky(G + 1e-300 * np.eye(k))
    X = np.linalg.solve(L, X.T).T
    Kd = K.toarray()
    lam2, Y = np.linalg.eigh(X.T @ Kd @ X)
    return lam2, X @ Y


def _normalize(phi_cd: np.ndarray, M: sp.spmatrix, how: str) -> np.ndarray:
    if how == "mass":
        gm = np.einsum("ij,ij->j", phi_cd, M @ phi_cd)
        return phi_cd / np.sqrt(gm)
    idx = np.argmax(np.abs(phi_cd), axis=0)
    return phi_cd / phi_cd[idx, np.arange(phi_cd.shape[1])]


def _result(model, system, cons, K, M, lam, vec, norm) -> ModalResult:
    scale = _stiffness_mass_scale(K, M)
    rigid = np.abs(lam) < RIGID_RATIO * scale
    # Residual relative to the size of the terms; a rigid mode (ω² ≈ 0) is judged by ‖Kφ‖
    # against the round-off floor of K itself instead.
    Kv, Mv = K @ vec, (M @ vec) * lam
    scale_K = np.abs(K.diagonal()).max() * np.linalg.norm(vec, axis=0)
    resid = np.where(
        rigid,
        np.linalg.norm(Kv, axis=0) / scale_K * 1e3,
        np.linalg.norm(Kv - Mv, axis=0) / np.maximum(np.linalg.norm(Kv, axis=0), 1e-300),
    )
    bad = np.flatnonzero(resid > MAX_RESIDUAL)
    if bad.size:
        j = int(bad[0])
        where = reduced_dof_names(model, cons)(int(np.argmax(np.abs(vec[:, j]))))
        raise ModelError(
            f"the eigen-solution is not accurate (residual {resid[j]:.1e} for mode {j + 1}, largest at {where}): "
            "the model has a motion with neither stiffness nor mass — e.g. a line of bars free to spin about "
            "its own axis with lumped (translational) mass only; constrain that motion or give it inertia"
        )
    phi_cd = _normalize(cons.T @ vec, system.M, norm)
    gm = np.einsum("ij,ij->j", phi_cd, system.M @ phi_cd)
    G = phi_cd.T @ (system.M @ phi_cd)
    d = np.sqrt(np.abs(np.diag(G)))
    off = np.abs(G) / np.outer(d, d)
    np.fill_diagonal(off, 0.0)
    freqs = np.where(rigid, 0.0, np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi))
    notes = cons.report()
    if rigid.any():
        notes.append(f"{int(rigid.sum())} rigid-body (zero-frequency) mode(s)")
    return ModalResult(
        frequencies_hz=freqs,
        eigenvalues=lam,
        shapes_cd=phi_cd,
        shapes=system.basic(phi_cd),
        generalized_mass=gm,
        rigid=rigid,
        orthogonality_error=float(off.max()) if off.size else 0.0,
        residuals=resid,
        normalization=norm,
        constraints=cons,
        system=system,
        notes=notes,
    )
