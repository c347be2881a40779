"""FE models read and analysed once per content, shared by every thread of a process.

A study rides one model case after case, chunk after chunk, in worker threads (``sledyne study``).
Its runs name the archive's copy of the model file (``<data dir>/models/<hash>.bdf``), not the file
the engineer gave, so the cache is keyed by the file's bytes: the copy and its original are one
entry, and a warm-up of the original while the study is submitted serves the workers. Threads that
miss the same entry at once wait for one read instead of each reading and solving the modes.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

CAPACITY = 16  # analyses kept (a study has one model, read once and reduced or solved once)


@dataclass
class _Entry:
    lock: threading.Lock = field(default_factory=threading.Lock)
    value: tuple | None = None  # (what was built,) once built


_entries: OrderedDict[tuple, _Entry] = OrderedDict()
_entries_lock = threading.Lock()


def analysed(path: str | Path, what: tuple, build: Callable[[str], T]) -> T:
    """``build(path)``, once per (content of the file at ``path``, ``what``): ``what`` names the
    analysis and its parameters, e.g. ("modes", grids, 6)."""
    path = str(path)
    key = (hashlib.sha256(Path(path).read_bytes()).hexdigest(), what)
    with _entries_lock:
        entry = _entries.setdefault(key, _Entry())
        _entries.move_to_end(key)
        while len(_entries) > CAPACITY:
            _entries.popitem(last=False)
    with entry.lock:
        if entry.value is None:
            entry.value = (build(path),)
    return entry.value[0]


def fe_model(path: str | Path):
    """The FE model of the file at ``path`` (``solver.fe.io.load_model``)."""
    from solver.fe import io

    return analysed(path, ("model",), io.load_model)


def model_and_modes(path: str | Path, grids: tuple, n_modes: int):
    """(the FE model, its modal model with ``n_modes`` modes and the slipper restraints at ``grids``)
    of the model file at ``path``; its ``source`` is ``path`` whichever copy filled the entry."""
    from solver.fe.modal_model import build_modal_model

    def build(p: str):
        model = fe_model(p)
        return model, build_modal_model(model, dict(grids), n_modes, source=p)[0]

    model, modal = analysed(path, ("modes", grids, n_modes), build)
    path = str(path)
    return model, (modal if modal.source == path else modal.model_copy(update={"source": path}))


def clear() -> None:
    """Forget every entry (tests that count reads)."""
    with _entries_lock:
        _entries.clear()
