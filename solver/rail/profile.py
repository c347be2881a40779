"""The one interface every rail-profile kind produces and the ride consumes.

A profile is rail heights at equally spaced stations x_i = i·Δ (i = 0 … n-1) along the track,
one row per *track*: per rail ("right", "left") for the SLEDYNE, PSD and measured kinds and
for Monte Carlo with ``correlation: rail``; per slipper ("F1", "F2", "A1", "A2") for Monte
Carlo with the thesis's ``correlation: slipper``; one track "rail" for a monorail, which every
slipper rides. Between stations the height is the straight line of eq. (44) and the slope Y' is
that segment's slope.

Lateral (alignment) tracks follow the vertical ones, named "<rail>.alignment" ("right.alignment",
"left.alignment", or "rail.alignment" on a monorail): the rail's sideways offset at each
station, positive along the same lateral axis for every rail. A profile without them has rails
that are straight sideways.

Heights are always stored as a 3-D array (realizations, tracks, stations) so a single ride
and a Monte Carlo batch go through the same code; a single profile has one realization.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

RAIL_OF_SLIPPER = {"F1": "right", "A1": "right", "F2": "left", "A2": "left"}
DUAL_RAILS = ("right", "left")
MONORAIL = "rail"
ALIGNMENT_SUFFIX = ".alignment"


def alignment_track(rail: str) -> str:
    """The name of rail ``rail``'s alignment track: "right" -> "right.alignment"."""
    return rail + ALIGNMENT_SUFFIX


@dataclass(frozen=True)
class SeedRecord:
    """A reproducible seed: ``np.random.SeedSequence(entropy, spawn_key=spawn_key)``."""

    entropy: int
    spawn_key: tuple[int, ...] = ()

    def sequence(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.entropy, spawn_key=self.spawn_key)

    def generator(self) -> np.random.Generator:
        return np.random.default_rng(self.sequence())

    def as_dict(self) -> dict:
        return {"entropy": self.entropy, "spawn_key": list(self.spawn_key)}


class HeightsBuffer:
    """Storage lent to one profile after another: a worker riding chunk after chunk builds each
    chunk's heights in the same memory instead of a fresh (realizations, tracks, stations) array
    (40 MB for 256 thesis rides on four tracks), whose pages the operating system must find and zero again
    for every chunk; measured, that was most of a chunk's rail time (docs/design.md §8).

    The lender's promise: a profile built in it is done with before the next one is built."""

    def __init__(self) -> None:
        self._flat = np.empty(0)

    def take(self, shape: tuple[int, ...]) -> np.ndarray:
        """An uninitialized float array of ``shape`` in this buffer (which grows when it must)."""
        n = math.prod(shape)
        if self._flat.size < n:
            self._flat = np.empty(n)
        return self._flat[:n].reshape(shape)


def heights_array(shape: tuple[int, ...], buffer: HeightsBuffer | None) -> np.ndarray:
    """Where a profile's heights are built: in ``buffer`` if one is lent, else a new array."""
    return buffer.take(shape) if buffer is not None else np.empty(shape)


@dataclass(frozen=True)
class RailProfile:
    kind: str
    spacing: float  # Δ, model length units
    heights: np.ndarray  # (realizations, tracks, stations), model length units
    tracks: tuple[str, ...]
    seeds: tuple[SeedRecord, ...] = ()  # one per realization for random kinds
    notes: tuple[str, ...] = field(default=())  # e.g. "built from the RECONSTRUCTED Holloman set"

    def __post_init__(self):
        h = np.asarray(self.heights, dtype=float)
        if h.ndim != 3 or h.shape[1] != len(self.tracks):
            raise ValueError(f"heights must be (realizations, {len(self.tracks)} tracks, stations), got {h.shape}")
        if not self.spacing > 0:
            raise ValueError("station spacing must be positive")
        object.__setattr__(self, "heights", h)

    @property
    def n_stations(self) -> int:
        return self.heights.shape[2]

    @property
    def n_realizations(self) -> int:
        return self.heights.shape[0]

    @property
    def length(self) -> float:
        """Track length covered: the last station's position."""
        return (self.n_stations - 1) * self.spacing

    @property
    def monorail(self) -> bool:
        """One rail (track "rail") that every slipper rides."""
        return MONORAIL in self.tracks

    @property
    def rails(self) -> tuple[str, ...]:
        """The rails: ("rail",) for a monorail, else ("right", "left")."""
        return (MONORAIL,) if self.monorail else DUAL_RAILS

    @property
    def vertical_tracks(self) -> tuple[str, ...]:
        """The tracks that are not alignment tracks, in order."""
        return tuple(t for t in self.tracks if not t.endswith(ALIGNMENT_SUFFIX))

    @property
    def has_alignment(self) -> bool:
        return any(t.endswith(ALIGNMENT_SUFFIX) for t in self.tracks)

    def rail_of(self, slipper: str) -> str:
        """The rail slipper ``slipper`` rides: "rail" on a monorail, else by F1, A1 right and F2, A2 left."""
        return MONORAIL if self.monorail else RAIL_OF_SLIPPER[slipper]

    def track_of(self, slipper: str) -> int:
        """Row of the vertical track slipper ``slipper`` (F1, F2, A1, A2) rides on.

        Its own track (Monte Carlo per slipper), else its rail's; on a monorail every slipper
        (whatever its name) rides "rail". An unknown slipper of a dual-rail profile is a KeyError.
        """
        name = slipper if slipper in self.tracks else self.rail_of(slipper)
        return self.tracks.index(name)

    def alignment_of(self, rail: str) -> int | None:
        """Row of rail ``rail``'s alignment track ("right", "left" or "rail"), None without one."""
        name = alignment_track(rail)
        return self.tracks.index(name) if name in self.tracks else None

    def height(self, x, track: int = 0, realization: int = 0):
        """Eq. (44): straight-line interpolation between the stations around x."""
        y = self.heights[realization, track]
        i, frac = self._segment(x)
        return y[i] + (y[i + 1] - y[i]) * frac

    def heights_at(self, x: float, track: int = 0) -> np.ndarray:
        """Eq. (44) at one track position for every realization, (R,): the same operations as
        ``height``, so each entry has the same bits as ``height(x, track, r)``."""
        y = self.heights[:, track]
        i, frac = self._segment(x)
        return y[:, i] + (y[:, i + 1] - y[:, i]) * frac

    def slope(self, x, track: int = 0, realization: int = 0):
        """Y'(x): the slope of the segment containing x (eq. 44's straight line)."""
        y = self.heights[realization, track]
        i, _ = self._segment(x)
        return (y[i + 1] - y[i]) / self.spacing

    def _segment(self, x):
        s = np.asarray(x, dtype=float) / self.spacing
        if np.any(s < 0) or np.any(s > self.n_stations - 1):
            raise ValueError(f"track position outside the profile [0, {self.length:g}]")
        i = np.minimum(np.floor(s).astype(int), self.n_stations - 2)
        return i, s - i
