"""The sled's modes, weights and sensitivities, and the generated part of its document.

``doc_section`` is what ``examples/mx_forebody_a.md`` holds between ``DOC_BEGIN`` and ``DOC_END``:
a sketch, the stations, the properties as in the deck, the weights, the six modes against the
thesis's, and each frequency's sensitivity to the design's assumptions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from solver.fe.assembly import assemble
from solver.fe.modal import solve_modes
from solver.fe.model import StructuralModel
from solver.fe.participation import direction_fractions, mode_kinds

from .design import (
    BULKHEAD,
    FIN_QUAD,
    FIN_TRIA,
    FLOOR,
    FLOOR_LEFT,
    FLOOR_RIGHT,
    GRAVITY,
    LOAD_SET,
    N_MODES,
    POST,
    RING_FLOOR_RIGHT,
    ROOF,
    SLIPPER_BEAM,
    WALL,
    SledDesign,
)
from .layout import DeckData, deck_data, grid_id
from .native import build_model, gravity_forces

THESIS_FREQUENCIES = {1: 103.0, 6: 212.0}  # Hz, thesis §V and Fig. 10 (λ1 ≈ 103, λ6 = 212)
THESIS_KINDS = ("vertical bending",) * 3 + ("lateral (in-plane)",) * 2 + ("vertical bending",)


@dataclass(frozen=True)
class ModeRow:
    number: int
    frequency_hz: float
    kind: str
    vertical: float  # fraction of translational kinetic energy in z
    lateral: float  # … in y
    generalized_mass: float
    vertical_symmetry: str  # "symmetric" or "antisymmetric": z motion mirrored about the centre plane
    energy_station: float  # x of the centroid of the mode's translational kinetic energy
    fin_share: float  # fraction of that energy in the fin's grids


def mode_rows(model: StructuralModel) -> list[ModeRow]:
    """The deck's own modal run: SPC = slippers (T1 T2 T3), METHOD = the EIGR (6 roots, MAX)."""
    result = solve_modes(model)
    fractions = direction_fractions(result)
    masses = result.system.mass_diagonal_basic.reshape(-1, 6)[:, :3]
    xyz = model.xyz
    mirror = _mirror_grids(xyz)
    fin = np.array([g.id >= RING_FLOOR_RIGHT for g in model.grids])
    rows = []
    for j, (f, kind) in enumerate(zip(result.frequencies_hz, mode_kinds(result), strict=True)):
        u = result.grid_shape(j)[:, :3]
        energy = (masses * u**2).sum(axis=1)
        w = u[:, 2]
        symmetric = np.sum((w + w[mirror]) ** 2) >= np.sum((w - w[mirror]) ** 2)
        rows.append(
            ModeRow(
                number=j + 1,
                frequency_hz=float(f),
                kind=kind,
                vertical=float(fractions[j, 2]),
                lateral=float(fractions[j, 1]),
                generalized_mass=float(result.generalized_mass[j]),
                vertical_symmetry="symmetric" if symmetric else "antisymmetric",
                energy_station=float(energy @ xyz[:, 0] / energy.sum()),
                fin_share=float(energy[fin].sum() / energy.sum()),
            )
        )
    return rows


def _mirror_grids(xyz: np.ndarray) -> np.ndarray:
    """Index of each grid's mirror image in the centre plane y = 0 (the model is symmetric)."""
    mirrored = xyz * np.array([1.0, -1.0, 1.0])
    distance = np.linalg.norm(xyz[None, :, :] - mirrored[:, None, :], axis=2)
    return np.argmin(distance, axis=1)


