"""Design parameters on card fields and the analytic sensitivities of modes to them.

A parameter is a factor x on one field of one card (``MAT1 1 E``, ``PQUAD1 2 T``, ``CONM2 5 M``…);
``apply_factors`` gives the model with every field multiplied by its factor. Supported fields:

- ``MAT1`` E, G, RHO (each alone: ν and the other modulus stay as the model holds them);
- shell properties (``PSHELL``, ``PQUAD1``, ``PQUAD2``, ``PTRIA1``, ``PTRIA2``, ``PQDMEM*``, ``PTRMEM``):
  T (alias T1) by PSHELL's rule — 12I/T³ and TS/T kept, so membrane and transverse shear go as t,
  bending as t³; I (the bending inertia alone); FACES (a sandwich's faces: membrane thickness and
  bending inertia both ∝ x, the transverse shear thickness kept — thin faces about a fixed core); NSM;
- ``PSHEAR`` T, NSM; ``PROD`` A, J, NSM; ``PBAR`` A, I1, I2, J, NSM; ``CONM2`` M (mass).

Eigenvalue sensitivity (distinct roots, mass-normalized φ): dλ/dx = φᵀ(∂K/∂x − λ ∂M/∂x)φ.
Mode-shape sensitivity (for MAC): Nelson's equations in bordered form,
[[K − λM, Mφ], [(Mφ)ᵀ, 0]] [dφ; μ] = [−(∂K − λ∂M)φ + (dλ) Mφ; −½ φᵀ∂Mφ], on the constrained DOFs.

∂K/∂x and ∂M/∂x come from the assembled matrices by the five-point central stencil in x at step
h = ``STEP``·x, which is exact (to round-off) for a dependence that is a polynomial of degree ≤ 4.
Every supported field enters every element as such a polynomial — linearly (E, G, RHO, A, J, I, NSM,
PSHEAR T, CONM2 M, FACES, a membrane's t) or as a t + b t³ (a plate's T: membrane and shear ∝ t,
bending ∝ t³) — except NASTRAN-95's QDPLT (CQUAD1/CQUAD2) with transverse shear (MID3), whose shear
flexibility is inverted: there the stencil's truncation error is O(h⁴) ≈ 1e-8 relative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.fe.assembly import assemble
from solver.fe.errors import ModelError
from solver.fe.model import StructuralModel

STEP = 0.01  # relative step of the matrix-derivative stencil
SHELL_CARDS = ("PSHELL", "PQUAD1", "PQUAD2", "PTRIA1", "PTRIA2", "PQDMEM", "PQDMEM1", "PQDMEM2", "PTRMEM")
# card → (model list, {field: attribute}); "FACES" and shell "T"/"I" are handled by _scaled.
_FAMILIES = {
    "MAT1": ("materials", {"E": "E", "G": "G", "RHO": "rho"}),
    **{c: ("shell_properties", {"T": "t", "T1": "t", "I": "I", "FACES": "t", "NSM": "nsm"}) for c in SHELL_CARDS},
    "PSHEAR": ("shear_properties", {"T": "t", "NSM": "nsm"}),
    "PROD": ("rod_properties", {"A": "A", "J": "J", "NSM": "nsm"}),
    "PBAR": ("bar_properties", {"A": "A", "I1": "I1", "I2": "I2", "J": "J", "NSM": "nsm"}),
    "CONM2": ("masses", {"M": "mass", "MASS": "mass"}),
}


@dataclass(frozen=True)
class Parameter:
    """A factor on ``card id field``, bounded (factors, the start x = 1 inside them)."""

    card: str
    id: int
    field: str
    bounds: tuple[float, float] = (0.1, 10.0)

    @property
    def label(self) -> str:
        return f"{self.card} {self.id} {self.field}"


def _entity(model: StructuralModel, p: Parameter):
    card, field = p.card.upper(), p.field.upper()
    if card not in _FAMILIES:
        raise ModelError(f"parameter {p.label}: card {p.card} has no updatable fields (known: {', '.join(_FAMILIES)})")
    attr, fields = _FAMILIES[card]
    if field not in fields:
        raise ModelError(f"parameter {p.label}: {card} has no updatable field {p.field} (known: {', '.join(fields)})")
    items = getattr(model, attr)
    index = next((i for i, e in enumerate(items) if e.id == p.id), None)
    if index is None:
        raise ModelError(f"parameter {p.label}: the model has no {card} {p.id}")
    source = items[index].source or ""
    read_as = source.split(" ", 1)[0] if source else card
    if read_as != card and not (card == "PSHELL" and read_as in SHELL_CARDS):
        raise ModelError(f"parameter {p.label}: property {p.id} is a {read_as} ({source}), not a {card}")
    return attr, index, items[index], field


def check_parameters(model: StructuralModel, params: list[Parameter]) -> None:
    """Every parameter names an existing card field with a nonzero value, once, and bounds around 1."""
    seen = set()
    for p in params:
        attr, index, _, field = _entity(model, p)
        key = (attr, index, "T" if field in ("T", "T1") else field)
        if key in seen:
            raise ModelError(f"parameter {p.label} is given twice")
        seen.add(key)
        lo, hi = p.bounds
        if not (0.0 < lo <= 1.0 <= hi) or not np.isfinite(hi):
            raise ModelError(f"parameter {p.label}: bounds {list(p.bounds)} must satisfy 0 < lower ≤ 1 ≤ upper < ∞")
        if parameter_value(model, p) == 0.0:
            raise ModelError(f"parameter {p.label}: the field is 0 in the model, so a factor cannot change it")


def parameter_value(model: StructuralModel, p: Parameter) -> float:
    """The field's value in the model (shell I: the bending inertia 12I/T³·T³/12 per unit width)."""
    _, _, e, field = _entity(model, p)
    attr = _FAMILIES[p.card.upper()][1][field]
    if attr == "I" and hasattr(e, "bending_ratio"):
        return e.bending_ratio * e.t**3 / 12.0
    return float(getattr(e, attr))


