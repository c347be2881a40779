"""``write_bdf``: a ``StructuralModel`` → a complete NASTRAN deck (SLEDNAS's role, docs/design.md §8).

The deck is executive control (``SOL 101`` statics or ``SOL 103`` modes), case control selecting
SPC, LOAD and METHOD, then ``BEGIN BULK`` … ``ENDDATA``. Every bulk card is written in large-field
format (UM §2.4.1.1: ``NAME*``, four 16-column fields per line, lines in pairs, each pointing to the
next by a unique label), and every real with as many digits as 16 columns hold, using NASTRAN's
implied exponent (``-1.23456789012+3``), so that reading the deck back gives every number to 12 or
13 significant digits (5e-12 relative at worst for magnitudes 1e-9 … 1e10, 5e-11 out to 1e±99).
Cards are chosen to keep each formulation: QDMEM, QDMEM1, QDMEM2 and TRMEM go back as NASTRAN-95
membrane cards with their own properties; everything else is MSC/COSMIC style.

``real_field`` is the project's one NASTRAN number formatter; ``small_field_card`` writes the
small-field cards of a hand-made deck with it (the bundled sled's, ``examples/mx_forebody``).
"""

from __future__ import annotations

import io
import math
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Literal, TextIO

import numpy as np

from solver.fe.bdf.cards.properties import BENDING_RATIO, TS_T
from solver.fe.bdf.fields import LARGE, SMALL, parse_real
from solver.fe.errors import ModelError
from solver.fe.model import ShellProperty, StructuralModel

Value = int | float | str | None

_SHELL_CARDS = {
    "quad4": ("CQUAD4", "PSHELL"),
    "quad1": ("CQUAD1", "PQUAD1"),
    "tria3": ("CTRIA3", "PSHELL"),
    "qdmem": ("CQDMEM", "PQDMEM"),
    "qdmem1": ("CQDMEM1", "PQDMEM1"),
    "qdmem2": ("CQDMEM2", "PQDMEM2"),
    "trmem": ("CTRMEM", "PTRMEM"),
}
_CORD = {"rectangular": "CORD2R", "cylindrical": "CORD2C", "spherical": "CORD2S"}


def write_bdf(
    model: StructuralModel,
    path_or_stream: str | os.PathLike | TextIO,
    *,
    loads: list | None = None,
    load_set_id: int | None = None,
    title: str | None = None,
    solution: Literal["static", "modes"] = "static",
    spc_set: int | None = None,
) -> None:
    """Write ``model`` as a deck; ``loads`` (FORCE/MOMENT entries) become their own load set.

    ``load_set_id`` defaults to one above every load set id in the model; the case control selects
    it, ``spc_set`` (default: the model's SPC selection) and, for modes, the model's METHOD (or its
    only eigenvalue method).
    """
    if solution not in ("static", "modes"):
        raise ModelError(f"solution must be 'static' or 'modes', not {solution!r}")
    load_id = _load_set_id(model, loads, load_set_id)
    text = "\n".join(
        [
            *_header(model, title, solution, spc_set, load_id),
            *_BulkWriter().deck(model, loads or [], load_id),
            "ENDDATA",
            "",
        ]
    )
    if isinstance(path_or_stream, str | os.PathLike):
        Path(path_or_stream).write_text(text)
    else:
        path_or_stream.write(text)


def bdf_text(model: StructuralModel, **options) -> str:
    """The deck ``write_bdf`` writes, as a string."""
    stream = io.StringIO()
    write_bdf(model, stream, **options)
    return stream.getvalue()


def _load_set_id(model: StructuralModel, loads, requested: int | None) -> int | None:
    if not loads:
        return requested
    used = {*model.load_sets, *model.load_combinations}
    if requested is None:
        return max(used, default=0) + 1
    if requested in used:
        raise ModelError(f"load set {requested} already exists in the model; choose another load_set_id")
    return requested


