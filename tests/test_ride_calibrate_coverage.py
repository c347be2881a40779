"""The 95 % profile-likelihood interval of a ride calibration covers the truth about 95 % of the time
(solver/ride/calibrate_coverage.py, docs/calibration.md): rides made at V_max = 0.08 on a thesis-like
synthetic sled, observed as four slippers' peak forces from four independent rides, calibrated back
on a fresh 64-ride ensemble per seed, 20 seeds (about 20 s here)."""

from __future__ import annotations

import pytest
from scipy import stats

from solver.ride.calibrate_coverage import coverage_study
from solver.ride.synthetic import thesis_like_sled

TRUTH = 0.08
SEEDS = 20
# One-sided: the test fails when the count of covering intervals is so low that a true 95 % coverage
# would give it (or fewer) with probability under 1 %; with 20 seeds, 15 or fewer fail.
ALPHA = 0.01


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("coverage")
    (d / "sled.json").write_text(thesis_like_sled().model_dump_json())
    ride = {
        "modal_model": "sled.json",
        "slippers": {"stiffness": 9.6e5, "gap": 0.125},
        "velocity": 24000.0,
        "duration": 0.2,
        "profile": {"kind": "montecarlo", "vmax": TRUTH},
        "realizations": 64,
    }
    return coverage_study(
        ride,
        d,
        parameter={"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"},
        truth=TRUTH,
        templates=[{"quantity": "peak_force", "slipper": s} for s in ("F1", "F2", "A1", "A2")],
        seeds=range(SEEDS),
        optimizer={"profile_points": 9, "xatol": 0.005},
    )


def test_coverage_is_consistent_with_95_percent(study):
    assert study["n"] == SEEDS
    assert stats.binom.cdf(15, SEEDS, 0.95) < ALPHA < stats.binom.cdf(16, SEEDS, 0.95)  # the bound stated above
    assert study["binomial_p"] == pytest.approx(stats.binom.cdf(study["covered"], SEEDS, 0.95))
    assert study["binomial_p"] >= ALPHA, study["trials"]


def test_every_trial_is_a_proper_interval_inside_the_bounds(study):
    seeds = [t["seed"] for t in study["trials"]]
    assert seeds == list(range(SEEDS))
    for t in study["trials"]:
        assert 0.02 < t["low"] <= t["estimate"] <= t["high"] < 0.3, t
        assert not t["at_bound"], t