def element_weights(data: DeckData) -> dict[str, float]:
    """Weight (lbf) of each group of elements: structural mass plus NSM, times g."""
    xyz = {g: pos for g, (pos, _) in data.grids.items()}
    rho = {mid: density or 0.0 for mid, _, _, _, density in data.materials}  # as the deck holds it
    per_area = {pid: rho[mid] * t1 + nsm for pid, mid, t1, _, _, _, _, nsm in data.pquad1}
    per_area |= {pid: rho[mid] * t + (nsm or 0.0) for pid, mid, t, nsm in data.pshear + data.pquad2 + data.ptria2}
    per_length = {pid: rho[mid] * a for pid, mid, a in data.prod}
    names = {
        FLOOR: "floor (CQUAD1)",
        ROOF: "roof (CQUAD1)",
        WALL: "longitudinal bulkheads (CSHEAR)",
        BULKHEAD: "transverse bulkheads (CSHEAR)",
        POST: "posts (CROD, massless)",
        SLIPPER_BEAM: "slipper beams (CROD)",
        FIN_QUAD: "fin (CQUAD2, CTRIA2)",
        FIN_TRIA: "fin (CQUAD2, CTRIA2)",
    }
    weights: dict[str, float] = {}
    for e in data.elements:
        points = [xyz[g] for g in e.grids]
        is_rod = e.card == "CROD"
        mass = per_length[e.pid] * math.dist(*points) if is_rod else per_area[e.pid] * _polygon_area(points)
        weights[names[e.pid]] = weights.get(names[e.pid], 0.0) + mass * GRAVITY
    return weights


def _polygon_area(points) -> float:
    """Area of a flat (or nearly flat) polygon in 3-D: half the norm of Σ pᵢ × pᵢ₊₁."""
    sx = sy = sz = 0.0
    for (x1, y1, z1), (x2, y2, z2) in zip(points, points[1:] + points[:1], strict=True):
        sx += y1 * z2 - z1 * y2
        sy += z1 * x2 - x1 * z2
        sz += x1 * y2 - y1 * x2
    return 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)


SENSITIVITY_PARAMETERS = {
    "box length (all stations)": lambda d, s: replace(d, stations=tuple(x * s for x in d.stations)),
    "box height": lambda d, s: replace(d, height=d.height * s),
    "box width": lambda d, s: replace(d, half_width=d.half_width * s),
    "aluminium E": lambda d, s: replace(d, E=d.E * s),
    "core shear modulus": lambda d, s: replace(d, core_shear_modulus=d.core_shear_modulus * s),
    "core density": lambda d, s: replace(d, core_weight_density=d.core_weight_density * s),
    "slipper-beam area": lambda d, s: replace(d, slipper_beam_area=d.slipper_beam_area * s),
    "floor payload": lambda d, s: replace(d, floor_payload_weight=d.floor_payload_weight * s),
    "roof payload": lambda d, s: replace(d, roof_payload_weight=d.roof_payload_weight * s),
}


def sensitivities(d: SledDesign, step: float = 0.02) -> dict[str, list[float]]:
    """d ln f / d ln p of the six frequencies, by central differences (±2 %), for each parameter."""
    out = {}
    for name, change in SENSITIVITY_PARAMETERS.items():
        up = [r.frequency_hz for r in mode_rows(build_model(change(d, 1 + step)))]
        down = [r.frequency_hz for r in mode_rows(build_model(change(d, 1 - step)))]
        out[name] = [math.log(u / w) / math.log((1 + step) / (1 - step)) for u, w in zip(up, down, strict=True)]
    return out


DOC_BEGIN = "<!-- BEGIN GENERATED by examples/build_mx_forebody.py --doc: do not edit by hand -->"
DOC_END = "<!-- END GENERATED -->"


def doc_section(d: SledDesign) -> str:
    """The document's generated part: sketch, stations, properties, weights, modes, sensitivities."""
    model = build_model(d)
    data = deck_data(d, gravity_forces(model))
    parts = [
        DOC_BEGIN,
        "",
        "### Sketch (dimensions in inches)",
        "",
        "```",
        *_sketch(d),
        "```",
        "",
        *_station_table(d),
        "",
        *_property_table(data, d),
        "",
        *_weight_table(data, d, model),
        "",
        *_mode_table(model, d),
        "",
        *_sensitivity_table(d),
        "",
        DOC_END,
    ]
    return "\n".join(parts)