def _header(model: StructuralModel, title, solution, spc_set, load_id) -> list[str]:
    case = model.case
    method = case.method
    if solution == "modes" and method is None:
        if len(model.eigen_methods) != 1:
            raise ModelError("a modes deck needs an eigenvalue method: set model.case.method or define exactly one")
        method = next(iter(model.eigen_methods))
    selections = {
        "SPC": spc_set if spc_set is not None else case.spc,
        "LOAD": load_id if load_id is not None else case.load,
        "METHOD": method,
    }
    lines = [
        f"$ sledyne units = {model.units}",
        "$ written by sledyne (solver.fe.bdf.write_bdf)",
        "SOL 103" if solution == "modes" else "SOL 101",
        "CEND",
        f"TITLE = {title if title is not None else model.title}",
    ]
    lines += [f"{name} = {value}" for name, value in selections.items() if value is not None]
    return [*lines, "BEGIN BULK"]


# ---------------------------------------------------------------- numbers


def real_field(x: float, width: int = LARGE, *, compact: bool = False) -> str:
    """The closest reading of ``x`` that fits ``width`` columns, in NASTRAN's real syntax.

    By default Python's shortest repr when it fits (``3.0``, ``1.-5``), else the closest of the
    exponent and fixed forms, the shorter on a tie. ``compact``, the style of a hand-written
    small-field deck: no trailing zeros, no leading zero (``.33``, ``4.5+4``, ``0.``), and the
    closer of the most precise fixed and exponent forms that fit, the shorter (then fixed) on a tie.
    """
    if not math.isfinite(x):
        raise ModelError(f"cannot write the non-finite number {x!r} to a deck")
    if compact:
        x += 0.0  # -0.0 is written 0.
    else:
        exact = _nastran_real(repr(float(x)))
        if len(exact) <= width:
            return exact
    exponent = [_nastran_real(f"{x:.{d}e}") for d in range(width - 1, -1, -1)]
    fixed = [f"{x:.{d}f}" for d in range(width - 1, -1, -1)]
    if compact:
        candidates = [c for form in (fixed, exponent) for c in _most_precise(map(_compact, form), width)]
    else:  # as repr writes it: a digit after the point
        candidates = [c for c in exponent + fixed if len(c) <= width and _DIGIT_AFTER_POINT.search(c)]
    return min(candidates, key=lambda c: (abs(parse_real(c) - x), len(c)))


def _most_precise(texts: Iterable[str], width: int) -> list[str]:
    """The first of ``texts`` (most digits first) that fits ``width`` and has a point, if any does."""
    return [c for c in texts if len(c) <= width and "." in c][:1]


def real16(x: float) -> str:
    """A large field's real: ``real_field(x, 16)``."""
    return real_field(x, LARGE)


_DIGIT_AFTER_POINT = re.compile(r"\.\d")


def _nastran_real(text: str) -> str:
    """Python float text → NASTRAN real: a decimal point always, the exponent without E."""
    mantissa, _, exponent = text.lower().partition("e")
    if "." not in mantissa:
        mantissa += "."
    if not exponent:
        return mantissa
    sign = "-" if exponent.startswith("-") else "+"
    return f"{mantissa}{sign}{exponent.lstrip('+-').lstrip('0') or '0'}"


def _compact(text: str) -> str:
    """``0.1180`` → ``.118``, ``1.050+7`` → ``1.05+7``: no trailing zeros, no leading zero."""
    mantissa, exponent = _SPLIT_EXPONENT.fullmatch(text).groups()
    if "." in mantissa:
        mantissa = mantissa.rstrip("0")
    sign = "-" if mantissa.startswith("-") else ""
    body = mantissa.lstrip("-")
    if body.startswith("0.") and len(body) > 2:
        body = body[1:]
    return sign + body + exponent


_SPLIT_EXPONENT = re.compile(r"([+-]?[0-9.]*)((?:[+-][0-9]+)?)")


def _field(value: Value, width: int = LARGE, compact: bool = False) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return real_field(value, width, compact=compact)
    return str(value)


def small_field_card(name: str, values: Iterable[Value], label: str = "") -> list[str]:
    """A small-field card image (UM §2.4.1): the name, up to eight 8-column data fields a line.

    Reals are written compact in seven columns, so that a blank column keeps adjacent numbers apart
    for the eye (``.13388082.0027`` is a valid pair of fields, but hard to read). A longer card goes on
    over continuations ``+label1``, ``+label2``, … named in field 10 of the line before.
    """
    fields = [_field(v, SMALL - 1, compact=True) for v in values]
    for text in fields:
        if len(text) > SMALL:
            raise ModelError(f"{name}: {text!r} does not fit an 8-column field")
    rows = [fields[i : i + 8] for i in range(0, len(fields), 8)] or [[]]
    lines = []
    for i, row in enumerate(rows):
        head = name if i == 0 else f"+{label}{i}"
        line = f"{head:<8}" + "".join(f"{f:<8}" for f in row)
        if i + 1 < len(rows):
            line = f"{line:<72}+{label}{i + 1}"
        lines.append(line.rstrip())
    return lines


