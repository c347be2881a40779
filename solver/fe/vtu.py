"""ParaView export: the FE mesh, mode shapes, static (or inertial) load cases and a 3-D ride's motion
as VTK XML unstructured grids (``.vtu``, written by meshio), tied together by ParaView collections
(``.pvd``: a mode series indexed by mode number, a ride's frames indexed by ride time in s).

Every file holds the whole mesh: the grids' basic coordinates as points and one cell per element —
``quad`` (CQUAD4, CQUAD1/2, CQDMEM/1/2, CSHEAR), ``triangle`` (CTRIA1/2/3, CTRMEM), ``line`` (CROD,
CONROD, CBAR drawn grid to grid, offsets not drawn; a CELAS between two grids) and ``vertex`` (a
grounded or single-grid CELAS, CONM2 at its grid). Point data ``grid_id``; cell data ``element_type``
(a code, named by the field data ``element_type_<CARD>``), ``element_id`` and ``property_id`` (−1
where the card has none). Vectors are basic components in the model's own units (nothing is
converted, docs/design.md §3); each file's field data ``unit_length_<symbol>``, ``unit_force_<symbol>``
and ``unit_time_<symbol>`` name the model's units and hold their size in m, N and s. docs/paraview.md
lists every field with its unit.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import meshio
import numpy as np

from solver.fe.model import StructuralModel
from solver.units import unit_system

if TYPE_CHECKING:
    from solver.fe.modal import ModalResult
    from solver.ride.spatial.results import SpatialRide

# Cell data ``element_type``: a fixed code per card, the same in every file and model.
ELEMENT_TYPES = {
    name: code
    for code, name in enumerate(
        ("CROD", "CONROD", "CBAR", "CSHEAR", "CQUAD4", "CQUAD1", "CQUAD2", "CTRIA3", "CTRIA1", "CTRIA2",
         "CQDMEM", "CQDMEM1", "CQDMEM2", "CTRMEM", "CELAS1", "CELAS2", "CONM2"),
        start=1,
    )
}  # fmt: skip
# A model built in code has no card names: the card each formulation is read from.
_SHELL_CARDS = {"quad4": "CQUAD4", "quad1": "CQUAD1", "tria3": "CTRIA3", "qdmem": "CQDMEM", "qdmem1": "CQDMEM1",
                "qdmem2": "CQDMEM2", "trmem": "CTRMEM"}  # fmt: skip
# Newtons per force unit (the unit systems of solver/units.py).
_NEWTONS = {"lbf": 4.4482216152605, "N": 1.0}
BLOCK_ORDER = ("quad", "triangle", "line", "vertex")
DEFAULT_FRAMES = 200
NO_PROPERTY = -1


@dataclass(frozen=True)
class Mesh:
    """The model as VTU points and cells: ``cells[kind]`` (n, nodes) point indices, and per cell its
    element type code, element id, property id and volume (NaN where an element has none)."""

    units: str
    points: np.ndarray  # (n_grids, 3) basic coordinates
    grid_ids: np.ndarray  # (n_grids,)
    cells: dict[str, np.ndarray]
    element_type: dict[str, np.ndarray]
    element_id: dict[str, np.ndarray]
    property_id: dict[str, np.ndarray]
    volume: dict[str, np.ndarray]

    def cell_field(self, by_element: dict[tuple[str, int], float], default: float = math.nan) -> dict[str, np.ndarray]:
        """A per-cell array from values keyed by (card family, element id): ("mass", id) for CONM2,
        ("element", id) for every other (NASTRAN keeps the two id spaces apart)."""
        mass = ELEMENT_TYPES["CONM2"]
        out = {}
        for kind in self.cells:
            keys = zip(self.element_type[kind], self.element_id[kind], strict=True)
            out[kind] = np.array(
                [by_element.get(("mass" if t == mass else "element", int(i)), default) for t, i in keys], float
            )
        return out


def card_name(entity, fallback: str) -> str:
    """The card an element was read from (its ``source``, "CQUAD2 12 at line 40"), else ``fallback``."""
    head = (entity.source or "").split(" ", 1)[0]
    return head if head in ELEMENT_TYPES else fallback


def build_mesh(model: StructuralModel) -> Mesh:
    index = model.grid_index
    xyz = model.xyz
    rows: dict[str, list[tuple[list[int], str, int, int, float]]] = {k: [] for k in BLOCK_ORDER}
    rod_area = {p.id: p.A for p in model.rod_properties}
    bar_area = {p.id: p.A for p in model.bar_properties}
    shear_t = {p.id: p.t for p in model.shear_properties}
    shell_t = {p.id: p.t for p in model.shell_properties}

    def nodes(grids):
        return [index[g] for g in grids]

    for r in model.rods:
        n = nodes(r.grids)
        rows["line"].append((n, card_name(r, "CROD"), r.id, r.pid, _length(xyz, n) * rod_area[r.pid]))
    for b in model.bars:
        n = nodes(b.grids)
        rows["line"].append((n, "CBAR", b.id, b.pid, _length(xyz, n) * bar_area[b.pid]))
    for s in model.shear_panels:
        n = nodes(s.grids)
        rows["quad"].append((n, "CSHEAR", s.id, s.pid, _area(xyz, n) * shear_t[s.pid]))
    for s in model.shells:
        n = nodes(s.grids)
        kind = "quad" if len(n) == 4 else "triangle"
        rows[kind].append((n, card_name(s, _SHELL_CARDS[s.kind]), s.id, s.pid, _area(xyz, n) * shell_t[s.pid]))
    for s in model.springs:
        two = s.g2 is not None and s.g2 != s.g1
        n = nodes([s.g1, s.g2] if two else [s.g1])
        rows["line" if two else "vertex"].append((n, card_name(s, "CELAS2"), s.id, NO_PROPERTY, math.nan))
    for m in model.masses:
        rows["vertex"].append((nodes([m.grid]), "CONM2", m.id, NO_PROPERTY, math.nan))

    kinds = [k for k in BLOCK_ORDER if rows[k]]
    return Mesh(
        units=model.units,
        points=np.array(xyz, dtype=float).reshape(-1, 3),
        grid_ids=np.array([g.id for g in model.grids], dtype=np.int64),
        cells={k: np.array([r[0] for r in rows[k]], dtype=np.int64) for k in kinds},
        element_type={k: np.array([ELEMENT_TYPES[r[1]] for r in rows[k]], dtype=np.int32) for k in kinds},
        element_id={k: np.array([r[2] for r in rows[k]], dtype=np.int64) for k in kinds},
        property_id={k: np.array([r[3] for r in rows[k]], dtype=np.int64) for k in kinds},
        volume={k: np.array([r[4] for r in rows[k]], dtype=float) for k in kinds},
    )


def _length(xyz: np.ndarray, n: list[int]) -> float:
    return float(np.linalg.norm(xyz[n[1]] - xyz[n[0]]))


def _area(xyz: np.ndarray, n: list[int]) -> float:
    """A triangle's area; a quadrilateral's as half its diagonals' cross product (exact when flat)."""
    p = xyz[n]
    if len(n) == 3:
        return 0.5 * float(np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0])))
    return 0.5 * float(np.linalg.norm(np.cross(p[2] - p[0], p[3] - p[1])))


