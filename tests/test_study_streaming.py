"""Streamed ensemble statistics (solver.study.streaming) against numpy and ``summarize`` on the
same data: percentiles bit for bit, Maritz–Jarrett against the full-sample weights to 1e-12, the
Gumbel fit to 1e-10, the thinned exceedance curve as order statistics at their Weibull positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.study import streaming
from solver.study.statistics import PERCENTILES, _maritz_jarrett_weights, summarize
from solver.study.streaming import streamed_statistics


def blocks_of(x: np.ndarray, size: int):
    return lambda: (x[i : i + size] for i in range(0, x.size, size))


def samples(n: int, seed: int = 7) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    out = {
        "normal": rng.normal(1.0e4, 2.0e3, n),
        "gumbel": rng.gumbel(5.0, 1.5, n),
        "pareto": rng.pareto(1.1, n) * 1.0e3,  # heavy tail: the mean barely exists
        "ties": np.round(rng.normal(0.0, 3.0, n)),  # integers: many equal values
    }
    for x in out.values():
        x[rng.integers(0, n, 37)] = np.nan
        x[rng.integers(0, n, 3)] = np.inf
    return out


def full_mj(sorted_x: np.ndarray, q: float) -> float:
    """Maritz–Jarrett over the whole sample (statistics.py's weights), the reference."""
    w = _maritz_jarrett_weights(sorted_x.size, q)
    c = (sorted_x * w).sum()
    return float(np.sqrt(((sorted_x - c) ** 2 * w).sum()))


@pytest.mark.parametrize("name", ["normal", "gumbel", "pareto", "ties"])
def test_every_number_matches_the_in_memory_statistics(name):
    x = samples(100_000)[name]
    s = streamed_statistics(blocks_of(x, 7_777))  # 7,777 does not divide n
    ref = summarize({name: x})[name]
    f = np.sort(x[np.isfinite(x)])
    assert (s.n, s.n_excluded) == (ref.n, ref.n_excluded) == (f.size, x.size - f.size)
    assert (s.min, s.max) == (ref.min, ref.max)
    assert s.mean == pytest.approx(ref.mean, rel=1e-13)
    assert s.std == pytest.approx(ref.std, rel=1e-12)
    assert s.se_mean == pytest.approx(ref.se_mean, rel=1e-12)
    for p in PERCENTILES:  # exact selection: bit for bit numpy's type 7
        assert s.percentiles[p] == np.percentile(f, p), p
        # abs: with ties a percentile's SE is 0 up to the weight left outside the window (1e-51 here)
        assert s.se_percentiles[p] == pytest.approx(full_mj(f, p / 100), rel=1e-12, abs=1e-14 * ref.std), p
    assert (s.p50, s.p90, s.p95, s.p99) == (ref.p50, ref.p90, ref.p95, ref.p99)
    assert s.se_p99 == pytest.approx(ref.se_p99, rel=1e-12)
    assert s.gumbel.location == pytest.approx(ref.gumbel.location, rel=1e-10)
    assert s.gumbel.scale == pytest.approx(ref.gumbel.scale, rel=1e-10)
    for mine, theirs in zip(s.gumbel.return_levels, ref.gumbel.return_levels, strict=True):
        assert mine == pytest.approx(theirs, rel=1e-10)


def test_the_exceedance_curve_is_thinned_to_order_statistics_at_their_weibull_positions():
    x = samples(100_000)["gumbel"]
    s = streamed_statistics(blocks_of(x, 10_000))
    ref = summarize({"x": x})["x"]
    n = ref.n
    assert streaming.TOP + 900 < s.exceedance_values.size <= streaming.TOP + streaming.LOGSPACED
    # every point is one of the full curve's points, values and probabilities together
    i = np.searchsorted(-ref.exceedance_probabilities, -s.exceedance_probabilities)
    assert np.array_equal(ref.exceedance_probabilities[i], s.exceedance_probabilities)
    assert np.array_equal(ref.exceedance_values[i], s.exceedance_values)
    assert np.array_equal(ref.exceedance_values[-streaming.TOP :], s.exceedance_values[-streaming.TOP :])
    assert s.exceedance_probabilities[0] == 1 - 1 / (n + 1)  # the smallest value is on the curve
    gaps = np.diff(np.log(s.exceedance_probabilities[: -streaming.TOP]))
    assert gaps.max() < 3 * math.log(n / streaming.TOP) / streaming.LOGSPACED  # log-spaced, no holes


def test_bins_that_must_be_split_again_still_select_exactly(monkeypatch):
    # Tiny bins and cap force several narrowing passes, including one-key (single value) bins.
    monkeypatch.setattr(streaming, "BINS", 4)
    monkeypatch.setattr(streaming, "CAP", 8)
    x = samples(20_000, seed=3)["ties"]
    f = np.sort(x[np.isfinite(x)])
    s = streamed_statistics(blocks_of(x, 999))
    for p in PERCENTILES:
        assert s.percentiles[p] == np.percentile(f, p)
        assert s.se_percentiles[p] == pytest.approx(full_mj(f, p / 100), rel=1e-12, abs=1e-14 * f.std())


@pytest.mark.parametrize("n", [0, 1, 2, 3, 10, 999, 1000, 1001, 2500])
def test_small_and_degenerate_samples_match_summarize(n):
    x = np.random.default_rng(n).normal(3.0, 1.0, n)
    for data in (x, np.full(n, 2.5)):  # a sample and a constant one
        s = streamed_statistics(blocks_of(data, 7))
        ref = summarize({"x": data})["x"]
        for a in ("n", "n_excluded", "min", "max", "p50", "p90", "p95", "p99"):
            assert _same(getattr(s, a), getattr(ref, a)), a
        for a in ("mean", "std", "se_mean", "se_p99"):
            assert _close(getattr(s, a), getattr(ref, a), 1e-12), a
        assert _close(s.gumbel.location, ref.gumbel.location, 1e-10)
        assert _close(s.gumbel.scale, ref.gumbel.scale, 1e-10)
        if n <= streaming.TOP:  # the whole curve
            assert np.array_equal(s.exceedance_values, ref.exceedance_values)
            assert np.array_equal(s.exceedance_probabilities, ref.exceedance_probabilities)


def test_the_document_keeps_summarize_keys_and_adds_the_tail_percentiles():
    x = samples(5_000)["normal"]
    doc = streamed_statistics(blocks_of(x, 1000)).as_dict()
    ref = summarize({"x": x})["x"].as_dict()
    assert set(ref) <= set(doc)
    assert {"p99_9", "p99_99", "se_p50", "se_p99_9", "se_p99_99"} <= set(doc)
    assert set(doc["exceedance"]) == {"values", "probabilities"}
    assert set(doc["gumbel"]["return_levels"]) == set(ref["gumbel"]["return_levels"])


def test_a_source_that_changes_between_passes_is_refused():
    calls = []

    def source():
        calls.append(1)
        return iter([np.arange(10.0 + len(calls))])

    with pytest.raises(RuntimeError, match="different values"):
        streamed_statistics(source)


def _same(a, b) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _close(a, b, rel) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=rel, abs=0)