# ---------------------------------------------------------------- cards


class _BulkWriter:
    """Writes cards in large-field format, numbering the continuation labels across the deck."""

    def __init__(self) -> None:
        self.labels = 0

    def card(self, name: str, values: Iterable[Value]) -> Iterator[str]:
        fields = [_field(v) for v in values]
        rows = [fields[i : i + 8] for i in range(0, max(len(fields), 1), 8)]
        halves = [half for row in rows for half in (row[:4], row[4:8])]
        for i, half in enumerate(halves):
            head = f"{name}*" if i == 0 else f"*{self._key(self.labels)}"
            tail = ""
            if i + 1 < len(halves):
                self.labels += 1
                tail = f"*{self._key(self.labels)}"
            yield f"{head:<8}" + "".join(f"{f:<16}" for f in half).ljust(64) + tail

    @staticmethod
    def _key(n: int) -> str:
        return f"{n:X}"  # columns 74-80 of field 10 and 2-8 of the continuation: unique in the deck

    def deck(self, model: StructuralModel, loads: list, load_id: int | None) -> Iterator[str]:
        yield from self._geometry(model)
        yield from self._properties(model)
        yield from self._elements(model)
        yield from self._constraints(model)
        yield from self._loads(model, loads, load_id)
        yield from self._solution(model)

    def _geometry(self, model: StructuralModel) -> Iterator[str]:
        for c in model.coords:
            # B on the z axis, C on the x axis, as far from A as A is from basic's origin, so that
            # the axes the reader rebuilds from B - A and C - A keep the digits written.
            origin = np.asarray(c.origin)
            reach = max(1.0, float(np.linalg.norm(origin)))
            b, p = (origin + reach * np.asarray(axis) for axis in (c.axes[2], c.axes[0]))
            yield from self.card(_CORD[c.kind], [c.id, 0, *c.origin, *map(float, b), *map(float, p)])
        for g in model.grids:
            yield from self.card("GRID", [g.id, 0, *g.xyz, g.cd, int(g.ps) if g.ps else None])
        for m in model.materials:
            yield from self.card("MAT1", [m.id, m.E, m.G, m.nu, m.rho])

    def _properties(self, model: StructuralModel) -> Iterator[str]:
        for p in model.rod_properties:
            yield from self.card("PROD", [p.id, p.mid, p.A, p.J, None, p.nsm])
        for p in model.bar_properties:
            yield from self.card(
                "PBAR", [p.id, p.mid, p.A, p.I1, p.I2, p.J, p.nsm, None, *[None] * 8, p.k1, p.k2, p.I12]
            )
        for p in model.shear_properties:
            yield from self.card("PSHEAR", [p.id, p.mid, p.t, p.nsm])
        for p in model.spring_properties:
            yield from self.card("PELAS", [p.id, p.k])
        for name, p in _shell_property_cards(model)[0]:
            if name == "PSHELL":
                yield from self.card(name, [p.id, p.mid1, p.t, p.mid2, p.bending_ratio, p.mid3, p.ts_t, p.nsm])
            elif name == "PQUAD1":  # PID MID1 T1 MID2 I MID3 T3 NSM
                inertia = p.bending_ratio * p.t**3 / 12.0
                ts = p.ts_t * p.t if p.mid3 is not None else None
                yield from self.card(name, [p.id, p.mid1, p.t, p.mid2, inertia, p.mid3, ts, p.nsm])
            else:
                yield from self.card(name, [p.id, p.mid1, p.t, p.nsm])

    def _elements(self, model: StructuralModel) -> Iterator[str]:
        for r in model.rods:
            yield from self.card("CROD", [r.id, r.pid, *r.grids])
        for b in model.bars:
            # An integer in field 6 with 7-8 blank is G0 (MSC's rule, which the reader follows).
            orientation = [b.g0, None, None] if b.g0 is not None else list(b.v)
            yield from self.card(
                "CBAR", [b.id, b.pid, *b.grids, *orientation, None, None, None, *b.offset_a, *b.offset_b]
            )
        for s in model.shear_panels:
            yield from self.card("CSHEAR", [s.id, s.pid, *s.grids])
        pid_of = _shell_property_cards(model)[1]
        for s in model.shells:
            yield from self.card(_SHELL_CARDS[s.kind][0], [s.id, pid_of.get((s.kind, s.pid), s.pid), *s.grids])
        for s in model.springs:
            yield from self.card("CELAS2", [s.id, s.k, s.g1, s.c1, s.g2, s.c2])
        for m in model.masses:
            yield from self.card("CONM2", [m.id, m.grid, m.cid, m.mass, *m.offset, None, *m.inertia])

    def _constraints(self, model: StructuralModel) -> Iterator[str]:
        # An entry without components constrains nothing, and NASTRAN has no way to write it.
        for sid, entries in model.spc_sets.items():
            for pair in _chunks([e for e in entries if e.components], 2):
                yield from self.card("SPC", [sid, *[v for e in pair for v in (e.grid, int(e.components), e.value)]])
        for sid, members in model.spc_combinations.items():
            yield from self.card("SPCADD", [sid, *members])
        for four in _chunks([e for e in model.suport if e.components], 4):
            yield from self.card("SUPORT", [v for e in four for v in (e.grid, int(e.components))])

    def _loads(self, model: StructuralModel, extra: list, load_id: int | None) -> Iterator[str]:
        sets = dict(model.load_sets)
        if extra:
            sets[load_id] = extra
        for sid, entries in sets.items():
            for p in entries:
                yield from self.card(p.kind.upper(), [sid, p.grid, p.cid, p.magnitude, *p.direction])
        for sid, combo in model.load_combinations.items():
            yield from self.card("LOAD", [sid, combo.scale, *[v for s, member in combo.terms for v in (s, member)]])

    def _solution(self, model: StructuralModel) -> Iterator[str]:
        for sid, m in model.eigen_methods.items():
            norm = m.normalization.upper()
            yield from self.card("EIGRL", [sid, m.f_min_hz, m.f_max_hz, m.n_modes, None, None, None, norm])
        yield from self.card("PARAM", ["WTMASS", model.params.wtmass])
        if model.params.coupled_mass:
            yield from self.card("PARAM", ["COUPMASS", 1])


