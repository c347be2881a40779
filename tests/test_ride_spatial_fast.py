"""The generated 3-D ride kernels (``solver.ride.spatial.codegen``) against the generic one.

- ``exact`` (the generic kernel's operations, constants baked, vectors of four lanes) gives the
  generic kernel's ride bit for bit: peaks, when, η̈ there, impacts and the histories.
- ``fast`` (mirror pairs of boundary DOFs, negligible entries dropped) is the same equations in other
  coordinates: its first-step η̈ is the NumPy reference's to 10⁻¹¹ of the largest
  (``test_ride_spatial_ride``, which runs the default kernel), and a short ride stays within 10⁻⁹
  of the generic one (the round-off of a change of coordinates, grown by the contacts over 0.02 s).
- The fused step (predict, evaluate, correct, evaluate a group of lanes at a time) gives the
  phase-by-phase loop's bits (``unfused``: the same ``fast`` plan, each phase over every lane), and
  its vector observer (``observe_ir``) the lane-by-lane ``kernel.observe``'s records, divergence
  included.
- A batch of lanes gives each lane the bits it gets ridden alone (four-lane vectors and one lane at
  a time are the same operations).
- The static start, taken for all realizations together, is each realization's own minimum (the
  bits it has alone) and balances the forces.
- The bundled sled is mirror-symmetric and its plan finds it; a sled whose matrices are not is left
  in its own coordinates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.fe.io import load_model
from solver.rail.profile import RailProfile
from solver.ride.spatial import codegen
from solver.ride.spatial.equations import contact_forces, external_load, static_state
from solver.ride.spatial.lanes_ir import WIDTH
from solver.ride.spatial.ride import contact_tracks, simulate, spatial_arrays
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"
GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
V, SPACING = 24000.0, 10.0  # in/s, in


@pytest.fixture(scope="module")
def system():
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 200.0, 9.6e5, 0.125, 200.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in GRIDS.items()
    ]
    # 8 modes, as the other 3-D tests reduce: their generated kernel serves these rides too
    return build_spatial_system(load_model(DECK), laws, n_modes=8)


@pytest.fixture(scope="module")
def profile():
    rng = np.random.default_rng(3)
    heights = np.cumsum(0.02 * rng.standard_normal((4, 4, 80)), axis=2)  # 4 rails: 2 vertical, 2 alignment
    return RailProfile("measured", SPACING, heights, ("right", "left", "right.alignment", "left.alignment"))


def _ride(system, profile, kernel, monkeypatch, **kw):
    monkeypatch.setattr("solver.ride.spatial.integrator.KERNEL", kernel)
    return simulate(system, profile, velocity=V, duration=0.02, history_every=5, threads=1, **kw)


def _fields(ens, hist):
    out = [ens.peak, ens.peak_acc, ens.impacts, ens.contact_fraction, ens.status]
    for h in hist:
        out += [h.eta, h.eta_dot, h.eta_ddot, h.contacts]
    return out


def test_exact_kernel_has_the_generic_bits(system, profile, monkeypatch):
    generic = _fields(*_ride(system, profile, "generic", monkeypatch, lanes=4))
    exact = _fields(*_ride(system, profile, "exact", monkeypatch, lanes=4))
    assert np.abs(generic[0]).max() > 1e3  # the slippers do bear
    for a, b in zip(generic, exact, strict=True):
        np.testing.assert_array_equal(a, b)


def test_fast_kernel_rides_like_the_generic_one(system, profile, monkeypatch):
    ens_g, hist_g = _ride(system, profile, "generic", monkeypatch, lanes=4)
    ens_f, hist_f = _ride(system, profile, "fast", monkeypatch, lanes=4)
    for hg, hf in zip(hist_g, hist_f, strict=True):
        for a, b in ((hg.eta, hf.eta), (hg.eta_dot, hf.eta_dot), (hg.eta_ddot, hf.eta_ddot)):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.abs(a).max())
    np.testing.assert_allclose(ens_f.peak_force(), ens_g.peak_force(), rtol=1e-9)


def test_the_fused_step_has_the_phase_by_phase_bits(system, profile, monkeypatch):
    fused = _fields(*_ride(system, profile, "fast", monkeypatch, lanes=4))
    unfused = _fields(*_ride(system, profile, "unfused", monkeypatch, lanes=4))
    for a, b in zip(fused, unfused, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bound", [0.05, 0.02])  # two lanes of four diverge mid-ride; all four do
def test_the_vector_observer_records_divergence_as_the_lane_loop(system, profile, monkeypatch, bound):
    fused, fused_hist = _ride(system, profile, "fast", monkeypatch, lanes=4, divergence_bound=bound)
    loop, loop_hist = _ride(system, profile, "unfused", monkeypatch, lanes=4, divergence_bound=bound)
    assert fused.status.sum() > 0 and (bound < 0.03) == fused.status.all()
    assert fused.divergence == loop.divergence
    for a, b in zip(_fields(fused, fused_hist), _fields(loop, loop_hist), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("kernel", ["fast", "exact"])
def test_a_lane_in_a_batch_has_the_bits_it_has_alone(system, profile, monkeypatch, kernel):
    batch = _fields(*_ride(system, profile, kernel, monkeypatch, lanes=4))
    for r in range(profile.heights.shape[0]):
        one = RailProfile(profile.kind, SPACING, profile.heights[r : r + 1], profile.tracks)
        alone = _fields(*_ride(system, one, kernel, monkeypatch))  # one lane: scalar code
        for a, b in zip(batch[:5], alone[:5], strict=True):
            np.testing.assert_array_equal(a[r : r + 1], b)
        for a, b in zip(batch[5 + 4 * r : 9 + 4 * r], alone[5:], strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bound", [None, 0.05])  # with 0.05 some lanes diverge mid-ride, some do not
def test_a_batch_ridden_a_vector_group_at_a_time_has_the_one_batch_bits(system, bound):
    """Without histories a batch of several vector groups rides them a chunk of steps each in turn
    (``integrator._ride_groups``); every lane must have the bits of one vector group ridden as a batch."""
    rng = np.random.default_rng(8)
    heights = np.cumsum(0.02 * rng.standard_normal((2 * WIDTH + 3, 4, 80)), axis=2)  # 3 groups, the last padded
    prof = RailProfile("measured", SPACING, heights, ("right", "left", "right.alignment", "left.alignment"))
    kw = dict(velocity=V, duration=0.02, threads=2, divergence_bound=bound)
    grouped, _ = simulate(system, prof, lanes=4 * WIDTH, **kw)
    alone, _ = simulate(system, prof, lanes=WIDTH, **kw)  # one group a batch: the one-batch loop
    if bound is not None:
        assert 0 < grouped.status.sum() < len(grouped.status)
    for a, b in ((grouped.peak, alone.peak), (grouped.peak_acc, alone.peak_acc), (grouped.impacts, alone.impacts),
                 (grouped.contact_fraction, alone.contact_fraction), (grouped.status, alone.status)):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    assert grouped.divergence == alone.divergence


def test_the_plan_finds_the_mirror_and_only_where_it_is(system, profile):
    _, tracks, _ = contact_tracks(system, profile)
    arrays = spatial_arrays(system, tracks)
    p = codegen.plan(arrays.contacts, arrays.slipper_of, arrays.lateral, arrays.mats, "fast")
    assert len(p.pairs) == 4  # F1/F2 and A1/A2, z and y each
    dense = np.count_nonzero(arrays.mats[1])
    assert np.count_nonzero(p.m_bq) <= dense // 2 + 2  # symmetric and antisymmetric blocks
    rng = np.random.default_rng(0)
    mats = tuple(m + 1e-3 * np.abs(m).max() * rng.standard_normal(m.shape) if m.size else m for m in arrays.mats)
    skew = codegen.plan(arrays.contacts, arrays.slipper_of, arrays.lateral, mats, "fast")
    assert skew.identity  # nothing to gain: its own coordinates, every entry kept
    assert np.count_nonzero(skew.m_bq) == dense


def test_the_static_start_of_a_batch_is_each_realization_s_own(system):
    rng = np.random.default_rng(5)
    rails = 0.2 * rng.standard_normal((6, len(system.contacts)))  # warped: some contacts lift off
    load = external_load(system, gravity=386.088)
    eta = static_state(system, rails, load)
    for r in range(rails.shape[0]):
        np.testing.assert_array_equal(static_state(system, rails[r : r + 1], load)[0], eta[r])
    forces = contact_forces(system, eta, np.zeros_like(eta), rails, np.zeros_like(rails))
    assert 0 < np.count_nonzero(forces.state == 0) < forces.state.size  # open and bearing contacts
    residual = eta @ system.stiffness.T - load - forces.total @ system.contact_matrix()
    k = np.array([c.stiffness for c in system.contacts])
    half_gap = np.array([c.half_gap for c in system.contacts])
    assert np.abs(residual).max() <= 1e-10 * (k * (np.abs(rails) + half_gap)).max()  # the solver's tolerance
