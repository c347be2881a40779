"""The 3-D ride's equations: M η̈ + C η̇ + K η = f(t) + Σ_c B_cᵀ F_c, η = (u_b, q) (docs/design.md §12).

u_b are the slipper DOFs the railheads restrain (vertical, lateral, roll for a pad width), q the
fixed-interface modes (``solver.fe.craig_bampton``). Each contact c is one direction of one slipper
point against its railhead: its relative displacement is B_c·η, and the gap law of eqs. (16)-(19)
gives its force F_c. A pad of width b_s rides on two vertical points at ±b_s/2 across the railhead,
each with half the slipper's vertical stiffness and damping, so the pad also resists roll
(k_v b_s²/4). Damping: 2ξ_jω_j on the elastic fixed-interface modes (they are mass-normalized);
rigid-body and constraint-mode damping come from the slipper dampers only, as in eq. (15).

The downtrack motion is prescribed, so the structure's fore-aft rigid coordinate — mass-orthogonal
to every other and without stiffness — is not integrated: the propulsion supplies its force.

Coulomb friction (optional, μ per slipper): every contact's face slides forward on the railhead at
the sled's speed v > 0, so its friction is −μ|F_c| along x at the slipper grid, whatever the sign of
F_c; its generalized force is −μ|F_c| X_s, X_s the η-row of the grid's fore-aft motion
(``friction_rows``). Its resultant goes to the prescribed downtrack motion; what acts on the ride is
its moment about the cg (the grids sit below it) and its work on the elastic modes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.fe.craig_bampton import BoundaryDof, CraigBamptonModel, reduce_at_slippers
from solver.fe.model import StructuralModel
from solver.ride.errors import RideInputError

VERTICAL, LATERAL = "vertical", "lateral"
RIGHT_RAIL, LEFT_RAIL, MONORAIL = "right", "left", "rail"  # the profile tracks the slippers read
FORE_AFT = "x"


@dataclass(frozen=True)
class SlipperLaw:
    """One slipper: its grid, rail and the gap law of each direction it is held in (model units).

    ``vertical_gap`` and ``lateral_gap`` are the total clearances ε (the half-gap ε/2 each side);
    a slipper with ``lateral_stiffness`` 0 does not hold the sled sideways."""

    name: str
    grid: int
    vertical_stiffness: float
    vertical_gap: float
    vertical_damping: float = 0.0
    lateral_stiffness: float = 0.0
    lateral_gap: float = 0.0
    lateral_damping: float = 0.0
    pad_width: float = 0.0
    rail: str = RIGHT_RAIL
    friction: float = 0.0  # μ, Coulomb friction of its faces on the railhead

    @property
    def components(self) -> str:
        """Boundary components: T3 always, T2 when lateral, R1 for a pad width."""
        return "3" + ("2" if self.lateral_stiffness > 0 else "") + ("4" if self.pad_width > 0 else "")


@dataclass(frozen=True)
class Contact:
    """One contact point and direction: relative displacement B·η with B = e_dof + lever·e_roll."""

    slipper: str
    direction: str  # VERTICAL or LATERAL
    dof: int  # η index of the slipper's translation in ``direction``
    roll_dof: int  # η index of its roll (−1: none)
    lever: float  # the point's lateral offset across the railhead (±b_s/2; 0 for a point slipper)
    stiffness: float
    damping: float
    half_gap: float
    rail: str
    station: float = 0.0  # the slipper's x: it reads the rail at X̄ + (station − the aft-most station)

    def row(self, n: int) -> np.ndarray:
        b = np.zeros(n)
        b[self.dof] = 1.0
        if self.roll_dof >= 0:
            b[self.roll_dof] += self.lever
        return b


@dataclass(frozen=True)
class SpatialSystem:
    """The 3-D ride's equations for one sled on its slippers."""

    units: str
    coordinates: tuple[str, ...]  # η's names: "F1.z", …, "mode 3", "rigid y"
    mass: np.ndarray
    damping: np.ndarray  # structural (modal) damping only; the slippers' comes with their contacts
    stiffness: np.ndarray
    contacts: tuple[Contact, ...]
    slippers: tuple[SlipperLaw, ...]
    gravity_force: np.ndarray  # (n,) generalized weight, per unit g (times −g: weight acts down)
    downtrack_inertia: np.ndarray  # (n,) Tᵀ M 1_x: the load of a downtrack acceleration a is −a × this
    basis: np.ndarray  # (n_grids·6, n) basic components of every grid, for recovery
    grids: tuple[int, ...]
    rigid_coordinates: np.ndarray  # (n, 6) η of the rigid motions x, y, z, rx, ry, rz about the cg
    elastic_frequencies_hz: np.ndarray  # the fixed-interface modes kept
    notes: list[str] = field(default_factory=list)
    # (contacts, n) μ_c X_s: contact c's friction adds −|F_c| times its row; (0, n) when no slipper has μ
    friction_rows: np.ndarray | None = None

    def friction_matrix(self) -> np.ndarray:
        """``friction_rows``, (0, n) when there is no friction."""
        return self.friction_rows if self.friction_rows is not None else np.zeros((0, self.n_dof))

    @property
    def n_dof(self) -> int:
        return len(self.coordinates)

    @property
    def n_boundary(self) -> int:
        return sum(1 for c in self.coordinates if "." in c)

    def contact_matrix(self) -> np.ndarray:
        """(contacts, n): the rows B_c."""
        return np.array([c.row(self.n_dof) for c in self.contacts])


