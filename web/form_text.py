"""Numbers and ``name=value`` pairs as an engineer types them into the New-study form.

Each parser names the field it reads in its ValueError, which the form shows as it is.
"""

from __future__ import annotations

THESIS_ORDER = ("F1", "F2", "A1", "A2")


def number_list(text: str, what: str) -> list[float]:
    """'480000, 960000 1.92e6' → [480000.0, 960000.0, 1920000.0]."""
    items = [t for t in text.replace(";", ",").replace(",", " ").split() if t]
    if not items:
        raise ValueError(f"{what}: give at least one value")
    try:
        return [float(t) for t in items]
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a list of numbers") from None


def optional_number(text: str, what: str) -> float | None:
    """'60' → 60.0; blank → None (the field's default applies)."""
    if not text.strip():
        return None
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number (or leave it blank)") from None


def name_pairs(text: str, what: str, example: str) -> dict[str, str] | None:
    """'F1=right F2=left, A1=right' → {'F1': 'right', …}; blank → None."""
    pairs = [p for p in text.replace(",", " ").split() if p]
    if not pairs:
        return None
    out = {}
    for p in pairs:
        name, sep, value = p.partition("=")
        if not sep or not name or not value:
            raise ValueError(f"{what}: {p!r} is not name=value (e.g. {example})")
        out[name] = value
    return out


def format_pairs(pairs: dict) -> str:
    """The thesis's slipper order first (F1 F2 A1 A2), then any others by name."""
    names = sorted(pairs, key=lambda n: (THESIS_ORDER.index(n) if n in THESIS_ORDER else len(THESIS_ORDER), n))
    return " ".join(f"{n}={pairs[n]}" for n in names)