def _chunks(items: list, n: int) -> Iterator[list]:
    for i in range(0, len(items), n):
        yield items[i : i + n]


# ---------------------------------------------------------------- shell properties


def _shell_property_cards(model: StructuralModel) -> tuple[list[tuple[str, ShellProperty]], dict]:
    """The property cards the shells need, and the pid each (kind, pid) is written with.

    A property is written once per property card its elements need (PSHELL, PQDMEM, …, all with its
    id, which the reader accepts when they agree). A membrane card holds only MID, T and NSM, so a
    property with bending or shear data that a membrane element uses gets a copy under a fresh id.
    """
    needed: dict[int, list[str]] = {p.id: [] for p in model.shell_properties}
    for s in model.shells:
        name = _SHELL_CARDS[s.kind][1]
        if s.pid in needed and name not in needed[s.pid]:
            needed[s.pid].append(name)
    next_id = max([p.id for p in model.shell_properties], default=0) + 1
    cards, renumbered = [], {}
    for p in model.shell_properties:
        names = needed[p.id] or ["PSHELL"]
        for name in names:
            # PQUAD1 stores I rather than 12I/T³: beside a PSHELL of the same id it would not
            # read back identical, so it gets its own id then.
            if name == "PSHELL" or (name == "PQUAD1" and "PSHELL" not in names) or _membrane_exact(p):
                cards.append((name, p))
            else:
                copy = p.model_copy(update={"id": next_id})
                cards.append((name, copy))
                for kind, (_, prop_card) in _SHELL_CARDS.items():
                    if prop_card == name:
                        renumbered[(kind, p.id)] = next_id
                next_id += 1
    return cards, renumbered


def _membrane_exact(p: ShellProperty) -> bool:
    """Whether a NASTRAN-95 membrane property card (MID T NSM) reads back as exactly ``p``."""
    return (
        p.mid1 is not None and p.mid2 is None and p.mid3 is None and p.bending_ratio == BENDING_RATIO and p.ts_t == TS_T
    )
