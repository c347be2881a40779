"""The sled's layout: grids, elements and the bulk data as NASTRAN-95 cards would hold them.

The box is eight stations of six grids (floor and roof, right, centre and left); the fin adds a
ring of four grids and the bow's apex. ``deck_data`` numbers the elements and rounds every real
to its 8-column field, once, for both the native model and the deck.
"""

from __future__ import annotations

from dataclasses import dataclass

from .design import (
    ALUMINIUM,
    ALUMINIUM_NO_MASS,
    BOW_APEX,
    BULKHEAD,
    CORE,
    FIN_QUAD,
    FIN_TRIA,
    FLOOR,
    FLOOR_CENTRE,
    FLOOR_LEFT,
    FLOOR_RIGHT,
    POST,
    RING_FLOOR_LEFT,
    RING_FLOOR_RIGHT,
    RING_ROOF_LEFT,
    RING_ROOF_RIGHT,
    ROOF,
    ROOF_CENTRE,
    ROOF_LEFT,
    ROOF_RIGHT,
    SLIPPER_BEAM,
    WALL,
    SledDesign,
    fieldable,
)

# ---------------------------------------------------------------- geometry and topology


def grid_id(station: int, position: int) -> int:
    return 10 * station + position


def box_grid_positions(d: SledDesign) -> dict[int, tuple[float, float, float]]:
    y = {FLOOR_RIGHT: -d.half_width, FLOOR_CENTRE: 0.0, FLOOR_LEFT: d.half_width}
    y |= {ROOF_RIGHT: -d.half_width, ROOF_CENTRE: 0.0, ROOF_LEFT: d.half_width}
    positions = {}
    for s, x in enumerate(d.stations, start=1):
        for p in (FLOOR_RIGHT, FLOOR_CENTRE, FLOOR_LEFT, ROOF_RIGHT, ROOF_CENTRE, ROOF_LEFT):
            z = 0.0 if p <= FLOOR_LEFT else d.height
            positions[grid_id(s, p)] = (x, y[p], z)
    return positions


def fin_grid_positions(d: SledDesign) -> dict[int, tuple[float, float, float]]:
    x_ring = d.stations[-1] + d.ring_length
    w = d.ring_half_width
    return {
        RING_FLOOR_RIGHT: (x_ring, -w, 0.0),
        RING_FLOOR_LEFT: (x_ring, w, 0.0),
        RING_ROOF_RIGHT: (x_ring, -w, d.height),
        RING_ROOF_LEFT: (x_ring, w, d.height),
        BOW_APEX: (x_ring + d.bow_length, 0.0, d.height / 2.0),
    }


def slipper_grids(d: SledDesign) -> dict[str, int]:
    """F1/A1 ride the right rail (y < 0), F2/A2 the left (thesis Fig. 9 note; docs/design.md §3)."""
    return {
        "F1": grid_id(d.forward_slipper_station, FLOOR_RIGHT),
        "F2": grid_id(d.forward_slipper_station, FLOOR_LEFT),
        "A1": grid_id(d.aft_slipper_station, FLOOR_RIGHT),
        "A2": grid_id(d.aft_slipper_station, FLOOR_LEFT),
    }


def deck_plates(d: SledDesign, surface: str) -> list[tuple[int, ...]]:
    """Floor or roof: two cells across (right, left of the centre wall) in each of the bays."""
    right, centre, left = (
        (FLOOR_RIGHT, FLOOR_CENTRE, FLOOR_LEFT) if surface == "floor" else (ROOF_RIGHT, ROOF_CENTRE, ROOF_LEFT)
    )
    plates = []
    for s in range(1, d.n_stations):
        for a, b in ((right, centre), (centre, left)):
            plates.append((grid_id(s, a), grid_id(s + 1, a), grid_id(s + 1, b), grid_id(s, b)))
    return plates


def wall_panels(d: SledDesign) -> list[tuple[int, int, int, int]]:
    """The three longitudinal bulkheads, one shear panel per bay each (right, centre, left)."""
    panels = []
    for bottom, top in ((FLOOR_RIGHT, ROOF_RIGHT), (FLOOR_CENTRE, ROOF_CENTRE), (FLOOR_LEFT, ROOF_LEFT)):
        for s in range(1, d.n_stations):
            panels.append((grid_id(s, bottom), grid_id(s + 1, bottom), grid_id(s + 1, top), grid_id(s, top)))
    return panels


