"""Ride histories as CSV: one row per step or per min–max bucket (``decimate``), a header naming each
column and its unit."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from solver.ride.decimate import envelope
from solver.ride.equations import RideSystem
from solver.ride.results import RideHistory, dof_names

STATE_UNIT = "-1 on top/0 free/1 under"


def columns(system: RideSystem) -> list[str]:
    """Header: ``name [unit]`` for t, X̄, η, η̇, η̈ and per slipper spring, damper, total, state, rail."""
    u = system.units
    L, T, F = u.length, u.time, u.force
    names = dof_names(system)
    unit = [L, "rad"] + [L] * system.n_modes
    cols = [f"t [{T}]", f"X [{L}]"]
    cols += [f"{n} [{un}]" for n, un in zip(names, unit, strict=True)]
    cols += [f"{n}_dot [{un}/{T}]" for n, un in zip(names, unit, strict=True)]
    cols += [f"{n}_ddot [{un}/{T}^2]" for n, un in zip(names, unit, strict=True)]
    for s in system.slippers:
        cols += [
            f"{s.name}_spring [{F}]",
            f"{s.name}_damper [{F}]",
            f"{s.name}_force [{F}]",
            f"{s.name}_state [{STATE_UNIT}]",
            f"{s.name}_rail [{L}]",
        ]
    return cols


def table(system: RideSystem, history: RideHistory) -> np.ndarray:
    per_slipper = np.stack(
        [history.spring, history.damper, history.total, history.state.astype(float), history.rail], axis=2
    )
    return np.column_stack(
        [history.t, history.X, history.eta, history.eta_dot, history.eta_ddot, per_slipper.reshape(len(history), -1)]
    )


def write_history_csv(path: str | Path, system: RideSystem, history: RideHistory, every: int = 1) -> int:
    """Write the history, min–max decimated to buckets of ``every`` steps; returns the number of rows."""
    return write_table_csv(path, columns(system), envelope(table(system, history), every))


def write_table_csv(path: str | Path, header: list[str], data: np.ndarray) -> int:
    """One row per sample, every number as its shortest exact repr; returns the number of rows."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in data:
            w.writerow([repr(float(x)) for x in row])
    return len(data)