def _sketch(d: SledDesign) -> list[str]:
    """Side and top views, not to scale (bays drawn equal), with the design's numbers."""
    xs = d.stations
    front, ring, apex = xs[-1], xs[-1] + d.ring_length, xs[-1] + d.ring_length + d.bow_length
    aft, fwd = xs[d.aft_slipper_station - 1], xs[d.forward_slipper_station - 1]
    bays = "+----" * (d.n_stations - 1) + "+"
    walls = "|    " * (d.n_stations - 1) + "|"
    under = [" "] * len(bays)
    for s, mark in ((d.aft_slipper_station, "A"), (d.forward_slipper_station, "F")):
        under[5 * (s - 1)] = mark
    bulk = [" "] * len(bays)
    for s in d.bulkheads:
        bulk[5 * (s - 1)] = "B"
    lines = [
        "SIDE VIEW (x forward, z up; not to scale)",
        f"  z = {d.height:<6g}{bays}--------+",
        f"            {walls}  fin   |  \\",
        f"            {walls}        |    >  apex, z = {d.height / 2:g}",
        f"            {walls}        |  /",
        f"  z = 0     {bays}--------+",
        f"            {''.join(under)}",
        f"            {''.join(bulk)}",
        "",
        "TOP VIEW (x forward, y left; not to scale)",
        f"  y = {d.half_width:<+6g}{bays}.",
        f"            {walls} `------+  ring, y = ±{d.ring_half_width:g}",
        f"  y = 0     {bays}  web   |   >  apex",
        f"            {walls} .------+",
        f"  y = {-d.half_width:<+6g}{bays}'",
        f"            {''.join(under)}",
        "",
        f"  stations 1-{d.n_stations} at x = {', '.join(f'{x:g}' for x in xs)}",
        f"  A: aft slippers A1 (right, y < 0) and A2 (left) at x = {aft:g};"
        f" F: forward slippers F1 (right) and F2 (left) at x = {fwd:g}",
        f"  B: transverse bulkheads at x = {', '.join(f'{xs[s - 1]:g}' for s in d.bulkheads)}",
        f"  fin: side plates from x = {front:g} to the ring at x = {ring:g}, bow to the apex at x = {apex:g}",
        f"  roof and floor mid-planes {d.height:g} apart; walls at y = ±{d.half_width:g} and 0",
    ]
    return [line.rstrip() for line in lines]


def _station_table(d: SledDesign) -> list[str]:
    rows = ["| station | x (in) | transverse bulkhead | slippers |", "|---|---|---|---|"]
    for s, x in enumerate(d.stations, start=1):
        slippers = {
            d.aft_slipper_station: "A1 (grid {}), A2 (grid {})",
            d.forward_slipper_station: "F1 (grid {}), F2 (grid {})",
        }
        text = slippers.get(s, "").format(grid_id(s, FLOOR_RIGHT), grid_id(s, FLOOR_LEFT))
        rows.append(f"| {s} | {x:g} | {'yes' if s in d.bulkheads else ''} | {text} |")
    return rows


def _property_table(data: DeckData, d: SledDesign) -> list[str]:
    rows = [
        "| property | card | values as in the deck | derived from |",
        "|---|---|---|---|",
    ]
    for (pid, _, t1, _, inertia, _, t3, nsm), panel, name in zip(
        data.pquad1, (d.floor_panel, d.other_panel), ("floor", "roof"), strict=True
    ):
        rows.append(
            f"| {pid} {name} | PQUAD1 | T1 = {t1:g}, I = {inertia:g} in⁴/in, T3 = {t3:g}, NSM = {nsm:.4g} | "
            f"faces {panel.face:g} + {panel.face:g} in, core {panel.core:g} in, h = {panel.centroid_distance:g} in |"
        )
    for pid, _, t, nsm in data.pshear:
        name = "walls" if pid == WALL else "transverse bulkheads"
        rows.append(
            f"| {pid} {name} | PSHEAR | T = {t:g}, NSM = {nsm:.4g} | both faces of a .126/1.874 panel; NSM its core |"
        )
    for pid, _, a in data.prod:
        name = "posts" if pid == POST else "slipper beams"
        how = "faces × mean bay length; MAT1 3 (no RHO)" if pid == POST else "assumed extrusion; MAT1 1"
        rows.append(f"| {pid} {name} | PROD | A = {a:g} in² | {how} |")
    rows.append(
        f"| {FIN_QUAD}/{FIN_TRIA} fin | PQUAD2/PTRIA2 | T = {d.fin_thickness:g} | thesis: .19 in homogeneous plates |"
    )
    (_, E, _, nu, rho), (_, _, Gc, _, _) = data.materials[0], data.materials[1]
    rows += [
        "",
        f"MAT1 1 aluminium: E = {E:g} psi, ν = {nu:g}, RHO = {rho:g} lbf·s²/in⁴ ({d.aluminium_weight_density:g} lbf/in³ / {GRAVITY:g} in/s²; "
        "no PARAM WTMASS). MAT1 2 core: G = "
        f"{Gc:g} psi, density {d.core_weight_density * 1728:g} lb/ft³ (as NSM). MAT1 3: MAT1 1 without RHO.",
    ]
    return rows