def bulkhead_panels(d: SledDesign) -> list[tuple[int, int, int, int]]:
    """The four transverse bulkheads, two cells each (right and left of the centre wall)."""
    panels = []
    for s in d.bulkheads:
        panels.append(
            (grid_id(s, FLOOR_RIGHT), grid_id(s, FLOOR_CENTRE), grid_id(s, ROOF_CENTRE), grid_id(s, ROOF_RIGHT))
        )
        panels.append(
            (grid_id(s, FLOOR_CENTRE), grid_id(s, FLOOR_LEFT), grid_id(s, ROOF_LEFT), grid_id(s, ROOF_CENTRE))
        )
    return panels


def posts(d: SledDesign) -> list[tuple[int, int]]:
    """Vertical rods where each longitudinal bulkhead crosses a station, but at the front station.

    There the fin's side plates (in-plane) and the front transverse bulkhead tie roof to floor.
    """
    return [
        (grid_id(s, bottom), grid_id(s, top))
        for s in range(1, d.n_stations)
        for bottom, top in ((FLOOR_RIGHT, ROOF_RIGHT), (FLOOR_CENTRE, ROOF_CENTRE), (FLOOR_LEFT, ROOF_LEFT))
    ]


def slipper_beams(d: SledDesign) -> list[tuple[int, int]]:
    """Longitudinal rods along the bottom of the side walls, bay by bay: the slipper beams over the rails."""
    return [
        (grid_id(s, side), grid_id(s + 1, side)) for side in (FLOOR_RIGHT, FLOOR_LEFT) for s in range(1, d.n_stations)
    ]


def fin_plates(d: SledDesign) -> tuple[list[tuple[int, ...]], list[tuple[int, ...]]]:
    """(quads, triangles) of the front fin.

    - side plates (quads) from the front station's side edges, narrowing to the ring;
    - the bow, two triangles from the ring's side edges to the apex;
    - the fin web, a vertical triangle in the centre plane from the front station's centre edge to
      the apex (it also ties the front roof and floor together where there is no post);
    - a roof gusset, a triangle from the roof's centre grid to the ring's top edge.

    Every fin grid lies where plates of at least two different planes meet, and the 17 in-plane
    constraints the plates put on the fin's 15 translations leave no mechanism: membrane action holds
    the fin in every direction, with no soft plate-bending mode of its own.
    """
    s = d.n_stations
    quads = [
        (grid_id(s, FLOOR_RIGHT), RING_FLOOR_RIGHT, RING_ROOF_RIGHT, grid_id(s, ROOF_RIGHT)),
        (grid_id(s, FLOOR_LEFT), grid_id(s, ROOF_LEFT), RING_ROOF_LEFT, RING_FLOOR_LEFT),
    ]
    trias = [
        (RING_FLOOR_RIGHT, BOW_APEX, RING_ROOF_RIGHT),
        (RING_FLOOR_LEFT, RING_ROOF_LEFT, BOW_APEX),
        (grid_id(s, FLOOR_CENTRE), BOW_APEX, grid_id(s, ROOF_CENTRE)),
        (grid_id(s, ROOF_CENTRE), RING_ROOF_RIGHT, RING_ROOF_LEFT),
    ]
    return quads, trias


# ---------------------------------------------------------------- the deck's data


@dataclass(frozen=True)
class Element:
    card: str  # CQUAD1, CSHEAR, CROD, CQUAD2, CTRIA2
    id: int
    pid: int
    grids: tuple[int, ...]


@dataclass(frozen=True)
class DeckData:
    """The bulk data as NASTRAN-95 cards would hold it, every real already 8-column exact."""

    title: str
    grids: dict[int, tuple[tuple[float, float, float], str]]  # id → (xyz, PS)
    materials: list[tuple]  # MAT1: (MID, E, G, NU, RHO), None = blank
    pquad1: list[tuple]  # (PID, MID1, T1, MID2, I, MID3, T3, NSM)
    pshear: list[tuple]  # (PID, MID, T, NSM)
    prod: list[tuple]  # (PID, MID, A)
    pquad2: list[tuple]  # (PID, MID, T, NSM)
    ptria2: list[tuple]  # (PID, MID, T, NSM)
    elements: list[Element]
    slippers: dict[str, int]
    forces: list[tuple]  # FORCE: (G, F, N1, N2, N3)


