"""Time charts of a ride drawn from its full-rate history: min–max decimated, peaks on the line.

The replay records every integration step (tens of thousands of rows); a chart gets about
``CHART_ROWS`` rows, the whole rows at which one of its columns has a bucket's minimum or maximum
(``solver.ride.decimate.extreme_rows``): a chart's line passes through every extreme of the ride,
each at its own time, and a marked peak sits on that line.
"""

from __future__ import annotations

import numpy as np

from solver.ride.decimate import extreme_rows
from web import charts

CHART_ROWS = 4000  # a time chart's rows at most


def history_words(rows: int) -> str:
    drawn = "" if rows <= CHART_ROWS else "; charts keep each bucket's extremes, at their own times"
    return f"history at every step ({rows} rows{drawn})"


def thinned(data, series, max_rows: int = CHART_ROWS, x_range=None):
    """A chart's full-rate columns (``data[0]`` the time) cut to at most about ``max_rows`` rows:
    whole rows where some drawn column has its bucket minimum or maximum (``decimate.extreme_rows``),
    each value at its own time; inside ``x_range`` (the window a chart opens on) every step. A
    chart's line passes through every extreme of the ride and a marked peak sits on it, at its time."""
    full = np.column_stack([np.asarray(d, dtype=float) for d in data])
    rows = _kept_rows(full, max_rows, x_range)
    if len(rows) == len(full):
        return data, series
    out = []
    for s in series:
        points = s.get("points") or {}
        marks = points.get("filter") if isinstance(points, dict) else None
        if marks:
            moved = tuple(_nearest(rows, int(k)) for k in marks)
            s = charts.uplot.Series(**(dict(s) | {"points": dict(points) | {"filter": moved}}))
        out.append(s)
    return [full[rows, j] for j in range(full.shape[1])], out


def _kept_rows(full: np.ndarray, max_rows: int, x_range) -> np.ndarray:
    if len(full) <= max_rows:
        return np.arange(len(full))
    values = full[:, 1:]  # the time is monotonic: its extremes are the buckets' ends
    per_bucket = 2 * max(values.shape[1], 1)
    every = max(1, -(-len(full) * per_bucket // max_rows))
    rows = extreme_rows(values, every) if every > 1 else np.arange(len(full))
    if x_range is not None:
        t = full[:, 0]
        a, b = np.searchsorted(t, x_range[0]), np.searchsorted(t, x_range[1], side="right")
        rows = np.union1d(rows, np.arange(a, b))
    return rows


def _nearest(rows: np.ndarray, k: int) -> int:
    """The position among ``rows`` of full-rate row ``k`` (kept when it is an extreme), else of the nearest row."""
    i = int(np.clip(np.searchsorted(rows, k), 0, len(rows) - 1))
    if rows[i] != k and i > 0 and abs(rows[i - 1] - k) < abs(rows[i] - k):
        i -= 1
    return i


def with_comparison(data: list, series: list, t: np.ndarray, other_t: np.ndarray, columns, names, label: str) -> None:
    """Append another ride's columns (one per name) to a chart's ``data`` and ``series``, dashed in
    each name's colour: on this ride's steps (the same steps when the two rides share h, else
    interpolated, and labelled so)."""
    same = len(other_t) == len(t) and np.array_equal(other_t, t)
    for name, column in zip(names, columns, strict=True):
        data.append(np.asarray(column) if same else np.interp(t, other_t, column))
        words = label if same else f"{label}, interpolated"
        series.append(charts.line(f"{name} ({words})", charts.color(name), width=1.0, dash=(5, 3)))
