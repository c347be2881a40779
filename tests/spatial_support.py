"""What the 3-D ride tests share: the rails under every contact at the ride's start, as the
compiled ride reads them (eq. 44's straight segment at X̄ = 0), for the NumPy reference."""

from __future__ import annotations

import numpy as np

from solver.rail.profile import RailProfile
from solver.ride.spatial.ride import contact_tracks, spatial_arrays
from solver.ride.spatial.system import SpatialSystem


def rails_at_start(system: SpatialSystem, profile: RailProfile, velocity: float) -> tuple[np.ndarray, np.ndarray]:
    """(Y_c, Ẏ_c) of realization 0 at every contact: the rail value and v·slope of its segment."""
    heights, tracks, _ = contact_tracks(system, profile)
    arrays = spatial_arrays(system, tracks)
    pos = arrays.contacts[:, 8] / profile.spacing  # the contacts' downtrack offsets from the aft-most
    i = np.floor(pos).astype(int)
    y_a, y_b = heights[0, tracks, i], heights[0, tracks, i + 1]
    return y_a + (y_b - y_a) * (pos - i), velocity * (y_b - y_a) / profile.spacing
