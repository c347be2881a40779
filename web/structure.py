"""What of a structural model is drawn, as plain arrays: panels, line elements, masses, slippers.

The viewer draws a model the way a NASTRAN pre-processor does: shell and membrane panels
(QUAD4, QUAD1, TRIA3, QDMEM…) as shaded surfaces, grouped by property so floor, walls and fin read
apart; bars, rods and shear panels (CSHEAR carries no membrane or bending stiffness, so the viewer
shows it as its outline, not as a surface) as lines; CONM2 masses as points; the slipper support
points and the two rails under them. Every array indexes ``model.grids`` in order, so a
displacement field (n_grids, 6) from the modal or static solver moves the drawing directly.

``element_volumes`` gives what a strain-energy *density* needs: area × thickness for panels,
A × length for rods and bars.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.fe.model import StructuralModel

# NASTRAN's quadrilaterals are split along the 1-3 diagonal; the drawing does not depend on it.
# Beyond this many panel edges a mesh is drawn by its surfaces and its boundary only: each outline is a
# screen-space line (a textured quad), and tens of thousands of them cost a software-WebGL browser
# most of its frame time (bench/viewer.py: the 10⁴-node plate's 19 800 edges took it from 4 to 1 frame/s).
DENSE_EDGES = 4_000
_QUAD_TRIANGLES = ((0, 1, 2), (0, 2, 3))
RIGHT_RAIL_SLIPPERS = ("F1", "A1")  # docs/design.md §3: F1 and A1 ride the right rail (y < 0 side)


@dataclass(frozen=True)
class PanelGroup:
    """The panels of one property, triangulated: what one shaded surface of one colour draws."""

    property_id: int
    label: str  # "PSHELL 3, t = 2 in" — the legend entry
    triangles: np.ndarray  # (T, 3) grid indices
    element_ids: np.ndarray  # (T,) the element each triangle belongs to


@dataclass(frozen=True)
class LineGroup:
    """Line elements of one family (bars, rods, shear-panel outlines) as grid-index pairs."""

    family: str
    segments: np.ndarray  # (L, 2) grid indices
    element_ids: np.ndarray  # (L,)


@dataclass(frozen=True)
class Slipper:
    name: str
    grid: int
    index: int  # into model.grids
    position: np.ndarray  # (3,)


@dataclass(frozen=True)
class StructureGeometry:
    xyz: np.ndarray  # (n_grids, 3) basic
    grid_ids: np.ndarray
    panels: list[PanelGroup]
    lines: list[LineGroup]
    panel_edges: np.ndarray  # (E, 2) unique panel edges: the element outlines on the surfaces
    boundary_edges: np.ndarray  # (B, 2) the edges of one panel only: the mesh's free boundary
    mass_positions: np.ndarray  # (M, 3) CONM2 centres of gravity
    mass_values: np.ndarray  # (M,)
    slippers: list[Slipper] = field(default_factory=list)
    units: str = "in-lbf-s"

    @property
    def size(self) -> float:
        """The model's largest extent: the length every marker and exaggeration is scaled by."""
        span = np.ptp(self.xyz, axis=0) if len(self.xyz) else np.ones(3)
        return float(max(span.max(), 1e-12))

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.xyz.min(axis=0) + self.xyz.max(axis=0))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of the box holding the model and its rails: what a camera view frames."""
        points = [self.xyz, *(ends for _, ends in self.rails())]
        every = np.concatenate(points) if len(self.xyz) else np.zeros((1, 3))
        return every.min(axis=0), every.max(axis=0)

    def all_triangles(self) -> np.ndarray:
        if not self.panels:
            return np.zeros((0, 3), dtype=np.int64)
        return np.concatenate([p.triangles for p in self.panels])

    @property
    def dense(self) -> bool:
        """Too many element outlines to draw them all (see DENSE_EDGES)."""
        return len(self.panel_edges) > DENSE_EDGES

    def line_segments(self) -> np.ndarray:
        """The line elements (bars, rods, shear-panel outlines)."""
        parts = [g.segments for g in self.lines if len(g.segments)]
        return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)

    def wireframe(self) -> np.ndarray:
        """Line elements with every panel outline — or, for a dense mesh, with its free boundary."""
        parts = [self.line_segments(), self.boundary_edges if self.dense else self.panel_edges]
        parts = [p for p in parts if len(p)]
        return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)

    def rails(self) -> list[tuple[str, np.ndarray]]:
        """(label, (2, 3) end points) of each rail: a line under its slippers along x, 20 % longer
        than the model so the sled visibly rides on it."""
        out = []
        x0, x1 = self.xyz[:, 0].min(), self.xyz[:, 0].max()
        margin = 0.2 * (x1 - x0 + 1e-12)
        for side, names in (("right rail", RIGHT_RAIL_SLIPPERS), ("left rail", ("F2", "A2"))):
            on = [s for s in self.slippers if s.name in names]
            if not on:
                continue
            y = float(np.mean([s.position[1] for s in on]))
            z = float(min(s.position[2] for s in on)) - 0.01 * self.size
            out.append(
                (f"{side} ({', '.join(s.name for s in on)})", np.array([[x0 - margin, y, z], [x1 + margin, y, z]]))
            )
        return out


def build_geometry(model: StructuralModel, slipper_grids: dict[str, int] | None = None) -> StructureGeometry:
    """The drawable geometry of ``model`` with its slippers (name → grid), if known."""
    index = model.grid_index
    xyz = model.xyz
    labels = _property_labels(model)
    by_pid: dict[int, tuple[list, list]] = {}
    edges: dict[tuple[int, int], int] = {}  # edge → how many panels share it
    for shell in model.shells:
        g = [index[i] for i in shell.grids]
        tris = [(g[a], g[b], g[c]) for a, b, c in _QUAD_TRIANGLES] if len(g) == 4 else [tuple(g)]
        tri_list, ids = by_pid.setdefault(shell.pid, ([], []))
        tri_list.extend(tris)
        ids.extend([shell.id] * len(tris))
        for a, b in zip(g, g[1:] + g[:1], strict=True):
            key = (min(a, b), max(a, b))
            edges[key] = edges.get(key, 0) + 1
    panels = [
        PanelGroup(pid, labels.get(("shell", pid), f"property {pid}"), np.array(t, dtype=np.int64), np.array(i))
        for pid, (t, i) in sorted(by_pid.items())
    ]
    lines = []
    for family, elements in (("bar", model.bars), ("rod", model.rods)):
        if elements:
            seg = np.array([[index[e.grids[0]], index[e.grids[1]]] for e in elements], dtype=np.int64)
            lines.append(LineGroup(family, seg, np.array([e.id for e in elements])))
    if model.shear_panels:
        seg, ids = [], []
        for panel in model.shear_panels:
            g = [index[i] for i in panel.grids]
            seg += [[a, b] for a, b in zip(g, g[1:] + g[:1], strict=True)]
            ids += [panel.id] * 4
        lines.append(LineGroup("shear panel", np.array(seg, dtype=np.int64), np.array(ids)))
    mass_pos, mass_val = _concentrated_masses(model)
    slippers = []
    for name, grid in (slipper_grids or {}).items():
        if grid in index:
            slippers.append(Slipper(name, grid, index[grid], xyz[index[grid]].copy()))
    return StructureGeometry(
        xyz=xyz.copy(),
        grid_ids=np.array([g.id for g in model.grids]),
        panels=panels,
        lines=lines,
        panel_edges=np.array(sorted(edges), dtype=np.int64).reshape(-1, 2),
        boundary_edges=np.array(sorted(e for e, n in edges.items() if n == 1), dtype=np.int64).reshape(-1, 2),
        mass_positions=mass_pos,
        mass_values=mass_val,
        slippers=slippers,
        units=model.units,
    )


def _property_labels(model: StructuralModel) -> dict[tuple[str, int], str]:
    from solver.units import unit_system

    length = unit_system(model.units).length
    out = {}
    for p in model.shell_properties:
        sandwich = f", 12I/t³ = {p.bending_ratio:.3g}" if p.bending_ratio != 1.0 else ""
        out[("shell", p.id)] = f"shell property {p.id}: t = {p.t:.4g} {length}{sandwich}"
    return out


def _concentrated_masses(model: StructuralModel) -> tuple[np.ndarray, np.ndarray]:
    """CONM2 centres of gravity in basic (offset in basic, a defined system, or absolute for CID -1)."""
    pos, val = [], []
    index = model.grid_index
    for m in model.masses:
        base = model.xyz[index[m.grid]]
        off = np.asarray(m.offset, dtype=float)
        if m.cid == -1:
            p = off
        elif m.cid:
            p = base + off @ model.coord_by_id[m.cid].frame_at(base)
        else:
            p = base + off
        pos.append(p)
        val.append(m.mass)
    return np.array(pos, dtype=float).reshape(-1, 3), np.array(val, dtype=float)


def element_volumes(model: StructuralModel) -> dict[int, float]:
    """Element id → volume (model length³): what turns element strain energy into a density."""
    xyz, index = model.xyz, model.grid_index
    shell_t = {p.id: p.t for p in model.shell_properties}
    shear_t = {p.id: p.t for p in model.shear_properties}
    rod_a = {p.id: p.A for p in model.rod_properties}
    bar_a = {p.id: p.A for p in model.bar_properties}
    out: dict[int, float] = {}
    for e in model.shells:
        out[e.id] = _area(xyz[[index[g] for g in e.grids]]) * shell_t.get(e.pid, 0.0)
    for e in model.shear_panels:
        out[e.id] = _area(xyz[[index[g] for g in e.grids]]) * shear_t.get(e.pid, 0.0)
    for elements, areas in ((model.rods, rod_a), (model.bars, bar_a)):
        for e in elements:
            a, b = xyz[index[e.grids[0]]], xyz[index[e.grids[1]]]
            out[e.id] = float(np.linalg.norm(b - a)) * areas.get(e.pid, 0.0)
    return out


def _area(p: np.ndarray) -> float:
    """Area of a planar or warped polygon (half the norm of the summed cross products)."""
    c = p.mean(axis=0)
    rel = p - c
    return 0.5 * float(np.linalg.norm(np.cross(rel, np.roll(rel, -1, axis=0)).sum(axis=0)))
