"""Reading an input file the user named: one place where an unreadable file becomes the caller's error.

The deck reader and the measured-profile reader both report a missing or unreadable file in their
own error type (``BdfError``, ``ProfileDataError``), naming the file and the system's reason.
"""

from __future__ import annotations

from pathlib import Path


def read_bytes(path: Path, error: type[Exception], what: str = "") -> bytes:
    """The bytes of ``path``, or ``error("cannot read <what> <path>: <reason>")``."""
    try:
        return path.read_bytes()
    except OSError as exc:
        name = f"{what} {path}" if what else str(path)
        raise error(f"cannot read {name}: {exc.strerror or exc}") from None
