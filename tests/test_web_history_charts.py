"""A time chart drawn from a full-rate history: few rows, every extreme at its own time, peaks on the line."""

from __future__ import annotations

import numpy as np

from web import charts
from web.history_charts import CHART_ROWS, thinned


def _chart(n: int = 48031, seed: int = 5):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 4.2e-5
    forces = np.cumsum(rng.standard_normal((3, n)), axis=1) + 50.0 * (rng.random((3, n)) > 0.9995)  # impacts
    peaks = [int(np.argmax(np.abs(f))) for f in forces]
    series = [charts.x_series("t [s]")]
    series += [charts.marked(charts.line(f"F{j}", "#000000"), [k]) for j, k in enumerate(peaks)]
    return [t, *forces], series, peaks


def test_a_long_history_is_drawn_from_its_extremes_at_their_own_times():
    data, series, peaks = _chart()
    drawn, marked = thinned(data, series)
    t = drawn[0]
    assert len(t) <= CHART_ROWS + 2 < len(data[0])
    at = np.searchsorted(data[0], t)
    np.testing.assert_array_equal(data[0][at], t)  # whole rows of the history
    for j in range(1, 4):
        np.testing.assert_array_equal(drawn[j], data[j][at])
        assert drawn[j].max() == data[j].max() and drawn[j].min() == data[j].min()
        (i,) = marked[j]["points"]["filter"]
        assert t[i] == data[0][peaks[j - 1]] and drawn[j][i] == data[j][peaks[j - 1]]


def test_the_window_a_chart_opens_on_keeps_every_step():
    data, series, _ = _chart()
    window = (0.5, 0.6)
    drawn, _ = thinned(data, series, x_range=window)
    inside = (data[0] >= window[0]) & (data[0] <= window[1])
    np.testing.assert_array_equal(drawn[0][(drawn[0] >= window[0]) & (drawn[0] <= window[1])], data[0][inside])


def test_a_short_history_is_drawn_whole():
    data, series, _ = _chart(n=1000)
    drawn, marked = thinned(data, series)
    assert drawn is data and marked is series
