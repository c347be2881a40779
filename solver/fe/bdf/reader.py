"""``read_bdf``: a NASTRAN deck (NASTRAN-95 or MSC style) → ``StructuralModel``.

A deck is executive control, case control, then ``BEGIN BULK`` … ``ENDDATA``. Of the executive and
case control sledyne reads only what selects the model's data: ``SPC =``, ``LOAD =``, ``METHOD =``
(global, overridden per item by the first SUBCASE that sets it) and ``TITLE =``. A text without
``BEGIN BULK`` is bulk data only. Units are not part of NASTRAN; a comment line
``$ sledyne units = in-lbf-s`` declares them (docs/design.md §3), and without it in-lbf-s is assumed.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from solver.fe.bdf.cards import build_model
from solver.fe.bdf.fields import Card, assemble, split_lines
from solver.fe.errors import BdfError
from solver.fe.model import CaseControl, StructuralModel
from solver.files import read_bytes
from solver.units import UNIT_SYSTEMS

Source = str | os.PathLike | list | tuple
Numbered = list[tuple[int, str]]

_BEGIN_BULK = re.compile(r"\s*BEGIN\s+BULK\b", re.IGNORECASE)
_ENDDATA = re.compile(r"\s{0,2}(END\s?DATA|ENDATA)\b", re.IGNORECASE)  # UM ENDDATA remark 2
_CEND = re.compile(r"\s*CEND\b", re.IGNORECASE)
# Everything after OUTPUT(PLOT) or OUTPUT(XY…) is the plotter's language, not case control.
_PLOT_PACKAGE = re.compile(r"\s*OUTPUT\s*\(\s*(PLOT|XY)", re.IGNORECASE)
_UNITS = re.compile(r"\s*\$\s*sledyne\s+units\s*=\s*(\S+)", re.IGNORECASE)
_TITLE = re.compile(r"\s*TITLE\s*=(.*)", re.IGNORECASE)
_SUBCASE = re.compile(r"\s*SUBCASE\b", re.IGNORECASE)
# NASTRAN-95 case control accepts commands shortened to four letters (METH).
_SELECTION = re.compile(r"\s*(SPC|LOAD|METH(?:O|OD)?)\s*(?:\([A-Z]*\))?\s*=\s*(.*)", re.IGNORECASE)


def read_bdf(source: Source, *, skip_unsupported: bool = False) -> StructuralModel:
    """Read a deck: a path, a list of paths (bulk data merged in order), or the deck's text.

    With several files, the case control (and title) is that of the last file that has any, as for
    the delta wing's modes: ``[d01011a.inp, d01011c.inp]``.
    """
    decks = [_split(text, name) for text, name in _texts(source)]
    several = len(decks) > 1
    cards: list[Card] = []
    for deck in decks:
        cards += assemble(split_lines(deck.bulk), deck.name if several else None)
    control = next((d for d in reversed(decks) if d.has_control), None)
    title, case = _case_control(control.control) if control else ("", CaseControl())
    units = _units(decks)
    return build_model(
        cards,
        skip_unsupported=skip_unsupported,
        title=title,
        units=units or "in-lbf-s",
        units_declared=units is not None,
        case=case,
    )


# ---------------------------------------------------------------- sources and sections


@dataclass
class _Deck:
    name: str | None
    control: Numbered = field(default_factory=list)  # executive and case control
    bulk: Numbered = field(default_factory=list)
    has_control: bool = False
    comments: Numbered = field(default_factory=list)


def _texts(source: Source) -> list[tuple[str, str | None]]:
    items = list(source) if isinstance(source, list | tuple) else [source]
    if not items:
        raise BdfError("no deck given")
    return [_text(item) for item in items]


def _text(item) -> tuple[str, str | None]:
    if isinstance(item, str) and ("\n" in item or "\r" in item):
        return item, None
    if not isinstance(item, str | os.PathLike):
        raise BdfError(f"a deck is a path or the deck's text, not {type(item).__name__}")
    path = Path(item)
    data = read_bytes(path, BdfError)
    try:
        return data.decode("utf-8"), path.name
    except UnicodeDecodeError:
        return data.decode("latin-1"), path.name  # 1980s decks are ASCII; never fail on a stray byte


def _split(text: str, name: str | None) -> _Deck:
    deck = _Deck(name)
    lines = list(enumerate(text.splitlines(), start=1))  # splitlines: LF, CRLF and lone CR
    begin = next((i for i, (_, line) in enumerate(lines) if _BEGIN_BULK.match(line)), None)
    if begin is not None:
        deck.control, lines, deck.has_control = lines[:begin], lines[begin + 1 :], True
    for number, line in lines:
        if _ENDDATA.match(line):
            break
        deck.bulk.append((number, line))
    deck.comments = [(n, line) for n, line in deck.control + deck.bulk if line.lstrip().startswith("$")]
    return deck


# ---------------------------------------------------------------- case control


def _case_control(lines: Numbered) -> tuple[str, CaseControl]:
    if any(_CEND.match(line) for _, line in lines):
        lines = lines[next(i for i, (_, line) in enumerate(lines) if _CEND.match(line)) + 1 :]
    title: str | None = None
    scope: dict[str, int] = {}
    overall: dict[str, int] = {}
    from_subcase: dict[str, int] = {}
    in_subcase = False
    for number, line in lines:
        if _PLOT_PACKAGE.match(line):
            break
        m = _TITLE.match(line)
        if m:
            title = m.group(1).strip() if title is None or not in_subcase else title
            continue
        line = line.split("$", 1)[0]
        if _SUBCASE.match(line):
            if in_subcase:
                _merge_first(from_subcase, scope)
            in_subcase, scope = True, {}
            continue
        m = _SELECTION.match(line)
        if m:
            (scope if in_subcase else overall)[_item(m.group(1))] = _set_id(m.group(1), m.group(2), number)
    if in_subcase:
        _merge_first(from_subcase, scope)
    chosen = {**overall, **from_subcase}
    return title or "", CaseControl(**chosen)


def _item(word: str) -> str:
    word = word.upper()
    return "method" if word.startswith("METH") else word.lower()


def _merge_first(into: dict[str, int], scope: dict[str, int]) -> None:
    for key, value in scope.items():
        into.setdefault(key, value)  # the first subcase that sets an item wins


def _set_id(word: str, text: str, number: int) -> int:
    value = text.strip()
    if not re.fullmatch(r"\d+", value):
        raise BdfError(f"case control {word.upper()} = {value}: expected a set id (a positive integer)", line=number)
    return int(value)


def _units(decks: list[_Deck]) -> str | None:
    found: tuple[str, int, str | None] | None = None
    for deck in decks:
        for number, line in deck.comments:
            m = _UNITS.match(line)
            if not m:
                continue
            units = _unit_name(m.group(1), number)
            if found and found[0] != units:
                raise BdfError(f"units {units} contradict units {found[0]} declared at line {found[1]}", line=number)
            found = (units, number, deck.name)
    return found[0] if found else None


def _unit_name(text: str, number: int) -> str:
    by_lower = {name.lower(): name for name in UNIT_SYSTEMS}
    if text.lower() not in by_lower:
        raise BdfError(f"unknown unit system {text!r}; known: {', '.join(UNIT_SYSTEMS)}", line=number)
    return by_lower[text.lower()]
