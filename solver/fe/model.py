"""The structural model: the native, validated description of a finite-element sled model.

This is the one definition of a model that every input path produces (the NASTRAN reader,
a YAML/JSON file, an HTTP upload) and every analysis consumes. It follows NASTRAN's
bulk-data semantics card for card, so a deck and its native form mean the same thing:

- grid positions are stored resolved to the basic system; ``cd`` names the system in which
  the grid's six DOFs (T1 T2 T3 R1 R2 R3) are expressed, as GRID field CD does;
- DOF components are NASTRAN component strings ("123456" subsets);
- masses are in the model's consistent mass unit *after* PARAM WTMASS is applied by
  ``mass_scale`` at assembly, exactly as NASTRAN multiplies mass terms when it generates them.

Units are declared, never converted (docs/design.md §3).
"""

from __future__ import annotations

import functools
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from solver.units import UnitSystemName

Vec3 = tuple[float, float, float]
Components = Annotated[str, Field(pattern=r"^[1-6]{0,6}$", description='DOF components, e.g. "123"')]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class _Entity(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    source: str | None = Field(
        default=None, description='where the entity came from, e.g. "CQUAD4 at line 12"; used in messages'
    )


class CoordSystem(_Entity):
    """A coordinate system resolved to basic (CORD2R/CORD2C/CORD2S, or a native definition).

    ``axes`` holds the unit vectors e1, e2, e3 of the system, in basic, as rows.
    For cylindrical (r, θ, z) and spherical (r, θ, φ) systems the axes are those of the
    underlying rectangular frame; local directions depend on position (see ``frame_at``).
    """

    id: Annotated[int, Field(ge=1)]
    kind: Literal["rectangular", "cylindrical", "spherical"] = "rectangular"
    origin: Vec3 = (0.0, 0.0, 0.0)
    axes: tuple[Vec3, Vec3, Vec3] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    @field_validator("axes")
    @classmethod
    def _orthonormal(cls, axes):
        a = np.asarray(axes, dtype=float)
        if not np.allclose(a @ a.T, np.eye(3), atol=1e-9):
            raise ValueError("axes must be orthonormal rows (e1, e2, e3)")
        if np.linalg.det(a) < 0:
            raise ValueError("axes must form a right-handed system")
        return axes

    def to_basic(self, local: Vec3) -> np.ndarray:
        """Basic position of a point given in this system's coordinates (angles in degrees)."""
        a, b, c = local
        if self.kind == "rectangular":
            xyz = np.array([a, b, c])
        elif self.kind == "cylindrical":
            t = np.radians(b)
            xyz = np.array([a * np.cos(t), a * np.sin(t), c])
        else:
            t, p = np.radians(b), np.radians(c)
            xyz = np.array([a * np.sin(t) * np.cos(p), a * np.sin(t) * np.sin(p), a * np.cos(t)])
        return np.asarray(self.origin) + xyz @ np.asarray(self.axes)

    def frame_at(self, xyz_basic) -> np.ndarray:
        """3x3 matrix whose rows are the system's local unit directions at a basic point."""
        axes = np.asarray(self.axes)
        if self.kind == "rectangular":
            return axes
        p = (np.asarray(xyz_basic, dtype=float) - np.asarray(self.origin)) @ axes.T
        if self.kind == "cylindrical":
            t = np.arctan2(p[1], p[0])
            local = np.array([[np.cos(t), np.sin(t), 0.0], [-np.sin(t), np.cos(t), 0.0], [0.0, 0.0, 1.0]])
        else:
            r = np.linalg.norm(p)
            t = np.arccos(p[2] / r) if r > 0 else 0.0
            f = np.arctan2(p[1], p[0])
            local = np.array(
                [
                    [np.sin(t) * np.cos(f), np.sin(t) * np.sin(f), np.cos(t)],
                    [np.cos(t) * np.cos(f), np.cos(t) * np.sin(f), -np.sin(t)],
                    [-np.sin(f), np.cos(f), 0.0],
                ]
            )
        return local @ axes


class Grid(_Entity):
    id: Annotated[int, Field(ge=1)]
    xyz: Vec3 = Field(description="position in the basic system")
    cd: Annotated[int, Field(ge=0)] = Field(0, description="displacement coordinate system (0 = basic)")
    ps: Components = Field("", description="permanent single-point constraints")


class Material(_Entity):
    """Isotropic material (MAT1), with NASTRAN's rules for the missing one of E, G, ν resolved."""

    id: Annotated[int, Field(ge=1)]
    E: NonNegative
    G: NonNegative
    nu: float = 0.0
    rho: NonNegative = 0.0

    @model_validator(mode="before")
    @classmethod
    def _complete(cls, data):
        # MAT1 remarks: a blank one of E, G, ν follows from E = 2(1 + ν)G; if E and ν, or G and
        # ν, are both blank, both are 0.0. Only one of E and G may be blank.
        if not isinstance(data, dict):
            return data
        d = dict(data)
        E, G, nu = d.get("E"), d.get("G"), d.get("nu")
        if E is None and G is None:
            raise ValueError("a material needs E or G")
        if nu is None and (E is None or G is None):
            d.update(nu=0.0, E=E or 0.0, G=G or 0.0)
        elif G is None:
            d["G"] = E / (2.0 * (1.0 + nu))
        elif E is None:
            d["E"] = 2.0 * G * (1.0 + nu)
        elif nu is None:
            d["nu"] = E / (2.0 * G) - 1.0 if G > 0 else 0.0
        return d


# ---------------------------------------------------------------- properties


class RodProperty(_Entity):
    """PROD (or the inline section of a CONROD): axial area and torsional constant."""

    id: Annotated[int, Field(ge=1)]
    mid: int
    A: Positive
    J: NonNegative = 0.0
    nsm: NonNegative = Field(0.0, description="non-structural mass per unit length")


class BarProperty(_Entity):
    """PBAR. I1 bends in plane 1 (element x-y, y along the orientation vector), I2 in plane 2.

    ``k1``/``k2`` are the shear area factors; ``None`` means shear-rigid (NASTRAN blank).
    """

    id: Annotated[int, Field(ge=1)]
    mid: int
    A: Positive
    I1: NonNegative = 0.0
    I2: NonNegative = 0.0
    I12: float = 0.0
    J: NonNegative = 0.0
    nsm: NonNegative = 0.0
    k1: Positive | None = None
    k2: Positive | None = None


class ShearProperty(_Entity):
    """PSHEAR: a shear-only panel of thickness t (NASTRAN-95 CSHEAR has no extensional stiffness)."""

    id: Annotated[int, Field(ge=1)]
    mid: int
    t: Positive
    nsm: NonNegative = Field(0.0, description="non-structural mass per unit area")


class ShellProperty(_Entity):
    """PSHELL semantics (PQUAD1, PQUAD2, PQDMEM, PTRMEM… are mapped onto it by the reader).

    - membrane: material ``mid1``, thickness ``t``;
    - bending: material ``mid2``, inertia per unit width I = ``bending_ratio``·t³/12
      (PSHELL 12I/T³; a sandwich gives a large ratio);
    - transverse shear: material ``mid3``, thickness ts = ``ts_t``·t; ``mid3 = None`` means
      rigid in transverse shear (Kirchhoff), as a blank MID3 does in NASTRAN;
    - structural mass (ρ of ``mid1``)·t + ``nsm`` per unit area.
    """

    id: Annotated[int, Field(ge=1)]
    mid1: int | None
    t: Positive
    mid2: int | None = None
    bending_ratio: Positive = 1.0
    mid3: int | None = None
    ts_t: Positive = 0.833333
    nsm: NonNegative = 0.0


class SpringProperty(_Entity):
    """PELAS: a scalar spring constant."""

    id: Annotated[int, Field(ge=1)]
    k: float


# ---------------------------------------------------------------- elements


class Rod(_Entity):
    """CROD/CONROD: axial + torsional member between two grids."""

    id: Annotated[int, Field(ge=1)]
    pid: int
    grids: tuple[int, int]


class Bar(_Entity):
    """CBAR: 3-D Euler-Bernoulli (optionally shear-flexible) beam.

    Orientation by a vector ``v`` (in the displacement system of end A, NASTRAN's rule) or a
    grid ``g0`` (v from A to G0). ``offset_a``/``offset_b`` are rigid offsets in the
    displacement systems of the ends.
    """

    id: Annotated[int, Field(ge=1)]
    pid: int
    grids: tuple[int, int]
    v: Vec3 | None = None
    g0: int | None = None
    offset_a: Vec3 = (0.0, 0.0, 0.0)
    offset_b: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _orientation(self):
        if (self.v is None) == (self.g0 is None):
            raise ValueError("a bar needs exactly one of v (orientation vector) or g0 (orientation grid)")
        return self


class ShearPanel(_Entity):
    """CSHEAR: a four-grid shear-only panel."""

    id: Annotated[int, Field(ge=1)]
    pid: int
    grids: tuple[int, int, int, int]


ShellKind = Literal["quad4", "quad1", "tria3", "qdmem", "qdmem1", "qdmem2", "trmem"]


class Shell(_Entity):
    """A plate/shell or membrane element.

    ``kind`` selects the formulation:

    - ``quad4``: MITC4 bending + transverse shear (DKQ when shear-rigid), incompatible-mode
      membrane (CQUAD4);
    - ``quad1``: NASTRAN-95's own QUAD1/QUAD2 — QDMEM membrane + QDPLT bending (four basic
      bending triangles, with transverse shear when MID3 is given) (CQUAD1, CQUAD2);
    - ``tria3``: MITC3 bending + transverse shear (DKT when shear-rigid), constant-strain
      membrane (CTRIA3, and NASTRAN-95 CTRIA1/CTRIA2 mapped onto it);
    - ``qdmem``: NASTRAN-95 QDMEM membrane, four overlapping constant-strain triangles;
    - ``qdmem1``: isoparametric bilinear membrane; ``qdmem2``: four non-overlapping triangles
      around a condensed centre point; ``trmem``: constant-strain membrane triangle.
    """

    id: Annotated[int, Field(ge=1)]
    pid: int
    kind: ShellKind
    grids: tuple[int, ...]

    @model_validator(mode="after")
    def _count(self):
        need = 3 if self.kind in ("tria3", "trmem") else 4
        if len(self.grids) != need:
            raise ValueError(f"a {self.kind} element needs {need} grids, got {len(self.grids)}")
        return self

    @property
    def is_membrane_only(self) -> bool:
        return self.kind not in ("quad4", "quad1", "tria3")


class Spring(_Entity):
    """CELAS1/CELAS2: a scalar spring between DOF (g1, c1) and (g2, c2); g2 = None grounds it."""

    id: Annotated[int, Field(ge=1)]
    k: float
    g1: int
    c1: Annotated[int, Field(ge=1, le=6)]
    g2: int | None = None
    c2: Annotated[int, Field(ge=1, le=6)] | None = None


class ConcentratedMass(_Entity):
    """CONM2: mass m at ``grid`` with its centre of gravity offset by ``offset``.

    ``cid`` is the system of the offset and inertia: ``None``/0 = basic, a positive id a defined
    system; -1 means ``offset`` is the absolute basic position of the CG (NASTRAN's CID = -1).
    ``inertia`` = (I11, I21, I22, I31, I32, I33) about the CG, entered as NASTRAN does
    (the off-diagonal terms enter the inertia matrix with a minus sign).
    """

    id: Annotated[int, Field(ge=1)]
    grid: int
    mass: NonNegative
    cid: int = 0
    offset: Vec3 = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6


# ---------------------------------------------------------------- constraints, loads, methods


class SpcEntry(_Entity):
    grid: int
    components: Components
    value: float = 0.0


class PointLoad(_Entity):
    """FORCE or MOMENT: magnitude × direction (in system ``cid``) at ``grid``."""

    grid: int
    kind: Literal["force", "moment"] = "force"
    cid: int = 0
    magnitude: float
    direction: Vec3


class LoadCombination(_Entity):
    """LOAD: overall scale × Σ scale_i × set_i."""

    scale: float = 1.0
    terms: list[tuple[float, int]]


class EigenMethod(_Entity):
    """EIGR/EIGRL reduced to what a Lanczos extraction needs: a frequency window and a count."""

    f_min_hz: float | None = None
    f_max_hz: float | None = None
    n_modes: Annotated[int, Field(ge=1)] | None = None
    normalization: Literal["max", "mass"] = "max"


class Params(_Entity):
    wtmass: Positive = Field(1.0, description="PARAM WTMASS: multiplies every mass term")
    coupled_mass: bool = Field(False, description="PARAM COUPMASS > 0: consistent instead of lumped mass")


class CaseControl(_Entity):
    """The case-control selections read from a deck (SPC =, METHOD =, LOAD =, SUPORT sets)."""

    spc: int | None = None
    method: int | None = None
    load: int | None = None


class SkippedCard(_Entity):
    card: str
    line: int
    reason: str


class StructuralModel(BaseModel):
    """A complete structural model (see module docstring)."""

    model_config = ConfigDict(extra="forbid")

    title: str = ""
    units: UnitSystemName = "in-lbf-s"
    units_declared: bool = Field(True, description="False when the units were assumed, not declared")
    coords: list[CoordSystem] = []
    grids: list[Grid]
    materials: list[Material] = []
    rod_properties: list[RodProperty] = []
    bar_properties: list[BarProperty] = []
    shear_properties: list[ShearProperty] = []
    shell_properties: list[ShellProperty] = []
    spring_properties: list[SpringProperty] = []
    rods: list[Rod] = []
    bars: list[Bar] = []
    shear_panels: list[ShearPanel] = []
    shells: list[Shell] = []
    springs: list[Spring] = []
    masses: list[ConcentratedMass] = []
    spc_sets: dict[int, list[SpcEntry]] = {}
    spc_combinations: dict[int, list[int]] = Field({}, description="SPCADD: set id -> member set ids")
    load_sets: dict[int, list[PointLoad]] = {}
    load_combinations: dict[int, LoadCombination] = {}
    eigen_methods: dict[int, EigenMethod] = {}
    suport: list[SpcEntry] = Field([], description="SUPORT: reference DOFs of a free body")
    params: Params = Params()
    case: CaseControl = CaseControl()
    skipped_cards: list[SkippedCard] = Field(
        [], description="cards read but not used, with the reason (explicitly requested skips)"
    )

    @model_validator(mode="after")
    def _references(self):
        problems = _reference_problems(self)
        if problems:
            raise ValueError(
                "; ".join(problems[:20]) + (f"; … {len(problems) - 20} more" if len(problems) > 20 else "")
            )
        return self

    # ---- lookups (cached: the model is treated as immutable once built)

    _CACHED = ("grid_index", "xyz", "material_by_id", "coord_by_id")

    def model_copy(self, *, update=None, deep: bool = False):
        """As pydantic's, but a copy never inherits the cached lookups of its original."""
        copy = super().model_copy(update=update, deep=deep)
        for name in self._CACHED:
            copy.__dict__.pop(name, None)
        return copy

    @functools.cached_property
    def grid_index(self) -> dict[int, int]:
        return {g.id: i for i, g in enumerate(self.grids)}

    @functools.cached_property
    def xyz(self) -> np.ndarray:
        return np.array([g.xyz for g in self.grids], dtype=float).reshape(-1, 3)

    @functools.cached_property
    def material_by_id(self) -> dict[int, Material]:
        return {m.id: m for m in self.materials}

    @functools.cached_property
    def coord_by_id(self) -> dict[int, CoordSystem]:
        return {c.id: c for c in self.coords}

    @property
    def n_dof(self) -> int:
        return 6 * len(self.grids)

    def element_count(self) -> int:
        return (
            len(self.rods)
            + len(self.bars)
            + len(self.shear_panels)
            + len(self.shells)
            + len(self.springs)
            + len(self.masses)
        )

    def spc_entries(self, set_id: int | None) -> list[SpcEntry]:
        """The entries of an SPC set, SPCADD combinations expanded; None gives none."""
        if set_id is None:
            return []
        if set_id in self.spc_combinations:
            out: list[SpcEntry] = []
            for member in self.spc_combinations[set_id]:
                out.extend(self.spc_sets.get(member, []))
            return out
        if set_id not in self.spc_sets:
            raise ValueError(f"SPC set {set_id} is not defined (case control SPC = {set_id})")
        return self.spc_sets[set_id]

    def load_terms(self, set_id: int) -> list[tuple[float, PointLoad]]:
        """(scale, load) pairs of a load set, LOAD combinations expanded."""
        if set_id in self.load_combinations:
            combo = self.load_combinations[set_id]
            out = []
            for s, member in combo.terms:
                if member not in self.load_sets:
                    raise ValueError(f"LOAD {set_id} refers to undefined load set {member}")
                out.extend((combo.scale * s, p) for p in self.load_sets[member])
            return out
        if set_id not in self.load_sets:
            raise ValueError(f"load set {set_id} is not defined (case control LOAD = {set_id})")
        return [(1.0, p) for p in self.load_sets[set_id]]


def _name(entity, family: str) -> str:
    return entity.source or f"{family} {entity.id}"


def _reference_problems(m: StructuralModel) -> list[str]:
    """Every dangling id, duplicate id and inconsistent field, each naming the entity."""
    problems: list[str] = []

    def unique(items, family):
        seen: set[int] = set()
        for it in items:
            if it.id in seen:
                problems.append(f"{family} id {it.id} is defined twice")
            seen.add(it.id)
        return seen

    grid_ids = unique(m.grids, "grid")
    coord_ids = unique(m.coords, "coordinate system") | {0}
    mat_ids = unique(m.materials, "material")
    prop_ids = {
        "rod": unique(m.rod_properties, "rod property"),
        "bar": unique(m.bar_properties, "bar property"),
        "shear": unique(m.shear_properties, "shear property"),
        "shell": unique(m.shell_properties, "shell property"),
    }
    # NASTRAN keeps mass elements apart from the structural ones (d12011a has CBAR 20 and CONM2 20).
    unique([*m.rods, *m.bars, *m.shear_panels, *m.shells, *m.springs], "element")
    unique(m.masses, "mass element")

    for g in m.grids:
        if g.cd not in coord_ids:
            problems.append(f"{_name(g, 'GRID')}: displacement system CD {g.cd} is not defined")

    def check_grids(el, family, grids):
        for gid in grids:
            if gid not in grid_ids:
                problems.append(f"{_name(el, family)}: grid {gid} is not defined")
        if len(set(grids)) != len(grids):
            problems.append(f"{_name(el, family)}: a grid appears twice in its connectivity {list(grids)}")

    def check_pid(el, family, kind):
        if el.pid not in prop_ids[kind]:
            problems.append(f"{_name(el, family)}: property {el.pid} is not defined")

    for fam, items, kind in (
        ("CROD", m.rods, "rod"),
        ("CBAR", m.bars, "bar"),
        ("CSHEAR", m.shear_panels, "shear"),
        ("shell", m.shells, "shell"),
    ):
        for el in items:
            check_grids(el, fam, el.grids)
            check_pid(el, fam, kind)
    for b in m.bars:
        if b.g0 is not None and b.g0 not in grid_ids:
            problems.append(f"{_name(b, 'CBAR')}: orientation grid G0 {b.g0} is not defined")
    for s in m.springs:
        check_grids(s, "CELAS", [s.g1] + ([s.g2] if s.g2 is not None else []))
        if (s.g2 is None) != (s.c2 is None):
            problems.append(f"{_name(s, 'CELAS')}: G2 and C2 must both be given or both blank")
    for cm in m.masses:
        if cm.grid not in grid_ids:
            problems.append(f"{_name(cm, 'CONM2')}: grid {cm.grid} is not defined")
        if cm.cid not in coord_ids and cm.cid != -1:
            problems.append(f"{_name(cm, 'CONM2')}: coordinate system {cm.cid} is not defined")

    for family, props in (
        ("PROD", m.rod_properties),
        ("PBAR", m.bar_properties),
        ("PSHEAR", m.shear_properties),
    ):
        for p in props:
            if p.mid not in mat_ids:
                problems.append(f"{_name(p, family)}: material {p.mid} is not defined")
    for p in m.shell_properties:
        for field in ("mid1", "mid2", "mid3"):
            mid = getattr(p, field)
            if mid is not None and mid not in mat_ids:
                problems.append(f"{_name(p, 'PSHELL')}: {field.upper()} {mid} is not defined")
        if p.mid1 is None and p.mid2 is None:
            problems.append(f"{_name(p, 'PSHELL')}: neither a membrane (MID1) nor a bending (MID2) material")

    for sid, entries in [*m.spc_sets.items(), (None, m.suport)]:
        for e in entries:
            if e.grid not in grid_ids:
                label = e.source or (f"SPC set {sid}" if sid is not None else "SUPORT")
                problems.append(f"{label}: grid {e.grid} is not defined")
    for sid, members in m.spc_combinations.items():
        for member in members:
            if member not in m.spc_sets:
                problems.append(f"SPCADD {sid}: SPC set {member} is not defined")
    for sid, loads in m.load_sets.items():
        for p in loads:
            if p.grid not in grid_ids:
                problems.append(f"{p.source or f'load set {sid}'}: grid {p.grid} is not defined")
            if p.cid not in coord_ids:
                problems.append(f"{p.source or f'load set {sid}'}: coordinate system {p.cid} is not defined")
    return problems