def post_area(d: SledDesign) -> float:
    """A post stands for the vertical direct stiffness of one bay length of its wall's faces."""
    bays = [b - a for a, b in zip(d.stations, d.stations[1:], strict=False)]
    return d.other_panel.faces * sum(bays) / len(bays)


def deck_data(d: SledDesign, forces: list[tuple] | None = None) -> DeckData:
    r = fieldable
    positions = box_grid_positions(d) | fin_grid_positions(d)
    floor, other = d.floor_panel, d.other_panel
    materials = [
        (ALUMINIUM, r(d.E), None, r(d.nu), r(d.aluminium_density)),
        (CORE, None, r(d.core_shear_modulus), None, None),
        (ALUMINIUM_NO_MASS, r(d.E), None, r(d.nu), None),
    ]
    pquad1 = [
        (
            pid,
            ALUMINIUM,
            r(p.faces),
            ALUMINIUM,
            r(p.bending_inertia),
            CORE,
            r(p.shear_thickness),
            r(d.core_mass(p) + d.payload_mass(payload)),
        )
        for pid, p, payload in ((FLOOR, floor, d.floor_payload_weight), (ROOF, other, d.roof_payload_weight))
    ]
    wall_core = r(d.core_mass(other))
    pshear = [(WALL, ALUMINIUM, r(other.faces), wall_core), (BULKHEAD, ALUMINIUM, r(other.faces), wall_core)]
    prod = [(POST, ALUMINIUM_NO_MASS, r(post_area(d))), (SLIPPER_BEAM, ALUMINIUM, r(d.slipper_beam_area))]
    pquad2 = [(FIN_QUAD, ALUMINIUM, r(d.fin_thickness), None)]
    ptria2 = [(FIN_TRIA, ALUMINIUM, r(d.fin_thickness), None)]
    fin_quads, fin_trias = fin_plates(d)
    elements = [
        *_numbered("CQUAD1", 101, FLOOR, deck_plates(d, "floor")),
        *_numbered("CQUAD1", 201, ROOF, deck_plates(d, "roof")),
        *_numbered("CSHEAR", 301, WALL, wall_panels(d)),
        *_numbered("CSHEAR", 401, BULKHEAD, bulkhead_panels(d)),
        *_numbered("CROD", 501, POST, posts(d)),
        *_numbered("CROD", 522, SLIPPER_BEAM, slipper_beams(d)),
        *_numbered("CQUAD2", 601, FIN_QUAD, fin_quads),
        *_numbered("CTRIA2", 611, FIN_TRIA, fin_trias),
    ]
    drilling = drilling_constraints(positions, elements)
    grids = {g: (tuple(r(c) for c in xyz), "6" if g in drilling else "") for g, xyz in sorted(positions.items())}
    return DeckData(
        title="MX FOREBODY CONFIGURATION A (RECONSTRUCTED), 53 GRIDS, 98 ELEMENTS",
        grids=grids,
        materials=materials,
        pquad1=pquad1,
        pshear=pshear,
        prod=prod,
        pquad2=pquad2,
        ptria2=ptria2,
        elements=elements,
        slippers=slipper_grids(d),
        forces=forces or [],
    )


def _numbered(card: str, first: int, pid: int, connectivity) -> list[Element]:
    return [Element(card, first + i, pid, tuple(g)) for i, g in enumerate(connectivity)]


def drilling_constraints(positions: dict[int, tuple[float, float, float]], elements: list[Element]) -> set[int]:
    """Grids whose R3 a NASTRAN-95 deck constrains (GRID PS 6): every plate there is horizontal.

    QUAD1 has no drilling stiffness, and shear panels and rods (J blank) carry no rotation at all,
    so at a grid where only roof or floor plates meet, rotation about z has no stiffness; where a
    vertical fin plate meets it, z is one of that plate's bending axes. (sledyne finds and
    constrains such DOFs by itself; the deck states them as a 1980 deck had to.)
    """
    plates = [e for e in elements if e.card in ("CQUAD1", "CQUAD2", "CTRIA2")]
    horizontal = {g: True for e in plates for g in e.grids}
    for e in plates:
        if len({positions[g][2] for g in e.grids}) > 1:
            for g in e.grids:
                horizontal[g] = False
    return {g for g, flat in horizontal.items() if flat}
