"""The compiled 3-D ride against the NumPy equations it implements, and its symmetry.

- At the first step the recorded η̈ must equal ``spatial.equations.accelerations`` at the same
  state and rails to round-off (every contact in every state, the bundled deck reduced with
  lateral slippers).
- Identical left and right rails under a sled symmetric about its centre plane, with straight
  alignment, excite no sway, roll or yaw: they stay at round-off of the bounce and pitch.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from spatial_support import first_step

from solver.fe.io import load_model
from solver.rail.profile import RailProfile
from solver.ride.spatial.equations import external_load
from solver.ride.spatial.ride import ride, rigid_summary
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"
GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
V, SPACING = 24000.0, 10.0  # in/s, in


@pytest.fixture(autouse=True)
def default_kernel(monkeypatch):
    """The product's default evaluation (``fast``), which the rest of the suite leaves for the
    generic one (tests/conftest.py)."""
    monkeypatch.setattr("solver.ride.spatial.integrator.KERNEL", "fast")


@pytest.fixture(scope="module")
def system():
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 80.0, 4.8e5, 0.125, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in GRIDS.items()
    ]
    # 8 modes, as the other 3-D tests reduce: one compiled kernel serves them all
    return build_spatial_system(load_model(DECK), laws, n_modes=8)


def _profile(right, left, alignment=None) -> RailProfile:
    tracks = ["right", "left"]
    rows = [right, left]
    if alignment is not None:
        tracks += ["right.alignment", "left.alignment"]
        rows += list(alignment)
    return RailProfile("measured", SPACING, np.array([rows]), tuple(tracks))


def test_the_compiled_evaluation_is_the_numpy_equations(system):
    load = external_load(system, gravity=386.08858267716535)
    compiled, expected, forces, _ = first_step(system, 7, load, velocity=V, spacing=SPACING, gravity=True)
    assert set(forces.state[0]) >= {-1.0, 1.0}  # the state drawn puts contacts on both faces
    scale = np.abs(expected).max()
    np.testing.assert_allclose(compiled, expected, rtol=0, atol=1e-11 * scale)


def test_identical_rails_excite_no_sway_roll_or_yaw(system):
    rng = np.random.default_rng(1)
    track = np.cumsum(0.01 * rng.standard_normal(300))
    ens, hist = ride(system, _profile(track, track), velocity=V, duration=0.05, history_every=5)
    y, z, roll, _, yaw = rigid_summary(system, hist.eta).T
    bounce = np.abs(z).max()
    assert bounce > 1e-3  # it does ride
    assert np.abs(y).max() < 1e-9 * bounce
    lever = 60.0  # in: angles against the bounce over a slipper's distance from the cg
    assert np.abs(roll).max() < 1e-9 * bounce / lever
    assert np.abs(yaw).max() < 1e-9 * bounce / lever
    lateral = ens.peak_force("lateral")[0]
    assert np.all(lateral < 1e-9 * ens.peak_force("vertical")[0].max())
