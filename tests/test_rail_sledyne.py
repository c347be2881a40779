"""The SLEDYNE profile: eqs. (42)-(43) stations and the J = floor(10 y + 1) segment draws."""

import math

import numpy as np
import pytest
from scipy import stats

from solver.rail.grid import station_grid, thesis_grid
from solver.rail.reconstruct import MeasurementSet, load_reconstructed
from solver.rail.sledyne_profile import sledyne_heights
from solver.rail.spec import SledyneProfileSpec, build_profile, seed_states
from solver.units import unit_system

THESIS_FT = dict(velocity=2000.0, duration=2.001)  # ft/s, s


@pytest.mark.parametrize("units", ["in-lbf-s", "ft-lbf-s", "m-N-s", "mm-N-s"])
def test_thesis_run_has_4923_stations_in_every_unit_system(units):
    ft = unit_system(units).length_per_foot
    g = thesis_grid(velocity=2000.0 * ft, duration=2.001, units=units)
    # (42): X_T = 2000 * 2.001 + 100 = 4102 ft; (43): NC = floor(1.2 * 4102 + 1) = floor(4923.4)
    assert g.nc == g.n_stations == 4923
    assert g.x_total == pytest.approx(4102.0 * ft)
    assert g.spacing == pytest.approx(4102.0 * ft / 4923)
    assert g.length >= g.travel  # the aft slipper's whole travel is covered


def test_forward_slipper_coverage_extends_the_profile_when_l_exceeds_100ft():
    # in-lbf-s: spacing = 49224/4923 in; the last SLEDYNE station is at 49224 - spacing.
    g = thesis_grid(velocity=24000.0, duration=2.001, units="in-lbf-s", slipper_offset_forward=60.0)
    assert g.n_stations == 4923
    assert len(g.notes) == 1
    long = thesis_grid(velocity=24000.0, duration=2.001, units="in-lbf-s", slipper_offset_forward=1250.0)
    assert long.n_stations > 4923
    assert long.nc == 4923
    assert long.length >= 48024.0 + 1250.0
    assert (long.n_stations - 2) * long.spacing < 48024.0 + 1250.0  # not longer than needed
    assert "extended" in long.notes[-1]


@pytest.mark.parametrize(
    "kwargs",
    [dict(velocity=0.0, duration=1.0), dict(velocity=1.0, duration=-1.0), dict(velocity=math.nan, duration=1.0), {}],
)
def test_bad_run_is_rejected(kwargs):
    with pytest.raises(ValueError):
        thesis_grid(units="in-lbf-s", **kwargs)


def test_station_grid_default_density():
    g = station_grid(100, units="in-lbf-s")
    assert g.spacing == pytest.approx(10.0)  # 1/1.2 ft = 10 in
    with pytest.raises(ValueError):
        station_grid(1, units="in-lbf-s")


def _thesis_loop(mset, n_stations, rng):
    """Independent re-statement of §IV: per rail, draw y, take segment floor(10 y + 1), until NC."""
    rails = []
    for _ in range(2):
        values, seq = [], []
        while len(values) < n_stations:
            J = math.floor(10 * rng.random() + 1)
            seq.append(J)
            values.extend(mset.segments[J - 1].tolist())
        rails.append((np.array(values[:n_stations]), seq))
    return rails


def test_fixed_seed_profile_follows_the_thesis_procedure():
    spec = SledyneProfileSpec(vmax=0.1, seed=12345)
    p = build_profile(spec, velocity=24000.0, duration=2.001, units="in-lbf-s")
    assert p.heights.shape == (1, 2, 4923)
    assert p.tracks == ("right", "left")
    assert p.spacing == pytest.approx(49224.0 / 4923)
    mset = load_reconstructed()
    rng = np.random.default_rng(np.random.SeedSequence(12345))
    (right, seq_r), (left, seq_l) = _thesis_loop(mset, 4923, rng)
    assert np.array_equal(p.heights[0, 0], 0.1 * right)
    assert np.array_equal(p.heights[0, 1], 0.1 * left)  # left rail continues the same stream
    _, seq = sledyne_heights(mset, 0.1, 4923, seed_states(p.seeds), record_sequence=True)
    assert [j for j in seq[0, 0] if j] == seq_r
    assert [j for j in seq[0, 1] if j] == seq_l
    # The profile is the segments end to end: each block starts with a segment's 0.
    starts = np.concatenate([[0], np.cumsum([mset.lengths[j - 1] for j in seq_r])[:-1]])
    assert np.all(p.heights[0, 0, starts] == 0.0)
    assert p.seeds[0].entropy == 12345
    assert any("RECONSTRUCTED" in n for n in p.notes)


