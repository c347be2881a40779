"""Measured rail profiles: a CSV of ``station,right,left`` heights, resampled to the run's stations.

File format (model length units throughout, no conversion):

* first non-comment line: the header ``station,right,left`` (case and spaces ignored);
* then one row per survey station: its track position and the two rail heights;
* blank lines and lines starting with ``#`` are skipped (line numbers still count them).

Checks, each reported with the line (or inline row) and the problem: the header, three numeric
fields per row, finite values, strictly increasing stations, at least two rows, and coverage of
the run — the run's station 0 sits at ``start`` (default: the first survey station) and its last
station at ``start + (n − 1)·Δ`` must not pass the last survey station.

Resampling is straight-line interpolation of the survey at the run's stations (the same rule as
eq. 44 between profile stations). A survey much finer than Δ is point-sampled, not averaged:
features shorter than 2Δ alias; resample beforehand if that matters.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.files import read_bytes

HEADER = ("station", "right", "left")
RAILS = ("right", "left")


class ProfileDataError(ValueError):
    """A measured-profile file or table that cannot be used; the message names line and problem."""


@dataclass(frozen=True)
class Survey:
    station: np.ndarray
    right: np.ndarray
    left: np.ndarray
    source: str  # "file PATH (sha256 …)" or "inline rows"
    last_where: str  # "line 12" / "row 7": where the last station was given

    @property
    def heights(self) -> np.ndarray:
        return np.stack([self.right, self.left])


def _check_rows(rows: Iterable[tuple[str, Sequence[float]]], source: str) -> Survey:
    stations, right, left = [], [], []
    prev_where = None
    last_where = ""
    for where, vals in rows:
        if len(vals) != 3:
            raise ProfileDataError(f"{where}: expected 3 values (station,right,left), got {len(vals)}")
        s, r, lf = vals
        for name, v in zip(HEADER, vals, strict=True):
            if not math.isfinite(v):
                raise ProfileDataError(f"{where}: {name} is {v!r}; every value must be finite")
        if stations and not s > stations[-1]:
            raise ProfileDataError(
                f"{where}: station {s:g} is not greater than the previous station {stations[-1]:g} "
                f"({prev_where}); stations must increase strictly"
            )
        stations.append(s)
        right.append(r)
        left.append(lf)
        prev_where = last_where = where
    if len(stations) < 2:
        raise ProfileDataError(f"{source}: a measured profile needs at least 2 rows, got {len(stations)}")
    return Survey(np.array(stations), np.array(right), np.array(left), source, last_where)


def read_csv(path: str | Path) -> Survey:
    """Read and check a ``station,right,left`` CSV file."""
    path = Path(path)
    data = read_bytes(path, ProfileDataError, "measured profile")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ProfileDataError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    digest = hashlib.sha256(data).hexdigest()[:16]

    def rows():
        header_seen = False
        for n, line in enumerate(text.splitlines(), start=1):
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                continue
            fields = [f.strip() for f in stripped.split(",")]
            if not header_seen:
                if tuple(f.lower() for f in fields) != HEADER:
                    raise ProfileDataError(
                        f"{path}: line {n}: expected the header 'station,right,left', got {stripped!r}"
                    )
                header_seen = True
                continue
            values = []
            for name, f in zip(HEADER, fields, strict=False):
                try:
                    values.append(float(f))
                except ValueError:
                    raise ProfileDataError(f"{path}: line {n}: {name} {f!r} is not a number") from None
            if len(fields) != 3:
                raise ProfileDataError(f"{path}: line {n}: expected 3 fields (station,right,left), got {len(fields)}")
            yield f"{path}: line {n}", values
        if not header_seen:
            raise ProfileDataError(f"{path}: empty file; expected the header 'station,right,left'")

    return _check_rows(rows(), f"file {path} (sha256 {digest})")


def from_rows(rows: Sequence[Sequence[float]]) -> Survey:
    """Check inline ``[station, right, left]`` rows (row numbers count from 1)."""
    return _check_rows(((f"row {i}", [float(v) for v in r]) for i, r in enumerate(rows, start=1)), "inline rows")


def resample(survey: Survey, n_stations: int, spacing: float, start: float | None = None) -> np.ndarray:
    """Heights (2 rails, n_stations) at start + i·spacing, by straight-line interpolation."""
    x0 = float(survey.station[0]) if start is None else float(start)
    end = x0 + (n_stations - 1) * spacing
    tol = 1e-9 * max(abs(end), abs(x0), spacing)
    if x0 < survey.station[0] - tol:
        raise ProfileDataError(
            f"{survey.source}: the run starts at station {x0:g}, before the first survey station {survey.station[0]:g}"
        )
    if end > survey.station[-1] + tol:
        raise ProfileDataError(
            f"{survey.last_where}: the survey ends at station {survey.station[-1]:g} but the run needs "
            f"stations up to {end:g} ({n_stations} stations at {spacing:g} from {x0:g}); the file is too short"
        )
    x = np.minimum(x0 + np.arange(n_stations) * spacing, survey.station[-1])
    return np.stack([np.interp(x, survey.station, survey.right), np.interp(x, survey.station, survey.left)])
