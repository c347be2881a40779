"""The sled's design: every number the model is built from, and the ids its cards use.

The thesis (Tischler 1980, §V) gives the structure in words only, so the dimensions, stations and
masses here are assumptions, documented in ``examples/mx_forebody_a.md``. Every real goes into
the deck through ``fieldable``: rounded to what an 8-column field holds before anything is built
from it, so that the deck read back is the model, digit for digit.
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.fe.bdf.fields import parse_real
from solver.fe.bdf.writer import real_field as nastran_real

UNITS = "in-lbf-s"
GRAVITY = 386.088  # in/s², standard gravity (9.80665 m/s² / 0.0254 m/in)

# Set ids selected by the case control.
SPC_SET = 1
LOAD_SET = 20
METHOD_SET = 10

# Material ids.
ALUMINIUM = 1  # face sheets, shear panels, fin plates: carries mass (RHO)
CORE = 2  # honeycomb core in transverse shear (PQUAD1 MID3); its mass is the panels' NSM
ALUMINIUM_NO_MASS = 3  # the bulkhead rods: their faces' mass is already in the shear panels

# Property ids, one per card type (NASTRAN-95 kept a table per property card).
FLOOR, ROOF, WALL, BULKHEAD, POST, SLIPPER_BEAM, FIN_QUAD, FIN_TRIA = 1, 2, 3, 4, 5, 6, 7, 8

# Positions of the six box grids at a station, in grid-id order (id = 10·station + position).
FLOOR_RIGHT, FLOOR_CENTRE, FLOOR_LEFT, ROOF_RIGHT, ROOF_CENTRE, ROOF_LEFT = 1, 2, 3, 4, 5, 6
# The fin's grids: the corners of its ring (where the side plates meet the bow) and the bow's apex.
RING_FLOOR_RIGHT, RING_FLOOR_LEFT, RING_ROOF_RIGHT, RING_ROOF_LEFT, BOW_APEX = 91, 92, 93, 94, 95


# ---------------------------------------------------------------- the design (every assumption)


@dataclass(frozen=True)
class Sandwich:
    """A honeycomb sandwich panel: two equal aluminium faces on a core.

    The thesis gives the *total* face thickness (".144 in face sheet thickness with a 1.856 in
    core"; faces plus core make 2.0 in); two equal faces is the natural reading of a bonded panel.
    """

    faces: float  # total face thickness, both faces (PQUAD1 T1)
    core: float  # core depth c

    @property
    def face(self) -> float:
        return self.faces / 2.0

    @property
    def centroid_distance(self) -> float:
        """h, the distance between the faces' mid-planes."""
        return self.core + self.face

    @property
    def bending_inertia(self) -> float:
        """PQUAD1 I: the faces' inertia per unit width about the mid-plane (Allen's sandwich)."""
        h, t = self.centroid_distance, self.face
        return 2.0 * t * (h / 2.0) ** 2 + 2.0 * t**3 / 12.0

    @property
    def shear_thickness(self) -> float:
        """PQUAD1 T3 with the core as MID3: G_c·h²/c is the sandwich's transverse shear stiffness."""
        return self.centroid_distance**2 / self.core


@dataclass(frozen=True)
class SledDesign:
    """Every number the model is built from. Lengths in inches, x forward from the aft end."""

    # Box: eight stations (aft → front), the floor mid-plane at z = 0 and the roof mid-plane at
    # z = height, side walls at y = ±half_width, the centre wall at y = 0.
    # Five bays of 20.4 in between the slippers, two of 16 in ahead of the forward ones.
    stations: tuple[float, ...] = (0.0, 20.4, 40.8, 61.2, 81.6, 102.0, 118.0, 134.0)
    half_width: float = 28.0
    height: float = 19.5
    # Station numbers (1 = aft end) of the four transverse bulkheads and of the slippers: the
    # bulkheads close the box's ends and take the forward slipper loads; one more at mid-span.
    bulkheads: tuple[int, ...] = (1, 4, 6, 8)
    aft_slipper_station: int = 1
    forward_slipper_station: int = 6
    # Fin (nose): side plates run from the front station to a ring ring_length ahead, narrowing
    # to ±ring_half_width; the bow closes the ring to an apex bow_length further, at mid-height.
    ring_length: float = 13.0
    ring_half_width: float = 24.0
    bow_length: float = 19.0
    fin_thickness: float = 0.19  # thesis: "the front fin ... .19 in thick"
    slipper_beam_area: float = 3.0  # in², each of the two bottom longerons
    # Sandwich panels (thesis §V).
    floor_panel: Sandwich = Sandwich(faces=0.144, core=1.856)
    other_panel: Sandwich = Sandwich(faces=0.126, core=1.874)
    # Aluminium (MIL-HDBK-5 2024-T3 sheet: E = 10.5e6 psi, ν = 0.33, 0.100 lb/in³).
    E: float = 10.5e6
    nu: float = 0.33
    aluminium_weight_density: float = 0.100  # lbf/in³
    # Core: 5052 aluminium honeycomb, 1/8 in cell, 4.5 lb/ft³ (Hexcel HexWeb data: G_L ≈ 70 ksi,
    # G_W ≈ 31 ksi); one isotropic G near their geometric mean.
    core_shear_modulus: float = 45.0e3
    core_weight_density: float = 4.5 / 1728.0  # lbf/in³
    # Payload and equipment (lbf), spread evenly over the floor and the roof as NSM.
    floor_payload_weight: float = 290.0
    roof_payload_weight: float = 160.0

    @property
    def n_stations(self) -> int:
        return len(self.stations)

    @property
    def aluminium_density(self) -> float:
        """RHO in lbf·s²/in⁴: weight density / g (no PARAM WTMASS in the deck)."""
        return self.aluminium_weight_density / GRAVITY

    @property
    def deck_area(self) -> float:
        """Plan area of the floor (and of the roof)."""
        return (self.stations[-1] - self.stations[0]) * 2.0 * self.half_width

    def payload_mass(self, weight: float) -> float:
        """Payload weight spread over a deck, as mass per unit area (NSM)."""
        return weight / GRAVITY / self.deck_area

    def core_mass(self, panel: Sandwich) -> float:
        """The core's mass per unit area (PQUAD1 structural mass uses the faces only)."""
        return self.core_weight_density / GRAVITY * panel.core


N_MODES = 6  # the EIGR's roots
EIGR_F2 = 400.0  # Hz, the EIGR's upper bound


# ---------------------------------------------------------------- 8-column fields


REAL_WIDTH = 7  # of an 8-column field: one blank column keeps adjacent numbers apart for the reader


def real_field(value: float) -> str:
    """The deck's text for a real: the most precise of at most 7 characters, written compact.

    Seven, not eight: a full field runs into the next one (``.13388082.0027``), which NASTRAN reads
    but an engineer does not; six significant digits are plenty for a model built from assumptions.
    """
    return nastran_real(value, REAL_WIDTH, compact=True)


def fieldable(value: float) -> float:
    """``value`` as the deck will hold it."""
    return parse_real(real_field(value))
