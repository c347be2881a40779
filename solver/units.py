"""Consistent unit systems, declared by a model, as in NASTRAN (docs/design.md §3).

Every input and output is in the model's system; nothing here converts stored data.
The only things a unit system knows are what a consistent set implies: the name of
each unit, standard gravity in its length unit (for the weight W = m g of eq. 40's
quasi-steady forces), and the length of a foot (the thesis's profile rules, eqs. 42-43,
are written in feet).
"""

from dataclasses import dataclass
from typing import Literal

STANDARD_GRAVITY_M_S2 = 9.80665

UnitSystemName = Literal["in-lbf-s", "ft-lbf-s", "m-N-s", "mm-N-s"]


@dataclass(frozen=True)
class UnitSystem:
    name: str
    length: str
    force: str
    time: str
    mass: str
    metres_per_length: float

    @property
    def gravity(self) -> float:
        """Standard gravity g in length/s²."""
        return STANDARD_GRAVITY_M_S2 / self.metres_per_length

    @property
    def length_per_foot(self) -> float:
        return 0.3048 / self.metres_per_length

    @property
    def acceleration(self) -> str:
        return f"{self.length}/{self.time}^2"


UNIT_SYSTEMS: dict[str, UnitSystem] = {
    "in-lbf-s": UnitSystem("in-lbf-s", "in", "lbf", "s", "lbf*s^2/in", 0.0254),
    "ft-lbf-s": UnitSystem("ft-lbf-s", "ft", "lbf", "s", "slug", 0.3048),
    "m-N-s": UnitSystem("m-N-s", "m", "N", "s", "kg", 1.0),
    "mm-N-s": UnitSystem("mm-N-s", "mm", "N", "s", "t", 0.001),
}


def unit_system(name: str) -> UnitSystem:
    try:
        return UNIT_SYSTEMS[name]
    except KeyError:
        known = ", ".join(UNIT_SYSTEMS)
        raise ValueError(f"unknown unit system {name!r}; known: {known}") from None