def build_spatial_system(
    model: StructuralModel,
    slippers: list[SlipperLaw],
    n_modes: int = 20,
    *,
    modal_damping: float | list[float] = 0.02,
    use_case_spc: bool = True,
) -> SpatialSystem:
    """Reduce ``model`` at the slippers and set up the contacts (every quantity in model units)."""
    boundary = tuple(BoundaryDof(s.name, s.grid, int(c)) for s in slippers for c in s.components)
    cb = reduce_at_slippers(model, boundary, n_modes, use_case_spc=use_case_spc)
    stations = {s.name: float(model.xyz[model.grid_index[s.grid], 0]) for s in slippers}
    return spatial_system(cb, slippers, stations, modal_damping=modal_damping)


def spatial_system(
    cb: CraigBamptonModel, slippers: list[SlipperLaw], stations: dict[str, float], *, modal_damping=0.02
) -> SpatialSystem:
    """The equations of a Craig–Bampton model whose boundary is ``slippers``' components, in order;
    ``stations``: each slipper's x."""
    names = [f"{b.slipper}.{_axis(b.component)}" for b in cb.boundary]
    rigid = iter(cb.rigid_motions)
    elastic_number = iter(range(1, cb.n_modes + 1))
    names += [f"rigid {next(rigid)}" if r else f"mode {next(elastic_number)}" for r in cb.rigid]
    keep = np.array([n != f"rigid {FORE_AFT}" for n in names])
    xi = np.broadcast_to(np.asarray(modal_damping, float), (int((~cb.rigid).sum()),))
    omega = 2 * np.pi * cb.frequencies_hz[~cb.rigid]
    modal = np.zeros(len(names))
    modal[cb.n_boundary + np.flatnonzero(~cb.rigid)] = 2 * xi * omega  # M_qq = 1: C_jj = 2ξ_jω_j
    kept = [n for n, k in zip(names, keep, strict=True) if k]
    index = {n: i for i, n in enumerate(kept)}
    sub = np.ix_(keep, keep)
    notes = list(cb.notes)
    if not keep.all():
        notes.append("the fore-aft rigid coordinate is prescribed by the downtrack motion and not integrated")
    contacts = tuple(c for s in slippers for c in _contacts(s, index, stations[s.name]))
    return SpatialSystem(
        units=cb.units,
        coordinates=tuple(kept),
        mass=cb.mass[sub],
        damping=np.diag(modal[keep]),
        stiffness=cb.stiffness[sub],
        contacts=contacts,
        slippers=tuple(slippers),
        gravity_force=cb.translation_inertia[keep, 2],
        downtrack_inertia=cb.translation_inertia[keep, 0],
        basis=cb.basis[:, keep],
        grids=cb.grids,
        rigid_coordinates=cb.rigid_coordinates[keep],
        elastic_frequencies_hz=cb.frequencies_hz[~cb.rigid],
        notes=notes,
        friction_rows=_friction_rows(cb, slippers, contacts, keep),
    )


def _friction_rows(cb: CraigBamptonModel, slippers: list[SlipperLaw], contacts, keep) -> np.ndarray | None:
    """μ_c X_s for every contact (module docstring), None when no slipper has friction. X_s is the
    basis row of the slipper grid's T1, so a reduction without a basis cannot carry friction."""
    mu = {s.name: s.friction for s in slippers}
    if not any(mu.values()):
        return None
    if cb.basis.shape[0] == 0:
        raise RideInputError("slippers.friction", "this reduced model has no basis (mode shapes), so the "
                             "slippers' fore-aft motion, on which friction works, is unknown")  # fmt: skip
    grid = {s.name: s.grid for s in slippers}
    rows = [mu[c.slipper] * cb.basis[cb.grid_rows(grid[c.slipper]).start, keep] for c in contacts]
    return np.ascontiguousarray(rows)


def _axis(component: int) -> str:
    return {2: "y", 3: "z", 4: "rx"}[component]


def _contacts(s: SlipperLaw, index: dict[str, int], x: float) -> list[Contact]:
    z = index[f"{s.name}.z"]
    out = []
    if s.pad_width > 0:
        roll = index[f"{s.name}.rx"]
        for side in (-0.5, 0.5):
            out.append(Contact(s.name, VERTICAL, z, roll, side * s.pad_width, 0.5 * s.vertical_stiffness,
                               0.5 * s.vertical_damping, 0.5 * s.vertical_gap, s.rail, x))  # fmt: skip
    else:
        out.append(Contact(s.name, VERTICAL, z, -1, 0.0, s.vertical_stiffness, s.vertical_damping,
                           0.5 * s.vertical_gap, s.rail, x))  # fmt: skip
    if s.lateral_stiffness > 0:
        out.append(Contact(s.name, LATERAL, index[f"{s.name}.y"], -1, 0.0, s.lateral_stiffness, s.lateral_damping,
                           0.5 * s.lateral_gap, s.rail, x))  # fmt: skip
    return out