def _weight_table(data: DeckData, d: SledDesign, model: StructuralModel) -> list[str]:
    weights = element_weights(data)
    lumped = float(assemble(model).mass_diagonal_basic.reshape(-1, 6)[:, 2].sum()) * GRAVITY
    rows = ["| group | weight (lbf) |", "|---|---|"]
    rows += [f"| {name} | {w:.1f} |" for name, w in weights.items()]
    rows.append(f"| **total** | **{sum(weights.values()):.1f}** |")
    rows += [
        "",
        f"Lumped vertical masses × g, summed over the grids: {lumped:.1f} lbf (the 1 g FORCE set, LOAD {LOAD_SET}).",
    ]
    return rows


def _mode_table(model: StructuralModel, d: SledDesign) -> list[str]:
    rows = [
        "| mode | frequency (Hz) | thesis (Hz) | kind | vertical participation | lateral | "
        "z motion left/right | energy centroid x (in) | fin's share | generalized mass (MAX) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in mode_rows(model):
        thesis = f"{THESIS_FREQUENCIES[r.number]:g}" if r.number in THESIS_FREQUENCIES else ""
        want = THESIS_KINDS[r.number - 1]
        kind = r.kind if r.kind == want else f"{r.kind} (thesis: {want})"
        rows.append(
            f"| {r.number} | {r.frequency_hz:.2f} | {thesis} | {kind} | {r.vertical:.3f} | {r.lateral:.3f} | "
            f"{r.vertical_symmetry} | {r.energy_station:.0f} | {r.fin_share:.2f} | {r.generalized_mass:.4g} |"
        )
    unloaded = ", ".join(f"{r.frequency_hz:.1f}" for r in mode_rows(build_model(without_payload(d))))
    rows += [
        "",
        f"Without the payload NSM ({d.floor_payload_weight:g} lbf on the floor, {d.roof_payload_weight:g} lbf "
        f"on the roof) the six frequencies would be {unloaded} Hz.",
    ]
    return rows


def without_payload(d: SledDesign) -> SledDesign:
    return replace(d, floor_payload_weight=0.0, roof_payload_weight=0.0)


def _sensitivity_table(d: SledDesign) -> list[str]:
    table = sensitivities(d)
    rows = [
        "Sensitivity d ln f / d ln p (a 1 % increase of p changes f by about that many %):",
        "",
        "| parameter p | " + " | ".join(f"mode {j}" for j in range(1, N_MODES + 1)) + " |",
        "|---|" + "---|" * N_MODES,
    ]
    rows += [f"| {name} | " + " | ".join(f"{v:+.2f}" for v in values) + " |" for name, values in table.items()]
    return rows


def write_doc(section: str, path: Path) -> None:
    """Replace the generated part of the document at ``path`` by ``section``."""
    text = path.read_text()
    start, end = text.index(DOC_BEGIN), text.index(DOC_END) + len(DOC_END)
    path.write_text(text[:start] + section + text[end:])
