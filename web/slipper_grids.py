"""Slipper grids as an engineer types them: ``F1=61 F2=63 A1=11 A2=13``."""

from __future__ import annotations

from web.form_text import format_pairs


def parse_slippers(text: str) -> dict[str, int] | None:
    """'F1=61 F2=63, A1=11' → {'F1': 61, …}; blank → None."""
    pairs = [p for p in text.replace(",", " ").split() if p]
    if not pairs:
        return None
    out = {}
    for p in pairs:
        name, sep, grid = p.partition("=")
        if not sep or not name or not grid.strip().isdigit():
            raise ValueError(f"slipper grids: {p!r} is not name=grid (e.g. F1=61)")
        out[name.strip()] = int(grid)
    return out


def format_slippers(grids: dict[str, int] | None) -> str:
    """The thesis's order first (F1 F2 A1 A2), then any others by name."""
    return format_pairs(grids) if grids else ""
