"""numba's on-disk cache, kept in step with the sources.

``@njit(cache=True)`` keys a compiled function by its own file's modification time and size
only. The code it calls from other files is compiled into it: ``kernel.py``'s helpers, inlined
into ``integrators/sledyne.py``'s loop, are part of that loop's cached machine code. After an
edit (or a ``git pull``) that touches ``kernel.py`` but not ``sledyne.py``, the integrator would
go on running the old kernel without a word. So, at import, a fingerprint of every source file
of the compiled packages is compared with the one stored beside their caches, and on a mismatch
those caches are deleted (numba compiles afresh, 20–40 s a kernel variant). A read-only installation
leaves numba to cache in its user-wide directory, which this does not manage.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent
COMPILED_PACKAGES = ("rail", "ride", "ride/integrators", "ride/spatial")  # the folders with @njit(cache=True) code
MARKER = "numba-sources.sha256"


def sources_fingerprint(root: Path = ROOT, packages=COMPILED_PACKAGES) -> str:
    digest = hashlib.sha256()
    for package in packages:
        for path in sorted((root / package).glob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def drop_stale_caches_once() -> None:
    """``drop_stale_caches`` of this installation, once per process (every compiled package's
    ``__init__`` asks; the first does the work)."""
    drop_stale_caches()


def drop_stale_caches(root: Path = ROOT, packages=COMPILED_PACKAGES) -> list[Path]:
    """Delete the numba cache files of ``packages`` unless they were made from today's sources;
    returns what was deleted."""
    fingerprint = sources_fingerprint(root, packages)
    dropped = []
    for package in packages:
        cache = root / package / "__pycache__"
        marker = cache / MARKER
        try:
            if marker.read_text() == fingerprint:
                continue
        except OSError:
            pass
        try:
            for stale in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
                stale.unlink(missing_ok=True)
                dropped.append(stale)
            cache.mkdir(exist_ok=True)
            marker.write_text(fingerprint)
        except OSError:
            pass  # not ours to write: numba uses its user-wide cache directory instead
    return dropped
