"""Bulk-data card images: physical lines → fields → logical cards.

The rules are NASTRAN-95's (User's Manual §2.4.1, ``um/BULK.TXT`` in nasa/NASTRAN-95), which MSC
decks also follow:

- small field: the name in columns 1-8, data fields 2-9 of 8 columns each, field 10 (columns
  73-80) pointing to a continuation;
- large field: ``NAME*``, four data fields of 16 columns, continued by a line starting with ``*``;
  a small-field continuation (``+``) may follow a pair of large-field lines;
- free field: items separated by commas (or blanks); ``=`` in a field copies that field of the
  preceding card, ``==`` copies all its trailing fields;
- continuation: a line whose field 1 starts with ``+`` or ``*`` or is blank. NASTRAN-95 pairs it
  with the card whose field 10 holds the same characters in columns 74-80 as the continuation holds
  in columns 2-8 ("column 73 is not referenced"), which lets an unsorted deck be read; a continuation
  whose label matches no field 10 belongs to the line before it.

Field values are kept as normalized text (upper case, blanks removed: NASTRAN-95 read ``10.4  +6``
as ``10.4+6``) and typed on access, so that an error can name the card, the field and the line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field

from solver.fe.errors import BdfError

SMALL = 8  # columns of a small field, and data fields per logical row
LARGE = 16  # columns of a large field
_REQUIRED = object()

_INTEGER = re.compile(r"[+-]?\d+")
# NASTRAN reals: 7.0 .7E1 0.7+1 70.-1 1.0D0; an exponent without E or D must carry its sign.
_REAL = re.compile(r"([+-]?(?:\d+\.\d*|\.\d+|\d+))(?:[ED]([+-]?\d+)|([+-]\d+))?")
_GENERATION = re.compile(r"^(=\(|\*\(|%\(|/$)|\)")


def parse_integer(text: str) -> int | None:
    """The integer a field holds, or None if it holds something else."""
    return int(text) if _INTEGER.fullmatch(text) else None


def parse_real(text: str) -> float | None:
    """The real a field holds (implied exponents, D exponents, integers accepted), or None."""
    m = _REAL.fullmatch(text)
    if m is None:
        return None
    exponent = m.group(2) or m.group(3)
    value = float(m.group(1) + (f"e{exponent}" if exponent else ""))
    return value if math.isfinite(value) else None  # 1.0+999 is no number a model can use


def typed(text: str) -> int | float | str | None:
    """A field as NASTRAN types it: blank (None), integer, real, or BCD text."""
    if not text:
        return None
    value = parse_integer(text)
    if value is not None:
        return value
    real = parse_real(text)
    return real if real is not None else text


# ---------------------------------------------------------------- logical cards


@dataclass
class Card:
    """One logical bulk-data card: its name and data fields 2, 3, … over all continuations.

    Positions are 1-based over the data fields: 1-8 are fields 2-9 of the first line, 9-16 fields
    2-9 of the first continuation, and so on (a large-field pair makes one row of eight).
    """

    name: str
    fields: list[str]
    lines: list[int]
    origin: str | None = None  # the file, when several files are read together
    subject: str = ""  # "CQUAD4 12" once the handler knows the id; used in messages

    @property
    def line(self) -> int:
        return self.lines[0]

    def where(self, position: int | None = None) -> str:
        line = self.lines[position - 1] if position and position <= len(self.lines) else self.line
        return f"line {line}" + (f" of {self.origin}" if self.origin else "")

    def identify(self, ident):
        """Note the id being read, so that messages say "CQUAD4 12"; returns it."""
        self.subject = f"{self.name} {ident}"
        return ident

    def source(self, ident: int | str) -> str:
        return f"{self.name} {ident} at {self.where()}"

    def error(self, message: str, position: int | None = None) -> BdfError:
        line = self.lines[position - 1] if position and position <= len(self.lines) else self.line
        subject = self.subject or self.name
        suffix = f" (in {self.origin})" if self.origin else ""
        return BdfError(f"{subject}: {message}{suffix}", card=self.name, line=line)

    # ---- typed access

    def __len__(self) -> int:
        return len(self.fields)

    def raw(self, position: int) -> str:
        return self.fields[position - 1] if 1 <= position <= len(self.fields) else ""

    def blank(self, position: int) -> bool:
        return not self.raw(position)

    def value(self, position: int) -> int | float | str | None:
        return typed(self.raw(position))

    def integer(self, position: int, what: str, default=_REQUIRED) -> int | None:
        return self._parsed(position, what, default, parse_integer, "an integer")

    def real(self, position: int, what: str, default=_REQUIRED) -> float | None:
        return self._parsed(position, what, default, parse_real, "a real number")

    def _parsed(self, position: int, what: str, default, parse, expected: str):
        """The field parsed, ``default`` when blank; an error naming the field when it is not ``expected``."""
        text = self.raw(position)
        if not text:
            return self._missing(position, what, default)
        value = parse(text)
        if value is None:
            raise self.error(f"{what}: expected {expected}, got {text!r}", position)
        return value

    def text(self, position: int, what: str, default=_REQUIRED) -> str | None:
        text = self.raw(position)
        if not text:
            return self._missing(position, what, default)
        if parse_real(text) is not None:
            raise self.error(f"{what}: expected a name, got the number {text!r}", position)
        return text

    def components(self, position: int, what: str, default=_REQUIRED) -> str | None:
        """A DOF component list ("123" from the integer 123, digits 1-6, each once), sorted."""
        value = self.integer(position, what, default)
        if value is None:
            return None
        digits = str(value)
        if value < 0 or any(d not in "123456" for d in digits) or len(set(digits)) != len(digits):
            raise self.error(f"{what}: {digits!r} is not a set of distinct components 1-6", position)
        return "".join(sorted(digits))

    def _missing(self, position: int, what: str, default):
        if default is _REQUIRED:
            raise self.error(f"{what}: required field (field {field_number(position)}) is blank", position)
        return default


def field_number(position: int) -> int:
    """NASTRAN's field number (2-9) of a data position, on whichever line it falls."""
    return (position - 1) % SMALL + 2