def _scaled(entity, card: str, field: str, x: float):
    attr = _FAMILIES[card][1][field]
    if card in SHELL_CARDS:
        if field == "I":
            return entity.model_copy(update={"bending_ratio": entity.bending_ratio * x})
        if field == "FACES":
            upd = {"t": entity.t * x, "bending_ratio": entity.bending_ratio / x**2, "ts_t": entity.ts_t / x}
            return entity.model_copy(update=upd)
    return entity.model_copy(update={attr: getattr(entity, attr) * x})


def apply_factors(model: StructuralModel, params: list[Parameter], factors) -> StructuralModel:
    """The model with each parameter's field multiplied by its factor."""
    lists: dict[str, list] = {}
    for p, x in zip(params, np.asarray(factors, dtype=float), strict=True):
        attr, index, _, field = _entity(model, p)
        items = lists.setdefault(attr, list(getattr(model, attr)))
        items[index] = _scaled(items[index], p.card.upper(), field, float(x))
    return model.model_copy(update=lists)


def _affected(model: StructuralModel, p: Parameter) -> StructuralModel:
    """The model with only the elements whose matrices depend on ``p`` (the rest cancel in ∂K, ∂M)."""
    attr, _, entity, _ = _entity(model, p)
    keep = {"rods": [], "bars": [], "shear_panels": [], "shells": [], "springs": [], "masses": []}
    if attr == "masses":
        keep["masses"] = [entity]
        return model.model_copy(update=keep)
    families = (
        ("rod_properties", "rods"),
        ("bar_properties", "bars"),
        ("shear_properties", "shear_panels"),
        ("shell_properties", "shells"),
    )
    for prop_list, elements in families:
        if attr == "materials":
            mids = ("mid1", "mid2", "mid3") if prop_list == "shell_properties" else ("mid",)
            pids = {q.id for q in getattr(model, prop_list) if any(getattr(q, k) == p.id for k in mids)}
        else:
            pids = {p.id} if attr == prop_list else set()
        keep[elements] = [e for e in getattr(model, elements) if e.pid in pids]
    return model.model_copy(update=keep)


