"""Inline NASTRAN decks for the reader tests (not tests themselves): fixed-format lines, decks, a square."""

from __future__ import annotations


def row(*fields, large: bool = False) -> str:
    """A fixed-format line: field 1 then data fields (8 or 16 columns), field 10 last if given."""
    width = 16 if large else 8
    name, *data = ("" if f is None else str(f) for f in fields)
    per_line = 4 if large else 8
    tail = data[per_line] if len(data) > per_line else ""
    return f"{name:<8}" + "".join(f"{d:<{width}}" for d in data[:per_line]).ljust(64) + tail


def deck(*lines: str) -> str:
    return "\n".join(lines) + "\n"


# Four grids of a unit square and a material, the base of many decks below.
SQUARE = [
    row("GRID", 1, None, 0.0, 0.0, 0.0),
    row("GRID", 2, None, 1.0, 0.0, 0.0),
    row("GRID", 3, None, 1.0, 1.0, 0.0),
    row("GRID", 4, None, 0.0, 1.0, 0.0),
    row("MAT1", 7, "1.0+7", None, 0.3, 0.1),
]
