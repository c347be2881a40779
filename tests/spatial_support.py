"""What the 3-D ride tests share: the rails under every contact at the ride's start, as the
compiled ride reads them (eq. 44's straight segment at X̄ = 0), and the check of the compiled
ride's first η̈ against the NumPy equations from a state that puts contacts in every state."""

from __future__ import annotations

import numpy as np

from solver.rail.profile import RailProfile
from solver.ride.spatial.equations import accelerations
from solver.ride.spatial.ride import contact_tracks, ride, spatial_arrays
from solver.ride.spatial.system import SpatialSystem

TRACKS = ("right", "left", "right.alignment", "left.alignment")


def rails_at_start(system: SpatialSystem, profile: RailProfile, velocity: float) -> tuple[np.ndarray, np.ndarray]:
    """(Y_c, Ẏ_c) of realization 0 at every contact: the rail value and v·slope of its segment."""
    heights, tracks, _ = contact_tracks(system, profile)
    arrays = spatial_arrays(system, tracks)
    pos = arrays.contacts[:, 8] / profile.spacing  # the contacts' downtrack offsets from the aft-most
    i = np.floor(pos).astype(int)
    y_a, y_b = heights[0, tracks, i], heights[0, tracks, i + 1]
    return y_a + (y_b - y_a) * (pos - i), velocity * (y_b - y_a) / profile.spacing


def first_step(system: SpatialSystem, seed: int, load: np.ndarray, *, velocity: float, spacing: float, **ride_kw):
    """(compiled η̈, NumPy η̈, NumPy contact forces, the state (η, η̇, Y, Ẏ) as the NumPy equations take
    it) at the first step of a ride from a random state
    (η ~ 0.2, η̇ ~ 5 in model units: contacts on both faces and in their gaps) on random vertical and
    alignment rails; ``load`` is the NumPy equations' f(t0), ``ride_kw`` what the ride is given for it."""
    rng = np.random.default_rng(seed)
    stations, n = 40, system.n_dof
    vertical, alignment = 0.05 * rng.standard_normal((2, stations)), 0.05 * rng.standard_normal((2, stations))
    profile = RailProfile("measured", spacing, np.concatenate([vertical, alignment])[None], TRACKS)
    y0 = np.concatenate([0.2 * rng.standard_normal(n), 5.0 * rng.standard_normal(n)])
    _, hist = ride(system, profile, velocity=velocity, duration=1e-4, initial=y0, history_every=1, **ride_kw)
    rail, rate = rails_at_start(system, profile, velocity)
    state = (y0[None, :n], y0[None, n:], rail[None], rate[None])
    expected, forces = accelerations(system, *state, load)
    return hist.eta_ddot[0], expected[0], forces, state