def unit_field_data(units: str) -> dict[str, np.ndarray]:
    """``unit_length_in`` = [0.0254] (m), ``unit_force_lbf`` = [4.448…] (N), ``unit_time_s`` = [1.0] (s)."""
    u = unit_system(units)
    return {
        f"unit_length_{u.length}": np.array([u.metres_per_length]),
        f"unit_force_{u.force}": np.array([_NEWTONS[u.force]]),
        f"unit_time_{u.time}": np.array([1.0]),
    }


def to_meshio(
    mesh: Mesh,
    point_data: dict[str, np.ndarray] | None = None,
    cell_data: dict[str, dict[str, np.ndarray]] | None = None,
    field_data: dict[str, float | np.ndarray] | None = None,
) -> meshio.Mesh:
    """The mesh with its ids, the unit field data and the given fields (cell data as kind → array)."""
    kinds = list(mesh.cells)
    cells = {"element_type": mesh.element_type, "element_id": mesh.element_id, "property_id": mesh.property_id}
    cells |= cell_data or {}
    fields = unit_field_data(mesh.units)
    used = sorted({int(c) for a in mesh.element_type.values() for c in a})
    fields |= {f"element_type_{name}": np.array([code], dtype=np.int32) for name, code in ELEMENT_TYPES.items()
               if code in used}  # fmt: skip
    fields |= {k: np.atleast_1d(np.asarray(v)) for k, v in (field_data or {}).items()}
    return meshio.Mesh(
        mesh.points,
        [(k, mesh.cells[k]) for k in kinds],
        point_data={"grid_id": mesh.grid_ids, **(point_data or {})},
        cell_data={name: [by_kind[k] for k in kinds] for name, by_kind in cells.items()},
        field_data=fields,
    )


