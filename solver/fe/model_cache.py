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
from dataclasses import dataclass, field
from pathlib import Path

CAPACITY = 8  # models kept (a study has one; a scan of models a few)


@dataclass
class _Entry:
    lock: threading.Lock = field(default_factory=threading.Lock)
    value: tuple | None = None  # (FeModel, ModalModel) once built


_entries: OrderedDict[tuple, _Entry] = OrderedDict()
_entries_lock = threading.Lock()


def model_and_modes(path: str | Path, grids: tuple, n_modes: int):
    """(the FE model, its modal model with ``n_modes`` modes and the slipper restraints at ``grids``)
    of the model file at ``path``; its ``source`` is ``path`` whichever copy filled the entry."""
    from solver.fe.io import load_model
    from solver.fe.modal_model import build_modal_model

    path = str(path)
    key = (hashlib.sha256(Path(path).read_bytes()).hexdigest(), grids, n_modes)
    with _entries_lock:
        entry = _entries.setdefault(key, _Entry())
        _entries.move_to_end(key)
        while len(_entries) > CAPACITY:
            _entries.popitem(last=False)
    with entry.lock:
        if entry.value is None:
            model = load_model(path)
            modal, _ = build_modal_model(model, dict(grids), n_modes, source=path)
            entry.value = (model, modal)
    model, modal = entry.value
    return model, (modal if modal.source == path else modal.model_copy(update={"source": path}))


def clear() -> None:
    """Forget every entry (tests that count reads)."""
    with _entries_lock:
        _entries.clear()