def test_segment_draws_are_uniform_over_the_ten_segments():
    # 3000 realizations x 2 rails x ~115 draws ≈ 690,000 draws of J; chi-square against 1/10
    # (9 dof). Fixed seed: 690,419 draws, chi2 = 9.28, p = 0.41. A rule that ever produced J = 11,
    # or one segment's probability off by 0.005 (a 14-sigma count excess here), fails it.
    mset = load_reconstructed()
    from solver.rail.streams import child_states

    _, seq = sledyne_heights(mset, 1.0, 4923, child_states(2, (), 0, 3000), record_sequence=True)
    s = seq[seq > 0]
    assert s.min() == 1
    assert s.max() == 10
    counts = np.bincount(s, minlength=11)[1:]
    p = stats.chisquare(counts).pvalue
    assert p > 1e-3
    assert np.all(np.abs(counts / s.size - 0.1) < 0.003)


def test_ensemble_realization_can_be_rebuilt_alone():
    spec = SledyneProfileSpec(vmax=0.2, seed=99)
    run = dict(velocity=24000.0, duration=2.001, units="in-lbf-s")
    ens = build_profile(spec, **run, n_realizations=8)
    assert [s.spawn_key for s in ens.seeds] == [(i,) for i in range(8)]
    alone = build_profile(spec, **run, seed=ens.seeds[5])
    assert np.array_equal(alone.heights[0], ens.heights[5])
    part = build_profile(spec, **run, n_realizations=2, first_realization=6)
    assert np.array_equal(part.heights, ens.heights[6:8])
    assert not np.array_equal(ens.heights[0], ens.heights[1])


def test_user_segments_and_general_rule():
    mset = MeasurementSet((np.array([0.0, 0.5]), np.array([0.0, -0.5, -1.0])), "test")
    spec = SledyneProfileSpec(vmax=2.0, seed=3, segments=[s.tolist() for s in mset.segments])
    p = build_profile(spec, stations=50, units="in-lbf-s")
    rng = np.random.default_rng(np.random.SeedSequence(3))
    expected = []
    while len(expected) < 50:
        J = math.floor(2 * rng.random() + 1)  # J = floor(n_seg * y + 1), n_seg = 2
        expected.extend(mset.segments[J - 1])
    assert np.array_equal(p.heights[0, 0], 2.0 * np.array(expected[:50]))


def test_heights_interpolate_linearly_between_stations():
    p = build_profile(SledyneProfileSpec(vmax=0.1, seed=1), velocity=24000.0, duration=2.001, units="in-lbf-s")
    x = 3.25 * p.spacing
    y = p.heights[0, 0]
    assert p.height(x) == pytest.approx(y[3] + 0.25 * (y[4] - y[3]))  # eq. (44)
    assert p.slope(x) == pytest.approx((y[4] - y[3]) / p.spacing)
    assert p.height(48024.0) == pytest.approx(p.height(48024.0))  # the end of the travel is inside


def test_threaded_slices_match_the_per_realization_loop(monkeypatch):
    import solver.rail.parallel as par
    from solver.rail.streams import child_states

    monkeypatch.setattr(par, "default_threads", lambda: 3)
    mset = load_reconstructed()
    h, _ = sledyne_heights(mset, 1.0, 700, child_states(4, (), 0, 48))
    for r in (0, 15, 16, 31, 32, 47):
        rng = np.random.default_rng(np.random.SeedSequence(4, spawn_key=(r,)))
        (right, _), (left, _) = _thesis_loop(mset, 700, rng)
        assert np.array_equal(h[r, 0], right)
        assert np.array_equal(h[r, 1], left)