def write_vtu(path: str | Path, mesh: meshio.Mesh) -> Path:
    """``meshio.write`` as VTU, with the mesh's field data: meshio 5.3 reads a VTU's FieldData but does
    not write it, so it is inserted here (ASCII arrays, each value written to round-trip exactly)."""
    path = Path(path)
    fields, mesh.field_data = mesh.field_data, {}
    try:
        meshio.write(path, mesh, file_format="vtu")
    finally:
        mesh.field_data = fields
    if fields:
        text = path.read_text()
        tag = "<UnstructuredGrid>"
        at = text.index(tag) + len(tag)
        path.write_text(text[:at] + "\n" + _field_data_xml(fields) + text[at:])
    return path


def _field_data_xml(fields: dict[str, np.ndarray]) -> str:
    root = ET.Element("FieldData")
    for name, value in fields.items():
        a = np.atleast_1d(np.asarray(value))
        kind = "Float64" if a.dtype.kind == "f" else ("Int32" if a.dtype.itemsize <= 4 else "Int64")
        da = ET.SubElement(root, "DataArray", type=kind, Name=name, NumberOfTuples=str(a.size), format="ascii")
        da.text = " ".join(repr(float(v)) if kind == "Float64" else str(int(v)) for v in a.ravel())
    return ET.tostring(root, encoding="unicode")


def _vectors(grid_values: np.ndarray, names=("displacement", "rotation")) -> dict[str, np.ndarray]:
    """(n_grids, 6) basic components → the named 3-vectors (translations, rotations)."""
    v = np.asarray(grid_values, dtype=float).reshape(-1, 6)
    return {names[0]: np.ascontiguousarray(v[:, :3]), names[1]: np.ascontiguousarray(v[:, 3:])}


def write_mesh(path: str | Path, model: StructuralModel, mesh: Mesh | None = None) -> Path:
    """The model alone: points, cells, ids."""
    path = Path(path)
    return write_vtu(path, to_meshio(mesh or build_mesh(model)))


# ---------------------------------------------------------------- collections


def write_pvd(path: str | Path, entries: list[tuple[float, str]]) -> Path:
    """A ParaView collection: each (timestep, file name relative to the .pvd) as one DataSet."""
    path = Path(path)
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=str(name))
    ET.indent(root)
    path.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    return path


def read_pvd(path: str | Path) -> list[tuple[float, Path]]:
    """(timestep, file path) of a collection's data sets, in file order."""
    path = Path(path)
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file")) for d in root.iter("DataSet")]


# ---------------------------------------------------------------- modes


