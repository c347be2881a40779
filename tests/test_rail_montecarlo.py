"""The Monte Carlo profile: inverse-transform draws from Table 1 with P_j = FREQ_j / 430."""

import numpy as np
import pytest

from solver.rail.checks import histogram_check
from solver.rail.montecarlo import lookup_table, montecarlo_heights, montecarlo_reference
from solver.rail.spec import HistogramSpec, MonteCarloProfileSpec, build_profile
from solver.rail.streams import child_states
from solver.rail.table1 import chi_square, table1, table1_data

RUN = dict(velocity=24000.0, duration=2.001, units="in-lbf-s")


def test_histogram_chi_square_of_100k_draws():
    # 6 realizations x 4 slippers x 4923 stations = 118,152 draws, seed 2024. Pearson chi2 against
    # FREQ_j/430 over 18 intervals (17 dof): chi2 = 20.5, p = 0.25 for this seed. Threshold p > 1e-3.
    p = build_profile(MonteCarloProfileSpec(vmax=0.1, seed=2024), **RUN, n_realizations=6)
    assert p.heights.size == 118_152
    h = histogram_check(p, table1(), 0.1)
    assert sum(h["observed"]) == 118_152
    assert h["p_value"] > 1e-3


def test_the_chi_square_test_has_power_against_the_rounded_pmf_column():
    # Drawing from Table 1's printed (two-decimal, renormalized) PMF instead of FREQ/430 must fail
    # the same test at the same sample size (seed 7: chi2 = 632, p ~ 1e-123); threshold p < 1e-6.
    printed = np.array(table1_data()["printed_pmf"])
    rng = np.random.default_rng(7)
    j = rng.choice(18, size=118_152, p=printed / printed.sum())
    _, _, p = chi_square(np.bincount(j, minlength=18))
    assert p < 1e-6


def test_draws_equal_numpy_bounded_integers_and_cdf_search():
    # The compiled draw is documented as Generator.integers(0, 430, dtype=uint16) + CDF search.
    st = child_states(31, (), 0, 4)
    got = montecarlo_heights(table1(), 0.1, 4, 1000, st)
    for r in range(4):
        rng = np.random.default_rng(np.random.SeedSequence(31, spawn_key=(r,)))
        assert np.array_equal(got[r], montecarlo_reference(table1(), 0.1, 4, 1000, rng))


def test_lookup_table_is_exact_inverse_transform():
    lut = lookup_table(table1(), 1.0)
    assert lut.size == 430
    for j, (v, f) in enumerate(zip(table1().val, table1().freq, strict=True)):
        assert np.count_nonzero(lut == v) == f, j
    # U' < cumulative FREQ_j picks interval j: the first 3 values are VAL_1 = -1.0, etc.
    assert np.all(lut[:3] == -1.0)
    assert lut[3] == -0.9
    assert np.all(np.diff(lut) >= 0)


def test_slipper_profiles_are_independent_and_white():
    p = build_profile(MonteCarloProfileSpec(vmax=1.0, seed=5), **RUN)
    assert p.tracks == ("F1", "F2", "A1", "A2")
    y = p.heights[0]
    n = y.shape[1]
    bound = 4.0 / np.sqrt(n)  # 4 sigma of a correlation estimate from n independent pairs
    c = np.corrcoef(y)
    assert np.all(np.abs(c[np.triu_indices(4, 1)]) < bound)
    for t in range(4):
        assert abs(np.corrcoef(y[t, :-1], y[t, 1:])[0, 1]) < bound  # one independent draw per station
    assert set(np.unique(y)) <= set(table1().val)


def test_rail_correlation_gives_one_profile_per_rail():
    p = build_profile(MonteCarloProfileSpec(vmax=0.1, seed=5, correlation="rail"), **RUN)
    assert p.tracks == ("right", "left")
    assert p.track_of("F1") == p.track_of("A1") == 0
    assert p.track_of("F2") == p.track_of("A2") == 1
    q = build_profile(MonteCarloProfileSpec(vmax=0.1, seed=5), **RUN)
    assert q.track_of("A1") == 2  # per slipper, A1 has its own row


def test_ensemble_realization_can_be_rebuilt_alone():
    spec = MonteCarloProfileSpec(vmax=0.1, seed=11)
    ens = build_profile(spec, **RUN, n_realizations=5)
    for i in (0, 4):
        alone = build_profile(spec, **RUN, seed=ens.seeds[i])
        assert np.array_equal(alone.heights[0], ens.heights[i])
    assert np.array_equal(build_profile(spec, **RUN, n_realizations=1, first_realization=3).heights[0], ens.heights[3])


def test_user_histogram():
    spec = MonteCarloProfileSpec(vmax=1.0, seed=1, histogram=HistogramSpec(val=[-0.5, 0.5], freq=[1, 3]))
    p = build_profile(spec, stations=40_000, units="in-lbf-s")
    frac = np.mean(p.heights == 0.5)
    assert frac == pytest.approx(0.75, abs=4 * np.sqrt(0.75 * 0.25 / p.heights.size))
    with pytest.raises(ValueError, match="histogram"):
        HistogramSpec(val=[0.1, 0.2], freq=[1])
    with pytest.raises(ValueError, match="histogram"):
        HistogramSpec(val=[1.5], freq=[4])


def test_threaded_slices_give_each_realization_its_own_stream(monkeypatch):
    # 64 realizations are split over threads in slices; rows on both sides of every slice boundary
    # must equal NumPy's own generator for that realization, whatever the thread count.
    import solver.rail.parallel as par

    monkeypatch.setattr(par, "default_threads", lambda: 4)
    st = child_states(8, (), 0, 64)
    got = montecarlo_heights(table1(), 1.0, 2, 300, st)
    for r in (0, 15, 16, 31, 32, 47, 48, 63):
        rng = np.random.default_rng(np.random.SeedSequence(8, spawn_key=(r,)))
        assert np.array_equal(got[r], montecarlo_reference(table1(), 1.0, 2, 300, rng))