def matrix_derivatives(model: StructuralModel, params: list[Parameter], factors, *, lumped: bool | None = None):
    """[(∂K/∂x_i, ∂M/∂x_i)] at ``factors`` (sparse, g-set, WTMASS applied): the five-point stencil on
    the matrices of the elements that depend on x_i."""
    x = np.asarray(factors, dtype=float)
    lumped = (not model.params.coupled_mass) if lumped is None else lumped
    current = apply_factors(model, params, x)
    out = []
    for i, p in enumerate(params):
        h = STEP * x[i]
        part = _affected(current, p)
        mats = {}
        for k in (-2, -1, 1, 2):
            s = assemble(apply_factors(part, [p], [1.0 + k * STEP]), lumped_mass=lumped)
            mats[k] = (s.K, s.M)
        dK = (8.0 * (mats[1][0] - mats[-1][0]) - (mats[2][0] - mats[-2][0])) / (12.0 * h)
        dM = (8.0 * (mats[1][1] - mats[-1][1]) - (mats[2][1] - mats[-2][1])) / (12.0 * h)
        out.append((sp.csr_matrix(dK), sp.csr_matrix(dM)))
    return out


def eigenvalue_sensitivities(result, derivatives, modes) -> np.ndarray:
    """(len(modes), n_par): dλ_j/dx_i = φ_jᵀ(∂K − λ_j ∂M)φ_j, φ mass-normalized over the g-set."""
    phi = result.shapes_cd[:, modes]
    phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, result.system.M @ phi))
    lam = result.eigenvalues[modes]
    cols = [np.einsum("ij,ij->j", phi, dK @ phi) - lam * np.einsum("ij,ij->j", phi, dM @ phi) for dK, dM in derivatives]
    return np.column_stack(cols) if cols else np.zeros((len(modes), 0))


def shape_sensitivities(result, derivatives, modes) -> np.ndarray:
    """(n_dof, len(modes), n_par): d(mass-normalized φ_j, basic components)/dx_i (Nelson, bordered)."""
    cons, system = result.constraints, result.system
    T = cons.T
    K, M = cons.reduce(system.K), cons.reduce(system.M)
    red = [(cons.reduce(dK), cons.reduce(dM)) for dK, dM in derivatives]
    TtT = (T.T @ T).tocsc()
    out = np.zeros((system.n_dof, len(modes), len(derivatives)))
    for jj, j in enumerate(modes):
        phi = result.shapes_cd[:, j]
        phi = phi / np.sqrt(phi @ (system.M @ phi))
        q = spla.spsolve(TtT, T.T @ phi)
        lam = result.eigenvalues[j]
        Mq = M @ q
        A = sp.bmat([[K - lam * M, sp.csr_matrix(Mq[:, None])], [sp.csr_matrix(Mq[None, :]), None]]).tocsc()
        lu = spla.splu(A)
        for i, (dK, dM) in enumerate(red):
            g = (dK - lam * dM) @ q
            dlam = q @ g
            rhs = np.concatenate([-g + dlam * Mq, [-0.5 * q @ (dM @ q)]])
            dq = lu.solve(rhs)[:-1]
            out[:, jj, i] = system.basic(T @ dq)
    return out


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion (aᵀb)² / (aᵀa · bᵀb)."""
    return float((a @ b) ** 2 / ((a @ a) * (b @ b)))


def mac_gradient(target: np.ndarray, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """d MAC(target, s)/dx from ds (len(s), n_par)."""
    a, b, c = target @ s, target @ target, s @ s
    return 2.0 * a * (target @ ds) / (b * c) - a**2 * 2.0 * (s @ ds) / (b * c**2)
