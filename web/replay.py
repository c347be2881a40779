"""One realization of a study case ridden again, with its histories and inertial load cases.

A study archives peaks, not histories (thousands of rides × 48 000 steps would be most of the
archive for curves nobody reads). The viewer re-rides the one realization an engineer picks: the
case's ride spec from its run inputs, the study's entropy, the realization's spawn key — which
reproduces the archived ride bit for bit (the test suite checks the peak force against the
archive). The ride itself is ``archive.replay``'s, the one the API's histories come from; this
module keeps the viewer's last few replays and makes the inertial load cases of eq. (41) at each
slipper's peak on demand.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from archive.replay import replay as ride_again
from web.backend.base import RideInputs

HISTORY_EVERY = 10  # steps between samples: one per profile station (SLEDYNE's own print interval)


@dataclass
class Replay:
    inputs: RideInputs
    prepared: object  # solver.ride.spec.PreparedRide
    result: object  # solver.ride.results.RideResult, with .history
    _inertial: dict | None = field(default=None, repr=False)

    @property
    def system(self):
        return self.prepared.system

    @property
    def history(self):
        return self.result.history

    @cached_property
    def node_accelerations(self) -> np.ndarray:
        """(samples, N) vertical acceleration of every mass point: z̈ + (x_i − x_cg) θ̈ + Σ φ_ij q̈_j (eq. 4)."""
        return self.history.eta_ddot @ self.system.node_matrix.T

    @property
    def gravity(self) -> float:
        return self.system.units.gravity

    def inertial_cases(self) -> dict:
        """Slipper → ``solver.ride.inertial.InertialCase`` with the static response (computed once)."""
        if self._inertial is None:
            from solver.ride.inertial import inertial_cases

            p = self.prepared
            self._inertial = inertial_cases(self.result, p.system, p.modal, p.structural_model, p.slipper_grids)
        return self._inertial


_cache: dict[tuple, Replay] = {}
_lock = threading.Lock()


def replay(inputs: RideInputs) -> Replay:
    key = (inputs.study_id, inputs.case, inputs.realization, inputs.entropy, inputs.spawn_key)
    with _lock:
        hit = _cache.get(key)
    if hit is not None:
        return hit
    ridden = ride_again(
        inputs.document, inputs.entropy, inputs.spawn_key, history_every=HISTORY_EVERY, base_dir=inputs.base_dir
    )
    out = Replay(inputs, ridden.prepared, ridden.result)
    with _lock:
        if len(_cache) >= 8:
            _cache.pop(next(iter(_cache)))
        _cache[key] = out
    return out