# ---------------------------------------------------------------- physical lines


@dataclass
class _Line:
    number: int
    name: str | None  # the card name on a parent line, None on a continuation
    key: str  # the label this continuation answers (field 1 without its first character)
    next_key: str  # the label in field 10 (without column 73)
    data: list[str]
    large: bool
    image: list[str] = field(default_factory=list)  # field 1 … field 10, for free-field "="


def _fixed_line(text: str, number: int) -> _Line:
    text = text.ljust(80)
    head = text[:8]
    large = head.strip().endswith("*") or head.startswith("*")
    width = LARGE if large else SMALL
    data = [_squeeze(text[8 + i * width : 8 + (i + 1) * width]) for i in range(64 // width)]
    is_continuation = head[0] in "+*" or not head.strip()
    name = None if is_continuation else head.strip().rstrip("*").strip().upper()
    key = head[1:].strip().upper() if is_continuation else ""
    next_key = text[73:80].strip().upper()
    image = [head.strip().upper(), *data, text[72:80].strip().upper()]
    return _Line(number, name, key, next_key, data, large, image)


def _squeeze(text: str) -> str:
    # NASTRAN-95 ignored blanks inside a fixed field: d01011a's MAT1 has "10.4  +6".
    return "".join(text.split()).upper()


def _free_line(text: str, number: int, previous: list[str]) -> _Line:
    items = _resolve_duplication(_free_items(text), previous, number)
    head = items[0] if items else ""
    large = head.endswith("*") or head.startswith("*")
    width = 4 if large else SMALL
    if len(items) > width + 2:
        raise BdfError(
            f"free-field line has {len(items)} fields; at most {width + 2} (name, {width} data fields, continuation)",
            line=number,
        )
    data = (items[1 : width + 1] + [""] * width)[:width]
    tail = items[width + 1] if len(items) > width + 1 else ""
    is_continuation = not head or head[0] in "+*"
    name = None if is_continuation else head.rstrip("*").upper()
    key = head[1:] if is_continuation else ""
    image = [head, *data, tail] if not large else items
    return _Line(number, name, key, tail[1:], data, large, image)


def _free_items(text: str) -> list[str]:
    items: list[str] = []
    for chunk in text.split(","):
        # UM 2.4.1.2 rule 3: items are separated by a comma, blanks, or both; ",," is a blank field.
        words = chunk.split()
        if words:
            items.extend(w.upper() for w in words)
        else:
            items.append("")
    return items


def _resolve_duplication(items: list[str], previous: list[str], number: int) -> list[str]:
    """Free-field "=" (this field of the preceding card) and "==" (all its trailing fields)."""
    out: list[str] = []
    for i, item in enumerate(items):
        if item == "==":
            out.extend(previous[len(out) :])
            break
        if item == "=":
            out.append(previous[i] if i < len(previous) else "")
        elif _GENERATION.search(item):
            raise BdfError(
                f"free-field generation command {item!r} is not supported; write the cards out in full", line=number
            )
        else:
            out.append(item)
    return out


def _is_free(text: str) -> bool:
    # UM 2.4.1.2 rule 2: a comma, or an equal sign in the first ten columns, means free field.
    return "," in text or "=" in text[:10]


def split_lines(numbered: Iterable[tuple[int, str]]) -> list[_Line]:
    """Physical bulk-data lines (comments and blank lines dropped) in deck order."""
    out: list[_Line] = []
    previous: list[str] = []
    for number, raw in numbered:
        text = raw.expandtabs(SMALL).split("$", 1)[0].rstrip()
        if not text.strip():
            continue
        line = _free_line(text, number, previous) if _is_free(text) else _fixed_line(text, number)
        previous = line.image
        out.append(line)
    return out


# ---------------------------------------------------------------- continuations


def assemble(lines: list[_Line], origin: str | None = None) -> list[Card]:
    """Join physical lines into logical cards (label matching first, then adjacency)."""
    successor = _link_continuations(lines, origin)
    claimed = set(successor.values())
    cards = []
    for i, line in enumerate(lines):
        if line.name is not None:
            cards.append(_card_from_chain(lines, i, successor, origin))
        elif i not in claimed:
            raise BdfError(f"continuation {_label(line)} has no parent card{_in(origin)}", line=line.number)
    return cards


def _link_continuations(lines: list[_Line], origin: str | None) -> dict[int, int]:
    owners: dict[str, list[int]] = {}
    for i, line in enumerate(lines):
        if line.next_key:
            owners.setdefault(line.next_key, []).append(i)
    successor: dict[int, int] = {}
    for i, line in enumerate(lines):
        if line.name is not None:
            continue
        parent = _labelled_parent(i, lines, owners, successor) if line.key else None
        if parent is None:
            parent = i - 1  # adjacency: a continuation whose label matches no field 10
            if parent < 0 or parent in successor:
                raise BdfError(f"continuation {_label(line)} has no parent card{_in(origin)}", line=line.number)
        successor[parent] = i
    return successor


def _labelled_parent(i: int, lines: list[_Line], owners: dict[str, list[int]], successor: dict[int, int]):
    """The card whose field 10 names this continuation: the nearest one before it, else after."""
    key = lines[i].key
    if i > 0 and lines[i - 1].next_key == key and i - 1 not in successor:
        return i - 1  # the usual case, checked first so that repeated labels stay linear
    free = [j for j in owners.get(key, []) if j != i and j not in successor]
    before = [j for j in free if j < i]
    if before:
        return before[-1]
    return free[0] if free else None


def _card_from_chain(lines: list[_Line], start: int, successor: dict[int, int], origin: str | None) -> Card:
    fields: list[str] = []
    numbers: list[int] = []
    i: int | None = start
    seen = set()
    while i is not None:
        if i in seen:
            raise BdfError(f"continuations of {lines[start].name} form a loop{_in(origin)}", line=lines[i].number)
        seen.add(i)
        line = lines[i]
        if not line.large and len(fields) % SMALL:
            pad = SMALL - len(fields) % SMALL  # a small line after an odd large line starts a new row
            fields += [""] * pad
            numbers += [line.number] * pad
        fields += line.data
        numbers += [line.number] * len(line.data)
        i = successor.get(i)
    while fields and not fields[-1]:
        fields.pop()
    numbers = numbers[: max(len(fields), 1)]
    return Card(lines[start].name or "", fields, numbers, origin)


def _label(line: _Line) -> str:
    return repr("+" + line.key) if line.key else "(blank field 1)"


def _in(origin: str | None) -> str:
    return f" (in {origin})" if origin else ""
