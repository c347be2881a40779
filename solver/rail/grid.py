"""The profile stations of a run: thesis eqs. (42)–(43), in the model's length unit.

SLEDYNE defines the profile length and its number of values from the run (§IV):

* (42) X_T = v·t_f + 100 ft — the distance the sled travels plus 100 ft "to assure an
  adequate length of track";
* (43) NC = ⌊1.2·X_T[ft] + 1⌋ — the number of profile values (1.2 per foot: "a 20 % increase
  in the length of the track to be covered"); the travel X_T is divided among the NC stations,
  so the station spacing is Δ = X_T / NC and station i lies at i·Δ (docs/design.md §6).

The rules are written in feet; the model's unit is whatever its system says. The 100 ft and the
1.2 per foot are therefore converted explicitly with ``units.length_per_foot``; nothing else is.
For v = 2000 ft/s and t_f = 2.001 s: X_T = 4102 ft, NC = 4923, Δ = 0.8332 ft ≈ 10 in.

Coverage. The ride reads the aft slippers at X̄(t) ∈ [0, v·t_f] and the forward ones at X̄ + ℓ,
so the last station (NC − 1)·Δ = X_T − Δ must reach v·t_f + ℓ, i.e. ℓ ≤ 100 ft − Δ. Where a
sled is longer than that, stations are appended at the same Δ until it is covered, and the grid
says so in its notes (the SLEDYNE count NC is kept on record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.units import UnitSystem, unit_system

EXTRA_LENGTH_FT = 100.0  # eq. (42)
STATIONS_PER_FT = 1.2  # eq. (43)


@dataclass(frozen=True)
class RunGrid:
    """Stations x_i = i·spacing, i = 0 … n_stations − 1 (model length units)."""

    n_stations: int
    spacing: float
    travel: float | None = None  # v·t_f, aft-slipper travel (None when stations were given)
    x_total: float | None = None  # X_T of eq. (42)
    nc: int | None = None  # NC of eq. (43), before any extension
    notes: tuple[str, ...] = ()

    @property
    def length(self) -> float:
        return (self.n_stations - 1) * self.spacing


def _units(units: str | UnitSystem) -> UnitSystem:
    return unit_system(units) if isinstance(units, str) else units


def thesis_grid(
    *,
    velocity: float | None = None,
    duration: float | None = None,
    units: str | UnitSystem,
    slipper_offset_forward: float = 0.0,
    travel: float | None = None,
) -> RunGrid:
    """Eqs. (42)–(43) for a run of ``velocity`` (length/s, constant) for ``duration`` s.

    ``travel`` (length) replaces v·t_f for a run whose velocity is not constant.
    ``slipper_offset_forward`` is ℓ, the forward slippers' lead over the aft ones (length).
    """
    u = _units(units)
    ft = u.length_per_foot
    if travel is None:
        if velocity is None or duration is None:
            raise ValueError("give velocity and duration (or travel) to size the profile")
        if not (math.isfinite(velocity) and velocity > 0):
            raise ValueError(f"velocity must be positive and finite, got {velocity!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be positive and finite, got {duration!r}")
        travel = velocity * duration
    if not (math.isfinite(travel) and travel > 0):
        raise ValueError(f"travel must be positive and finite, got {travel!r}")
    if not (math.isfinite(slipper_offset_forward) and slipper_offset_forward >= 0):
        raise ValueError(f"slipper_offset_forward must be >= 0, got {slipper_offset_forward!r}")
    x_total = travel + EXTRA_LENGTH_FT * ft  # (42)
    # (43) in feet; the tiny tolerance keeps an exact product such as 1.2·4102 + 1 = 4923.4 from
    # being pushed below an integer by binary rounding when X_T sits on one.
    nc = math.floor(STATIONS_PER_FT * (x_total / ft) + 1.0 + 1e-9)
    spacing = x_total / nc
    n = nc
    notes = [f"eqs. (42)-(43): X_T = v t_f + 100 ft = {x_total:.6g}, NC = {nc}, spacing = X_T/NC = {spacing:.6g}"]
    need = travel + slipper_offset_forward
    if (n - 1) * spacing < need * (1 - 1e-12):
        n = math.ceil(need / spacing - 1e-9) + 1
        notes.append(
            f"extended from NC = {nc} to {n} stations at the same spacing: the forward slippers "
            f"(l = {slipper_offset_forward:.6g}) reach {need:.6g}, beyond the last SLEDYNE station "
            f"{(nc - 1) * spacing:.6g} (l > 100 ft - spacing)"
        )
    return RunGrid(n, spacing, travel, x_total, nc, tuple(notes))


def station_grid(n_stations: int, *, units: str | UnitSystem, spacing: float | None = None) -> RunGrid:
    """``n_stations`` stations at ``spacing``; default 1/1.2 ft, eq. (43)'s density (10 in)."""
    u = _units(units)
    if n_stations < 2:
        raise ValueError(f"a profile needs at least 2 stations, got {n_stations}")
    if spacing is None:
        spacing = u.length_per_foot / STATIONS_PER_FT
        note = f"{n_stations} stations at eq. (43)'s density, spacing = 1/1.2 ft = {spacing:.6g}"
    else:
        if not (math.isfinite(spacing) and spacing > 0):
            raise ValueError(f"spacing must be positive and finite, got {spacing!r}")
        note = f"{n_stations} stations at spacing {spacing:.6g}"
    return RunGrid(n_stations, spacing, notes=(note,))
