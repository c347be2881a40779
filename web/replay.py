"""One realization of a study case ridden again, with its histories and inertial load cases.

A study archives peaks, not histories (thousands of rides × 48 000 steps would be most of the
archive for curves nobody reads). The viewer re-rides the one realization an engineer picks: the
case's ride spec from its run inputs, the study's entropy, the realization's spawn key — which
reproduces the archived ride bit for bit (the test suite checks the peak force against the
archive). The ride itself is ``archive.replay``'s, the one the API's histories come from; this
module keeps the viewer's last few replays and makes the inertial load cases of eq. (41) at each
slipper's peak on demand.

A ride is planar (``formulation: thesis``: ``RideResult``, η = (z, θ, q)) or 3-D (``complete``:
``SpatialRide``, η = the Craig–Bampton coordinates); ``Replay.spatial`` says which, and the
panels branch on it. A 3-D load case has six components per grid; its element strain energies,
which the deformation panel colours by, come from the same static solve of its loads.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from archive.replay import replay as ride_again
from web.backend.base import RideInputs

HISTORY_EVERY = 1  # every step: the charts decimate what they draw (min–max, every extreme kept)


@dataclass(frozen=True)
class SpatialLoadCase:
    """A 3-D ride's inertial load case as the deformation panel draws it (the attributes of the
    planar ``InertialCase`` it uses), from ``solver.ride.spatial.inertial.SpatialInertialCase``."""

    slipper: str
    time: float
    accelerations: np.ndarray  # η̈ (n,) at the slipper's resultant peak
    loads: np.ndarray  # (n_grids, 6) basic forces and moments −M T η̈
    displacements: np.ndarray  # (n_grids, 6) basic, the sled supported at its slippers
    strain_energy: float  # the solver's
    element_energy: dict  # family -> (element ids, energies), of the same static solve


@dataclass
class Replay:
    inputs: RideInputs
    prepared: object  # solver.ride.spec.PreparedRide, or spatial.prepare.PreparedSpatialRide
    result: object  # solver.ride.results.RideResult, or spatial.results.SpatialRide; with .history
    _inertial: dict | None = field(default=None, repr=False)

    @property
    def system(self):
        return self.prepared.system

    @property
    def history(self):
        return self.result.history

    @cached_property
    def spatial(self) -> bool:
        """The 3-D ride (``formulation: complete``)?"""
        from solver.ride.formulation import is_spatial

        return is_spatial(self.prepared)

    @property
    def units(self):
        """The model's ``solver.units.UnitSystem`` (the 3-D system keeps only its name)."""
        from solver.units import unit_system

        u = self.system.units
        return unit_system(u) if isinstance(u, str) else u

    @cached_property
    def node_accelerations(self) -> np.ndarray:
        """(samples, N) vertical acceleration of every mass point: z̈ + (x_i − x_cg) θ̈ + Σ φ_ij q̈_j (eq. 4);
        of a 3-D ride, the vertical component of every grid's (``grid_accelerations``)."""
        if self.spatial:
            return self.grid_accelerations[:, :, 2]
        return self.history.eta_ddot @ self.system.node_matrix.T

    @cached_property
    def grid_accelerations(self) -> np.ndarray:
        """(samples, n_grids, 3) basic translational acceleration of every grid, T η̈ (3-D ride only)."""
        from solver.ride.spatial.inertial import grid_accelerations

        return grid_accelerations(self.system, self.history.eta_ddot)

    @property
    def gravity(self) -> float:
        return self.units.gravity

    def inertial_cases(self) -> dict:
        """Slipper → ``solver.ride.inertial.InertialCase`` with the static response (computed once);
        for a 3-D ride, ``SpatialLoadCase``."""
        if self._inertial is None:
            p = self.prepared
            if self.spatial:
                self._inertial = spatial_cases(p, self.result)
            else:
                from solver.ride.inertial import inertial_cases

                self._inertial = inertial_cases(self.result, p.system, p.modal, p.structural_model, p.slipper_grids)
        return self._inertial


def spatial_cases(prepared, result) -> dict[str, SpatialLoadCase]:
    """The 3-D ride's load cases (``solver.ride.spatial.inertial``), each with its element energies."""
    from solver.fe.modal_model import slipper_constraints
    from solver.fe.static import solve_static
    from solver.ride.spatial.inertial import inertial_cases
    from web.modal_view import assembled

    model, grids = prepared.structural_model, prepared.slipper_grids
    out = {}
    for name, c in inertial_cases(prepared.system, model, grids, result.ensemble).items():
        # SpatialInertialCase keeps the displacements and the total, not the elements' shares.
        element_energy = getattr(c, "element_energy", None)
        if element_energy is None:
            element_energy = solve_static(
                model, c.loads, constrained=slipper_constraints(grids), system=assembled(model)
            ).element_energy
        out[name] = SpatialLoadCase(
            name, c.time, c.accelerations, c.loads, c.displacements, c.strain_energy, element_energy
        )
    return out


_cache: dict[tuple, Replay] = {}
_lock = threading.Lock()


def replay(inputs: RideInputs) -> Replay:
    # The ride itself is in the key: study ids repeat across archives (and test archives).
    ride = json.dumps(inputs.document, sort_keys=True, default=str)
    key = (
        inputs.study_id,
        inputs.case,
        inputs.realization,
        inputs.entropy,
        inputs.spawn_key,
        ride,
        str(inputs.base_dir),
    )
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
