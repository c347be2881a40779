"""Craig–Bampton reduction at the slippers: the 3-D ride's structural model (docs/design.md §12).

The boundary DOFs b are the directions the railhead restrains at each slipper grid (vertical T3,
lateral T2, roll R1 for a pad width). The basis is T = [Ψ Φ]:

- constraint modes Ψ: the static shape for a unit displacement of one boundary DOF, the others
  held (K_ii Ψ_i = −K_ib), so u_b are physical coordinates the slipper laws act on directly;
- fixed-interface modes Φ: the lowest modes with every boundary DOF held, mass-normalized. Rigid
  motions the boundary does not restrain (fore-aft always, since slippers slide downtrack; sway and
  yaw when no slipper is lateral) come out of the same eigenproblem as zero-frequency modes and stay
  in Φ as such.

M_r = Tᵀ M T and K_r = Tᵀ K T use the full mass matrix (every component, CONM2 offsets and rotary
inertia), so the rigid–elastic coupling is complete where the planar model (eq. 10) sums vertical
components only. Craig & Bampton, "Coupling of substructures for dynamic analyses", AIAA J. 6(7), 1968.

The deck's case-control SPC normally holds the slippers (the thesis's modes, §II); those holds on
the slipper grids' translations are released here, and reported, since the slippers are the ride's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from solver.fe.assembly import AssembledSystem, assemble
from solver.fe.constraints import Constraints, build_constraints
from solver.fe.errors import ModelError
from solver.fe.factor import factorize
from solver.fe.modal import solve_modes
from solver.fe.model import StructuralModel
from solver.fe.static import reduced_dof_names

MAX_UNRESTRAINED_RIGID = 6  # a body has six rigid motions: ask the eigensolver for that many more
COMPONENT_LABELS = {1: "x", 2: "y", 3: "z", 4: "rx", 5: "ry", 6: "rz"}


@dataclass(frozen=True)
class BoundaryDof:
    """One restrained direction at a slipper: ``component`` 1-6 of ``grid`` in basic axes."""

    slipper: str
    grid: int
    component: int

    @property
    def label(self) -> str:
        return f"{self.slipper}.{COMPONENT_LABELS[self.component]}"


@dataclass(frozen=True)
class CraigBamptonModel:
    """The reduced sled: coordinates η = (u_b, q), its mass and stiffness, and its basis.

    ``basis`` maps η to every grid's six basic components (u = Ψ u_b + Φ q), for recovery.
    ``frequencies_hz`` and ``rigid`` describe the fixed-interface modes (q's), in order.
    """

    units: str
    boundary: tuple[BoundaryDof, ...]
    mass: np.ndarray  # M_r (n, n)
    stiffness: np.ndarray  # K_r (n, n)
    basis: np.ndarray  # (n_grids·6, n), basic components
    grids: tuple[int, ...]  # grid ids in basis row order (six rows each)
    frequencies_hz: np.ndarray  # fixed-interface modes, 0 for the unrestrained rigid motions
    rigid: np.ndarray  # bool, per fixed-interface mode
    rigid_motions: tuple[str, ...] = ()  # what each rigid mode is: "x", "y", "z", "rx", "ry", "rz" (about the cg)
    translation_inertia: np.ndarray | None = None  # (n, 3) Tᵀ M 1_a: −a·column a is a uniform acceleration's load
    rigid_coordinates: np.ndarray | None = None  # (n, 6) η of unit x, y, z translations and rotations about the cg
    notes: list[str] = field(default_factory=list)

    @property
    def n_boundary(self) -> int:
        return len(self.boundary)

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_hz)

    def grid_rows(self, grid: int) -> slice:
        """Rows of ``basis`` holding ``grid``'s six components."""
        i = self.grids.index(grid)
        return slice(6 * i, 6 * i + 6)


def slipper_boundary(slipper_grids: dict[str, int], components: str = "3") -> tuple[BoundaryDof, ...]:
    """Boundary DOFs of every slipper in the same directions (e.g. "3" vertical, "23" and lateral)."""
    return tuple(BoundaryDof(name, grid, int(c)) for name, grid in slipper_grids.items() for c in components)


def reduce_at_slippers(
    model: StructuralModel,
    boundary: tuple[BoundaryDof, ...],
    n_modes: int = 20,
    *,
    use_case_spc: bool = True,
) -> CraigBamptonModel:
    """The Craig–Bampton model of ``model`` with ``boundary`` and ``n_modes`` elastic fixed-interface
    modes (plus the rigid motions the boundary leaves free)."""
    _check_boundary(model, boundary)
    free_model, notes = _released(model, boundary) if use_case_spc else (model, [])
    system = assemble(free_model)
    spc = free_model.case.spc if use_case_spc else None
    cons = build_constraints(free_model, system.K, system.M, spc_set=spc)
    b_cols = _boundary_columns(model, cons, boundary)
    fixed = solve_modes(
        free_model,
        n_modes + MAX_UNRESTRAINED_RIGID,
        constrained=_held(boundary),
        use_case_spc=use_case_spc,
        normalization="mass",
        system=system,
    )
    keep = np.flatnonzero(fixed.rigid)
    elastic = np.flatnonzero(~fixed.rigid)[:n_modes]
    if elastic.size < n_modes:
        raise ModelError(f"only {elastic.size} fixed-interface modes could be extracted, {n_modes} were asked for")
    rigid_cd, rigid_names = _aligned_rigid(model, system, fixed.shapes_cd[:, keep])
    phi = np.hstack([rigid_cd, fixed.shapes_cd[:, elastic]])
    order = np.concatenate([keep, elastic])
    psi = _constraint_modes(free_model, system, cons, b_cols, rigid_cd)
    basis_cd = np.hstack([psi, phi])
    G = rigid_motions(free_model, system)
    M = _symmetric(basis_cd.T @ (system.M @ basis_cd))
    K = _symmetric(basis_cd.T @ (system.K @ basis_cd))
    if keep.size:
        notes.append(
            "rigid motions the slippers do not restrain, kept as zero-frequency coordinates: " + ", ".join(rigid_names)
        )
    return CraigBamptonModel(
        units=model.units,
        boundary=tuple(boundary),
        mass=M,
        stiffness=K,
        basis=system.basic(basis_cd),
        grids=tuple(g.id for g in model.grids),
        frequencies_hz=fixed.frequencies_hz[order],
        rigid=fixed.rigid[order],
        rigid_motions=tuple(rigid_names),
        translation_inertia=basis_cd.T @ (system.M @ G[:, :3]),
        rigid_coordinates=_coordinates_of(system.basic(basis_cd), system.basic(G)),
        notes=notes + fixed.notes,
    )


def _check_boundary(model: StructuralModel, boundary: tuple[BoundaryDof, ...]) -> None:
    if not boundary:
        raise ModelError("a Craig–Bampton reduction needs at least one boundary DOF")
    seen = set()
    for b in boundary:
        if b.grid not in model.grid_index:
            raise ModelError(f"slipper {b.slipper}: grid {b.grid} is not in the model")
        if b.component not in COMPONENT_LABELS:
            raise ModelError(f"slipper {b.slipper}: component {b.component} is not 1-6")
        if model.grids[model.grid_index[b.grid]].cd != 0:
            raise ModelError(
                f"slipper {b.slipper}: grid {b.grid} has displacement system "
                f"{model.grids[model.grid_index[b.grid]].cd}; a slipper grid's directions must be the basic axes"
            )
        if (b.grid, b.component) in seen:
            raise ModelError(f"slipper {b.slipper}: grid {b.grid} component {b.component} is a boundary DOF twice")
        seen.add((b.grid, b.component))


def _held(boundary) -> dict[int, str]:
    held: dict[int, str] = {}
    for b in boundary:
        held[b.grid] = held.get(b.grid, "") + str(b.component)
    return held


def _released(model: StructuralModel, boundary) -> tuple[StructuralModel, list[str]]:
    """The model with the case SPC's holds on the slipper grids' translations removed."""
    grids = {b.grid for b in boundary}
    released = []
    sets = {}
    for sid, entries in model.spc_sets.items():
        kept = []
        for e in entries:
            if e.grid in grids and e.value == 0.0:
                rest = "".join(c for c in e.components if c not in "123")
                if rest != e.components:
                    released.append(f"{e.grid} {''.join(c for c in e.components if c in '123')}")
                if rest:
                    kept.append(e.model_copy(update={"components": rest}))
            else:
                kept.append(e)
        sets[sid] = kept
    notes = [f"SPC holds on slipper grids released for the reduction: {', '.join(released)}"] if released else []
    return model.model_copy(update={"spc_sets": sets}), notes


def _boundary_columns(model: StructuralModel, cons: Constraints, boundary) -> np.ndarray:
    """The free-set column of each boundary DOF (it must be a free DOF of its own)."""
    rows, by_col = cons.T.tocsr(), cons.T.tocsc()
    cols = []
    for b in boundary:
        dof = 6 * model.grid_index[b.grid] + b.component - 1
        col = rows[dof].indices
        if cons.fixed[dof] or len(col) != 1 or by_col[:, col[0]].nnz != 1:
            raise ModelError(
                f"slipper {b.slipper}: grid {b.grid} component {b.component} is constrained in the model "
                "(SPC, GRID PS or automatically); a slipper direction must be free"
            )
        cols.append(int(col[0]))
    return np.array(cols)


def _constraint_modes(model, system: AssembledSystem, cons: Constraints, b_cols, rigid_cd) -> np.ndarray:
    """Ψ (n_dof × n_b): unit boundary displacements, interior in static equilibrium.

    Where the held boundary leaves rigid motions R free, K_ii is singular. Holding extra interior
    DOFs s (pivots of R, so R_s is invertible) gives a solution with zero reactions at s — the load
    of a boundary displacement does no work on a rigid motion, Rᵀ K u = 0 — hence one of K_ii x = −K_ib.
    Ψ is then made M-orthogonal to R (the span [Ψ Φ] is the same)."""
    K = cons.reduce(system.K).tocsc()
    n_f = K.shape[0]
    interior = np.setdiff1d(np.arange(n_f), b_cols)
    rigid_f = cons.T.T @ rigid_cd if rigid_cd.size else np.zeros((n_f, 0))
    supports = _rigid_supports(rigid_f[interior]) if rigid_cd.size else np.zeros(0, dtype=int)
    solve_at = np.setdiff1d(np.arange(interior.size), supports)
    rows = interior[solve_at]
    describe = reduced_dof_names(model, cons)
    factor = factorize(K[rows][:, rows], lambda i: describe(int(rows[i])), what="interior stiffness (slippers held)")
    psi_f = np.zeros((n_f, len(b_cols)))
    psi_f[b_cols, np.arange(len(b_cols))] = 1.0
    psi_f[rows] = -factor.solve(K[rows][:, b_cols].toarray())
    psi = cons.T @ psi_f
    if rigid_cd.size:
        psi -= rigid_cd @ (rigid_cd.T @ (system.M @ psi))  # rigid_cd is mass-normalized
    return psi


def _rigid_supports(rigid_interior: np.ndarray) -> np.ndarray:
    """Interior rows that make the rigid motions' restriction invertible (QR with pivoting)."""
    _, _, piv = sla.qr(rigid_interior.T, pivoting=True, mode="economic")
    return np.sort(piv[: rigid_interior.shape[1]])


def rigid_motions(model: StructuralModel, system: AssembledSystem) -> np.ndarray:
    """(n_dof, 6) displacement-system components of unit translations x, y, z and unit rotations
    about axes through the centre of mass (``mass_centre``: from the assembled mass matrix)."""
    return system.from_basic(_rigid_basic(model.xyz, mass_centre(model, system)))


def mass_centre(model: StructuralModel, system: AssembledSystem) -> np.ndarray:
    """The centre of mass from the assembled mass matrix, as NASTRAN's grid point weight generator.

    With D the six rigid motions about the origin (unit translations, then unit rotations about
    basic x, y, z), M0 = Dᵀ M D holds every mass the matrix has, CONM2 offsets and coupled mass
    included. A translation t against a rotation r is M0[t, r] = m_t (e_t × e_r)·c_t, so the mass
    moving in t has its centre c_t across t: x_y = M0[y, rz]/m_y, z_y = −M0[y, rx]/m_y,
    y_x = −M0[x, rz]/m_x, z_x = M0[x, ry]/m_x, x_z = −M0[z, ry]/m_z, y_z = M0[z, rx]/m_z. GPWG prints
    these per direction; with the same mass in every direction (every element here) they are one
    point, else each coordinate is the mass-weighted mean of its two values. A coordinate no
    translational mass fixes is the grids' mean (a model without mass: its geometric centre).

    Displacements in displacement systems: D_cd = Λᵀ D_basic (Λ is orthogonal grid by grid), so M0
    is in basic axes whatever the grids' CD."""
    xyz = model.xyz
    D = system.from_basic(_rigid_basic(xyz, np.zeros(3)))
    M0 = D.T @ np.asarray(system.M @ D)
    centre = xyz.mean(axis=0) if len(xyz) else np.zeros(3)
    mass = np.diag(M0)[:3]
    for k in range(3):
        weight = moment = 0.0
        for t in range(3):
            if t == k or not mass[t] > 0:
                continue
            r = 3 - k - t  # e_t × e_r = ±e_k
            sign = float(np.cross(np.eye(3)[t], np.eye(3)[r])[k])
            weight += mass[t]
            moment += sign * M0[t, 3 + r]
        if weight > 0:
            centre[k] = moment / weight
    return centre


def _rigid_basic(xyz: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(n_grids·6, 6) basic components of unit x, y, z translations and rotations about ``centre``."""
    r = xyz - centre
    G = np.zeros((len(xyz), 6, 6))
    for a in range(3):
        G[:, a, a] = 1.0
        axis = np.zeros(3)
        axis[a] = 1.0
        G[:, :3, 3 + a] = np.cross(axis, r)
        G[:, 3 + a, 3 + a] = 1.0
    return G.reshape(-1, 6)


def _aligned_rigid(model, system: AssembledSystem, rigid_cd: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The zero-frequency modes re-expressed as the named rigid motions they span, mass-normalized.

    The eigensolver returns any basis of a repeated zero root (e.g. sway mixed with yaw when no
    slipper is lateral); the ride needs fore-aft apart (its motion is prescribed) and every result
    needs names. Each rigid motion that lies in the zero-frequency span is taken in the order x, y, z,
    rx, ry, rz and made M-orthogonal to the ones before it."""
    if rigid_cd.shape[1] == 0:
        return rigid_cd, []
    M = system.M
    G = rigid_motions(model, system)
    chosen, names = [], []
    for a, name in enumerate(COMPONENT_LABELS.values()):
        g = G[:, a]
        inside = rigid_cd @ (rigid_cd.T @ (M @ g))  # its M-projection on the zero-frequency span
        norm_g = float(g @ (M @ g))
        if norm_g <= 0 or float(inside @ (M @ inside)) < (1 - 1e-6) * norm_g:
            continue
        for c in chosen:
            inside = inside - c * float(c @ (M @ inside))
        size = float(inside @ (M @ inside))
        if size > 1e-6 * norm_g:
            chosen.append(inside / np.sqrt(size))
            names.append(name)
        if len(chosen) == rigid_cd.shape[1]:
            break
    for shape in _other_rigid(rigid_cd, chosen, G, M)[: rigid_cd.shape[1] - len(chosen)]:
        chosen.append(shape)  # e.g. roll about the line of a monorail's slippers, not about the cg
        names.append(_dominant(shape, G, M))
    if len(chosen) < rigid_cd.shape[1]:
        raise ModelError(
            f"the sled held at its slippers has {rigid_cd.shape[1]} zero-frequency modes, of which only "
            f"{len(chosen)} are rigid motions ({', '.join(names) or 'none'}): the others are mechanisms"
        )
    return np.column_stack(chosen), names


def _other_rigid(rigid_cd: np.ndarray, chosen: list, G: np.ndarray, M) -> list[np.ndarray]:
    """The zero-frequency directions left after the named motions that are still rigid motions —
    combinations of them, like a rotation about an axis off the cg — mass-normalized."""
    rest = rigid_cd.copy()
    for c in chosen:
        rest = rest - np.outer(c, c @ (M @ rest))
    u, sv, _ = np.linalg.svd(rest.T @ (M @ rest))
    out = []
    for k in np.flatnonzero(sv > 1e-9 * max(sv.max(initial=0.0), 1e-300)):
        shape = rest @ u[:, k]
        shape = shape / np.sqrt(float(shape @ (M @ shape)))
        alpha = np.linalg.lstsq(G.T @ (M @ G), G.T @ (M @ shape), rcond=None)[0]
        residual = shape - G @ alpha
        if float(residual @ (M @ residual)) < 1e-6:
            out.append(shape)
    return out


def _dominant(shape: np.ndarray, G: np.ndarray, M) -> str:
    """The named rigid motion carrying most of a rigid shape's kinetic energy."""
    GMG = G.T @ (M @ G)
    alpha = np.linalg.lstsq(GMG, G.T @ (M @ shape), rcond=None)[0]
    shares = alpha**2 * np.diag(GMG)
    return list(COMPONENT_LABELS.values())[int(np.argmax(shares))]


def _coordinates_of(basis_basic: np.ndarray, motions_basic: np.ndarray) -> np.ndarray:
    """η of each motion by least squares on the grids' translations (rotation components may be
    held by automatic constraints, which a rigid rotation does not respect)."""
    rows = (np.arange(basis_basic.shape[0]) % 6) < 3
    return np.linalg.lstsq(basis_basic[rows], motions_basic[rows], rcond=None)[0]


def _symmetric(A) -> np.ndarray:
    A = np.asarray(A.toarray() if sp.issparse(A) else A)
    return 0.5 * (A + A.T)
