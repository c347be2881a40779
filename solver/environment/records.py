"""A measured accelerometer record: one channel of a CSV, uniformly sampled, its unit stated.

File format: the first line that is neither blank nor a ``#`` comment is the header (names
separated by commas, spaces around them ignored); one column is the time in seconds (by default
the first), the others are channels; every further row holds one number per column. The caller
names the channel by its header and states its unit: "g" or the acceleration unit of one of the
model's unit systems (``solver/units.py``: in/s^2, ft/s^2, m/s^2, mm/s^2). Values convert to g by
standard gravity in that system's length unit, g = 9.80665 m/s² / (metres per length unit), and
only when the caller asks (``in_g``); nothing is converted on reading.

Sampling must be uniform: every step t_{i+1} − t_i must lie within ``tolerance`` of the median
step (a fraction of it; the median, so that one bad step does not move the reference); a step
outside is refused naming the time column and the file's line. The sample rate is then 1/Δt with
the mean step Δt = (t_last − t_0)/(n − 1), which rounding in the file's times disturbs least. With
``resample=True`` the channel is instead interpolated linearly onto the uniform grid t_0 + iΔt
(n points), and a note says so.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from solver.files import read_bytes
from solver.units import UNIT_SYSTEMS

G_UNIT = "g"
STEP_TOLERANCE = 0.01  # of Δt: a CSV printed to 6 significant digits stays well inside


class RecordError(ValueError):
    """A record that cannot be read as asked (the message names the file, column and line)."""


def acceleration_units() -> dict[str, float]:
    """Each accepted unit and its standard gravity in that unit (g itself: 1)."""
    units = {G_UNIT: 1.0}
    units.update({s.acceleration: s.gravity for s in UNIT_SYSTEMS.values()})
    return units


@dataclass(frozen=True)
class AccelerationRecord:
    """One channel: values at t_0 + iΔt, in ``unit``."""

    source: str
    column: str
    start: float  # t_0, s
    sample_rate: float  # 1/Δt, Hz
    values: np.ndarray
    unit: str
    notes: tuple[str, ...] = field(default=())

    @property
    def duration(self) -> float:
        return (self.values.size - 1) / self.sample_rate

    def in_g(self) -> AccelerationRecord:
        """The same record in g: values / g_unit (g_unit = standard gravity in the record's unit)."""
        return replace(self, values=to_g(self.values, self.unit), unit=G_UNIT)


def to_g(values, unit: str) -> np.ndarray:
    """``values`` in ``unit`` ("g" or a model acceleration unit) expressed in g."""
    units = acceleration_units()
    if unit not in units:
        raise RecordError(f"unknown acceleration unit {unit!r}; known: {', '.join(units)}")
    return np.asarray(values, dtype=float) / units[unit]


def read_record(
    path,
    column: str,
    unit: str,
    time_column: str | None = None,
    *,
    resample: bool = False,
    tolerance: float = STEP_TOLERANCE,
) -> AccelerationRecord:
    """Channel ``column`` of the CSV at ``path``, with its time column checked for uniform sampling."""
    if unit not in acceleration_units():
        raise RecordError(f"unknown acceleration unit {unit!r}; known: {', '.join(acceleration_units())}")
    path = Path(path)
    t_name, lines, t, v = _columns(path, column, time_column)
    dt = (t[-1] - t[0]) / (t.size - 1)
    notes = []
    bad = _first_bad_step(t, tolerance)
    if bad is not None:
        problem = _step_message(path, t_name, lines, t, bad, tolerance)
        if not resample or np.any(np.diff(t) <= 0):  # interpolation needs increasing times
            raise RecordError(problem)
        v = np.interp(t[0] + dt * np.arange(t.size), t, v)
        notes.append(f"{column}: resampled (linear interpolation) onto a uniform Δt = {dt:.6g} s: {problem}")
    return AccelerationRecord(str(path), column, float(t[0]), 1.0 / dt, v, unit, tuple(notes))


def _columns(path: Path, column: str, time_column: str | None):
    """The time column's name, the data rows' line numbers, the times and the channel's values."""
    text = read_bytes(path, RecordError, "accelerometer record").decode("utf-8", errors="replace")
    header, rows = _table(text, path)
    t_name = time_column if time_column is not None else header[0]
    t_col, v_col = (_column_index(header, name, path) for name in (t_name, column))
    if t_col == v_col:
        raise RecordError(f"{path}: column {column!r} is the time column")
    if len(rows) < 2:
        raise RecordError(f"{path}: need at least 2 rows of data, found {len(rows)}")
    lines = [line for line, _ in rows]
    return t_name, lines, _numbers(rows, t_col, t_name, path), _numbers(rows, v_col, column, path)


def _table(text: str, path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header's names and the data rows, each with its 1-based line number in the file."""
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            rows.append((number, [cell.strip() for cell in next(csv.reader(io.StringIO(line)))]))
    if not rows:
        raise RecordError(f"{path}: no header row (the file is empty or all comments)")
    (_, header), data = rows[0], rows[1:]
    for number, cells in data:
        if len(cells) != len(header):
            raise RecordError(f"{path} line {number}: {len(cells)} fields, the header has {len(header)}")
    return header, data


def _column_index(header: list[str], name: str, path: Path) -> int:
    if name not in header:
        raise RecordError(f"{path}: no column {name!r}; the columns are {', '.join(repr(h) for h in header)}")
    return header.index(name)


def _numbers(rows: list[tuple[int, list[str]]], col: int, name: str, path: Path) -> np.ndarray:
    out = np.empty(len(rows))
    for i, (number, cells) in enumerate(rows):
        try:
            out[i] = float(cells[col])
        except ValueError:
            out[i] = math.nan
        if not math.isfinite(out[i]):
            raise RecordError(f"{path} line {number}, column {name!r}: {cells[col]!r} is not a finite number")
    return out


def _first_bad_step(t: np.ndarray, tolerance: float) -> int | None:
    """Index i of the first step t_{i+1} − t_i off the median step by more than ``tolerance`` of it."""
    steps = np.diff(t)
    typical = float(np.median(steps))
    if not typical > 0:
        return int(np.argmax(steps <= 0))
    off = np.flatnonzero(np.abs(steps - typical) > tolerance * typical)
    return int(off[0]) if off.size else None


def _step_message(path, t_name, lines, t, i, tolerance) -> str:
    step = t[i + 1] - t[i]
    return (
        f"{path} line {lines[i + 1]}, column {t_name!r}: non-uniform sampling, the step from t = {t[i]:.9g} s "
        f"to {t[i + 1]:.9g} s is {step:.6g} s, the median step is {np.median(np.diff(t)):.6g} s (allowed ±{100 * tolerance:g} %); "
        "resample the record, or ask for resampling"
    )