def write_modes(folder: str | Path, model: StructuralModel, modes: ModalResult, *, stem: str = "mode") -> Path:
    """One VTU per mode (``displacement``, ``rotation``: the basic mode shape as the solver normalized it)
    and ``<stem>s.pvd`` indexed by mode number; returns the .pvd."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mesh = build_mesh(model)
    width = len(str(modes.n_modes))
    entries = []
    for j in range(modes.n_modes):
        name = f"{stem}_{j + 1:0{width}d}.vtu"
        fields = {
            "mode": j + 1,
            "TimeValue": float(j + 1),  # what ParaView reads as the time of a file opened alone or as a series
            "frequency_hz": float(modes.frequencies_hz[j]),
            "generalized_mass": float(modes.generalized_mass[j]),
            "rigid": int(modes.rigid[j]),
            f"normalization_{modes.normalization}": 1,
        }
        write_vtu(folder / name, to_meshio(mesh, _vectors(modes.grid_shape(j)), field_data=fields))
        entries.append((j + 1, name))
    return write_pvd(folder / f"{stem}s.pvd", entries)


# ---------------------------------------------------------------- static and inertial load cases


def energy_by_element(element_energy: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[tuple[str, int], float]:
    """``StaticResult.element_energy`` (family → ids, energies) keyed as ``Mesh.cell_field`` reads it."""
    return {("element", int(i)): float(e) for ids, en in element_energy.values() for i, e in zip(ids, en, strict=True)}


def static_mesh(
    model: StructuralModel,
    displacements: np.ndarray,
    loads: np.ndarray | None = None,
    element_energy: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    field_data: dict | None = None,
    mesh: Mesh | None = None,
) -> meshio.Mesh:
    """A load case: point vectors ``displacement``/``rotation`` (basic, (n_grids, 6)), ``load``/``moment``
    (the applied basic forces and moments, (n_grids, 6)) and, given the element energies, cell data
    ``strain_energy`` (per element; 0 for a CONM2) and ``strain_energy_density`` (per unit volume; NaN
    for springs and masses, which have no volume)."""
    mesh = mesh or build_mesh(model)
    points = _vectors(displacements)
    if loads is not None:
        points |= _vectors(loads, ("load", "moment"))
    cells = {}
    if element_energy is not None:
        by_el = energy_by_element(element_energy) | {("mass", m.id): 0.0 for m in model.masses}
        energy = mesh.cell_field(by_el)
        cells["strain_energy"] = energy
        cells["strain_energy_density"] = {k: energy[k] / mesh.volume[k] for k in energy}
    return to_meshio(mesh, points, cells, field_data)


def write_static(path: str | Path, model: StructuralModel, displacements, loads=None, element_energy=None,
                 field_data=None) -> Path:  # fmt: skip
    """``static_mesh`` written to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_vtu(path, static_mesh(model, displacements, loads, element_energy, field_data))


# ---------------------------------------------------------------- a 3-D ride


def frame_rows(n_rows: int, frames: int) -> np.ndarray:
    """At most ``frames`` history rows, evenly spaced, the first and the last included."""
    if n_rows < 1 or frames < 1:
        return np.zeros(0, dtype=int)
    if frames == 1:
        return np.array([0])
    return np.unique(np.round(np.linspace(0, n_rows - 1, min(frames, n_rows))).astype(int))


def write_ride(
    folder: str | Path, model: StructuralModel, ride: SpatialRide, *, frames: int = DEFAULT_FRAMES, stem: str = "ride"
) -> Path:
    """``<stem>_NNNN.vtu`` at evenly spaced history rows (point vectors ``displacement``/``rotation``,
    every grid's basic motion u = T η about the sled's reference position; field data ``time_s``,
    ``row``, ``downtrack_position``, ``strain_energy`` ½ηᵀKη) and ``<stem>.pvd`` indexed by ride time."""
    from solver.ride.spatial.results import dynamic_strain_energy

    history = ride.history
    if history is None:
        raise ValueError("the ride has no history to export")
    order = [ride.system.grids.index(g.id) if g.id in ride.system.grids else -1 for g in model.grids]
    if -1 in order:
        raise ValueError("the ride's reduction does not recover every grid of the model")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mesh = build_mesh(model)
    rows = frame_rows(len(history.t), frames)
    rows = rows[np.all(np.isfinite(history.eta[rows]), axis=1)]  # a diverged ride's rows after the divergence
    energy = dynamic_strain_energy(ride.system, history.eta[rows])
    width = max(4, len(str(len(rows) - 1)))
    entries = []
    for n, (row, U) in enumerate(zip(rows, energy, strict=True)):
        u = ride.grid_displacements(int(row))[order]
        t = float(history.t[row])
        fields = {
            "time_s": t,
            "TimeValue": t,
            "row": int(row),
            "downtrack_position": float(history.X[row]),
            "strain_energy": float(U),
        }
        name = f"{stem}_{n:0{width}d}.vtu"
        write_vtu(folder / name, to_meshio(mesh, _vectors(u), field_data=fields))
        entries.append((t, name))
    return write_pvd(folder / f"{stem}.pvd", entries)
