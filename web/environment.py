"""A study case's payload environment for the viewer: its realizations ridden again, processed.

The backend gives what it takes to ride each realization again (``RideInputs``); consecutive
realizations of one chunk (same ride document and entropy, consecutive spawn keys) are prepared
together (``archive.replay.prepare_realizations``: the bits the chunk had) and ridden at every
step by ``solver.ride.environments``, a few at a time; the chunks' environments are combined.
The last few are kept, keyed by everything that made them.
"""

from __future__ import annotations

import json
import threading

from archive.replay import prepare_realizations
from solver.ride.environments import combined, ride_environments

MAX_RIDES = 64  # realizations the viewer re-rides for one case's levels (the API's limit is its own)

_cache: dict[str, object] = {}
_lock = threading.Lock()


def case_environment(backend, study_id: int, case, channels, settings, rides: int):
    """(RideEnvironments, the spec's notes) of the case's first ``rides`` realizations."""
    inputs = [backend.ride_inputs(study_id, case.index, r) for r in range(rides)]
    key = json.dumps([[i.document, i.entropy, i.spawn_key, str(i.base_dir)] for i in inputs]
                     + [[c.name for c in channels], repr(settings)], sort_keys=True, default=str)  # fmt: skip
    with _lock:
        hit = _cache.get(key)
    if hit is not None:
        return hit
    parts, notes = [], []
    for first, group in _chunks(inputs):
        head = group[0]
        prepared = prepare_realizations(head.document, head.entropy, head.spawn_key, len(group), head.base_dir)
        parts.append(ride_environments(prepared, channels, settings, number_from=first))
        notes = list(prepared.notes)
    out = (combined(parts), notes)
    with _lock:
        if len(_cache) >= 4:
            _cache.pop(next(iter(_cache)))
        _cache[key] = out
    return out


def _chunks(inputs):
    """[(first realization, [RideInputs …])] of runs of one document and entropy with consecutive spawns."""
    groups: list[tuple[int, list]] = []
    for r, i in enumerate(inputs):
        if groups:
            _, group = groups[-1]
            last = group[-1]
            same = last.document == i.document and last.entropy == i.entropy and str(last.base_dir) == str(i.base_dir)
            if same and i.spawn_key == last.spawn_key + 1:
                group.append(i)
                continue
        groups.append((r, [i]))
    return groups
