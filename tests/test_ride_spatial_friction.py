"""Coulomb friction at the slippers of the 3-D ride (``SlipperLaw.friction``, docs/ride-3d.md).

- Each contact's friction row is μ times the slipper grid's fore-aft row of the basis, and on the
  rigid pitch about the cg that row is the grid's height below the cg: the friction −μ|F| there
  pitches the sled by μ|F|·(z_cg − z_s), independently of the reduction (the cg from the
  assembled mass matrix).
- The compiled evaluation with friction is the NumPy equations to 10⁻¹¹ of the largest η̈ (every
  contact state drawn); the generated ``exact`` kernel gives the generic kernel's bits with
  friction, ``fast`` the phase-by-phase loop's, and a lane in a batch its bits alone.
- Closed form: on smooth rails at constant speed the ride settles where the friction's moment
  about the cg is carried by the stations: the fore pair gains μWh/L over its share of the weight
  W (h: cg above the slipper grids, L: station spacing), the aft pair loses it, and Σ F = W stays.
- The spec refuses friction in the planar thesis formulation and a negative μ, naming the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from spatial_support import first_step
from test_ride_spatial_ride import _profile

from solver.fe.assembly import assemble
from solver.fe.craig_bampton import mass_centre
from solver.fe.io import load_model
from solver.rail.profile import RailProfile
from solver.ride.kernel import W_TOTAL
from solver.ride.spatial.equations import external_load
from solver.ride.spatial.ride import ride, simulate
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, VERTICAL, SlipperLaw, build_spatial_system

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"
GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
V, SPACING = 24000.0, 10.0  # in/s, in
G = 386.08858267716535  # in/s²
MU = 0.3


def _rail(name: str) -> str:
    return RIGHT_RAIL if name.endswith("1") else LEFT_RAIL


def _rail(name: str) -> str:
    return RIGHT_RAIL if name.endswith("1") else LEFT_RAIL


def _laws(mu, c=80.0, gap=0.125):
    return [SlipperLaw(n, g, 9.6e5, gap, c, 4.8e5, 0.125, 40.0, rail=_rail(n), friction=mu) for n, g in GRIDS.items()]


@pytest.fixture(scope="module")
def model():
    return load_model(DECK)


@pytest.fixture(scope="module")
def system(model):
    return build_spatial_system(model, _laws(MU), n_modes=8)  # 8 modes, as the other 3-D tests


def test_a_friction_row_is_mu_times_the_grid_s_fore_aft_row_and_pitches_about_the_cg(model, system):
    cg = mass_centre(model, assemble(model))
    pitch = system.rigid_coordinates[:, 4]  # η of a unit rotation about y through the cg
    for c, contact in enumerate(system.contacts):
        z = model.xyz[model.grid_index[GRIDS[contact.slipper]], 2]
        # a rotation θ about +y moves a point at height z by (z − z_cg)·θ along x
        assert system.friction_rows[c] @ pitch == pytest.approx(MU * (z - cg[2]), rel=1e-9, abs=1e-9 * MU)
    assert abs(model.xyz[model.grid_index[61], 2] - cg[2]) > 1.0  # the slipper grids are well below the cg


def test_without_friction_there_are_no_rows(model):
    plain = build_spatial_system(model, _laws(0.0), n_modes=8)
    assert plain.friction_rows is None and plain.friction_matrix().shape == (0, plain.n_dof)


def test_the_compiled_evaluation_with_friction_is_the_numpy_equations(system):
    load = external_load(system, gravity=G)
    compiled, expected, forces, _ = first_step(system, 11, load, velocity=V, spacing=SPACING, gravity=True)
    assert set(forces.state[0]) >= {-1.0, 1.0}
    friction = np.abs(forces.total) @ system.friction_rows
    scale = np.abs(expected).max()
    # the friction term is far above the tolerance, so the comparison sees it
    assert np.abs(np.linalg.solve(system.mass, friction[0])).max() > 1e-6 * scale
    np.testing.assert_allclose(compiled, expected, rtol=0, atol=1e-11 * scale)


@pytest.fixture(scope="module")
def rough():
    rng = np.random.default_rng(5)
    heights = np.cumsum(0.02 * rng.standard_normal((4, 4, 80)), axis=2)
    return RailProfile("measured", SPACING, heights, ("right", "left", "right.alignment", "left.alignment"))


def _fields(system, profile, kernel, monkeypatch, **kw):
    monkeypatch.setattr("solver.ride.spatial.integrator.KERNEL", kernel)
    ens, hist = simulate(system, profile, velocity=V, duration=0.02, history_every=5, threads=1, **kw)
    out = [ens.peak, ens.peak_acc, ens.impacts, ens.contact_fraction, ens.status]
    for h in hist:
        out += [h.eta, h.eta_dot, h.eta_ddot, h.contacts]
    return out


@pytest.mark.parametrize(("kernel", "reference"), [("exact", "generic"), ("fast", "unfused")])
def test_the_generated_kernels_keep_their_bits_with_friction(system, rough, monkeypatch, kernel, reference):
    a = _fields(system, rough, kernel, monkeypatch, lanes=4)
    b = _fields(system, rough, reference, monkeypatch, lanes=4)
    assert np.abs(a[0]).max() > 1e3
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_friction_changes_the_ride_and_a_lane_alone_has_its_batch_bits(model, system, rough, monkeypatch):
    batch = _fields(system, rough, "fast", monkeypatch, lanes=4)
    plain = _fields(build_spatial_system(model, _laws(0.0), n_modes=8), rough, "fast", monkeypatch, lanes=4)
    assert np.abs(batch[0] - plain[0]).max() > 1e-3 * np.abs(plain[0]).max()
    one = RailProfile(rough.kind, SPACING, rough.heights[2:3], rough.tracks)
    alone = _fields(system, one, "fast", monkeypatch)
    for x, y in zip(batch[:5], alone[:5], strict=True):
        np.testing.assert_array_equal(x[2:3], y)


def test_friction_moves_mu_w_h_over_l_to_the_fore_slippers(model):
    """Smooth rails, no gap (the slippers bear from the start), well damped: after 0.4 s the
    station sums are steady to ~10⁻⁴ of W; the tolerance, 0.5 % of the transfer μWh/L, is its
    residual ring-down."""
    system = build_spatial_system(model, _laws(MU, c=400.0, gap=0.0), n_modes=8)
    flat = _profile(np.zeros(1200), np.zeros(1200))  # 0.4 s at 2000 ft/s: 960 stations and the reach
    _, hist = ride(system, flat, velocity=V, duration=0.4, history_every=50, gravity=True)
    cg = mass_centre(model, assemble(model))
    xyz = {n: model.xyz[model.grid_index[g]] for n, g in GRIDS.items()}
    x_f, x_a, z_s = xyz["F1"][0], xyz["A1"][0], xyz["F1"][2]
    weight = G * float(system.gravity_force @ system.rigid_coordinates[:, 2])  # (T R_z)ᵀ M 1_z = m: W = g m
    vertical = [c for c, contact in enumerate(system.contacts) if contact.direction == VERTICAL]
    station = {
        s: sum(hist.contacts[-1, c, W_TOTAL] for c in vertical if system.contacts[c].slipper[0] == s) for s in "FA"
    }
    L, h = x_f - x_a, cg[2] - z_s
    transfer = MU * weight * h / L
    assert station["F"] + station["A"] == pytest.approx(weight, rel=1e-4)
    assert station["F"] == pytest.approx(weight * (cg[0] - x_a) / L + transfer, abs=5e-3 * transfer)
    assert station["A"] == pytest.approx(weight * (x_f - cg[0]) / L - transfer, abs=5e-3 * transfer)


def test_the_spec_refuses_friction_where_it_cannot_be(tmp_path):
    from pydantic import ValidationError

    from solver.ride.spec import RideSpec

    base = {
        "model": "mx_forebody_a.bdf", "velocity": 24000.0, "duration": 0.1,
        "profile": {"kind": "psd", "fra_class": 6, "seed": 1},
        "slippers": {"stiffness": 9.6e5, "gap": 0.125, "grids": GRIDS},
    }  # fmt: skip
    thesis = {**base, "formulation": "thesis", "slippers": {**base["slippers"], "friction": 0.2}}
    with pytest.raises(ValidationError, match=r"slippers\.friction"):
        RideSpec.model_validate(thesis)
    negative = {**base, "formulation": "complete", "slippers": {**base["slippers"], "friction": -0.1}}
    with pytest.raises(ValidationError, match="friction"):
        RideSpec.model_validate(negative)
    ok = RideSpec.model_validate({**base, "formulation": "complete", "slippers": {**base["slippers"], "friction": 0.2}})
    assert ok.slippers.friction == 0.2
