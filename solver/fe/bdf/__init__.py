"""NASTRAN bulk-data decks: our own reader and writer (docs/design.md §4)."""

from solver.fe.bdf.reader import read_bdf
from solver.fe.bdf.writer import bdf_text, write_bdf

__all__ = ["bdf_text", "read_bdf", "write_bdf"]
