"""Build the ride's modal model from a structural model (SGAMT's role; docs/design.md §4, thesis §II).

The sled is restrained against translation (T1 T2 T3) at its slipper support points — on top
of the model's own constraints — and its lowest elastic modes are extracted. For eqs. (4)-(15)
the ride then needs, per mode, ω_j, the generalized mass M_jj = φ_jᵀ M φ_j over *all* DOFs,
and the vertical components φ_ij at the N mass points (grids with vertical lumped mass m_i).

Normalization ``max_vertical`` (default): unit largest vertical component at the mass points,
which gives the thesis's q̈ in in/s². A mode with no vertical motion (the thesis's in-plane
modes 4 and 5) cannot be scaled that way; it is scaled to unit largest component overall and
keeps its (zero) vertical components, so it simply responds with q̈ = 0 in the ride.
"""

from __future__ import annotations

import numpy as np

from solver.fe.assembly import assemble
from solver.fe.errors import ModelError
from solver.fe.modal import ModalResult, solve_modes
from solver.fe.model import StructuralModel
from solver.fe.participation import direction_fractions, mode_kinds
from solver.modal_model import ModalModel, ModalSlipper

SLIPPER_RESTRAINT = "123"
NO_VERTICAL_MOTION = 1e-6  # max |φ_z| / max |φ| below which a mode is taken as non-vertical


def slipper_constraints(slipper_grids: dict[str, int]) -> dict[int, str]:
    return {grid: SLIPPER_RESTRAINT for grid in slipper_grids.values()}


def build_modal_model(
    model: StructuralModel,
    slipper_grids: dict[str, int],
    n_modes: int = 6,
    *,
    normalization: str = "max_vertical",
    use_case_spc: bool = True,
    source: str | None = None,
) -> tuple[ModalModel, ModalResult]:
    """The modal model of the sled on its slippers, and the modal result it came from."""
    for name, grid in slipper_grids.items():
        if grid not in model.grid_index:
            raise ModelError(f"slipper {name}: grid {grid} is not in the model")
    system = assemble(model)
    result = solve_modes(
        model,
        n_modes,
        constrained=slipper_constraints(slipper_grids),
        use_case_spc=use_case_spc,
        normalization="max",
        system=system,
    )
    if result.rigid.any():
        raise ModelError(
            "the sled restrained at its slippers still has zero-frequency modes (a mechanism): "
            f"{int(result.rigid.sum())} of them"
        )
    if result.n_modes < n_modes:
        raise ModelError(f"only {result.n_modes} modes could be extracted, {n_modes} were asked for")
    # Mass points: the thesis's diagonal [m], always the lumped translational masses.
    lumped = system if system.lumped_mass else assemble(model, lumped_mass=True)
    m_z = lumped.mass_diagonal_basic.reshape(-1, 6)[:, 2]
    points = np.flatnonzero(m_z > 0)
    if points.size == 0:
        raise ModelError("the model has no vertical mass: no mass points for the ride")
    phi_all = result.shapes.reshape(-1, 6, result.n_modes)
    scale = _scales(phi_all, points, normalization, result, system)
    shapes = result.shapes / scale
    gm = np.einsum("ij,ij->j", shapes, system.basic(system.M @ system.from_basic(shapes)))
    phi_z = shapes.reshape(-1, 6, result.n_modes)[points, 2, :]
    xyz = model.xyz
    slippers = [
        ModalSlipper(name=name, x=float(xyz[model.grid_index[g], 0]), y=float(xyz[model.grid_index[g], 1]), grid=g)
        for name, g in slipper_grids.items()
    ]
    modal = ModalModel(
        units=model.units,
        stations=xyz[points, 0].tolist(),
        masses=m_z[points].tolist(),
        grids=[model.grids[i].id for i in points],
        lateral=xyz[points, 1].tolist(),
        frequencies_hz=result.frequencies_hz.tolist(),
        generalized_mass=gm.tolist(),
        phi=phi_z.tolist(),
        slippers=slippers,
        normalization=normalization,
        mode_kinds=mode_kinds(result),
        vertical_participation=direction_fractions(result)[:, 2].tolist(),
        source=source,
    )
    return modal, result


def _scales(phi_all, points, normalization, result: ModalResult, system) -> np.ndarray:
    """Per-mode divisor turning the solver's shapes into the requested normalization."""
    overall = np.abs(result.shapes).max(axis=0)
    if normalization == "mass":
        gm = np.einsum("ij,ij->j", result.shapes_cd, system.M @ result.shapes_cd)
        return np.sqrt(gm)
    if normalization == "max":
        return np.ones(result.n_modes)
    vz = phi_all[points, 2, :]
    idx = np.argmax(np.abs(vz), axis=0)
    peak = vz[idx, np.arange(vz.shape[1])]
    vertical = np.abs(peak) > NO_VERTICAL_MOTION * overall
    return np.where(vertical, peak, 1.0)
