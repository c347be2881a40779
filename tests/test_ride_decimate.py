"""Histories keep their peaks: min–max decimation against its definition and against the ride's peaks.

- ``envelope`` on random columns: every column's bucket minima and maxima, in the order they
  occurred, computed here bucket by bucket with a plain loop; its row count ``rows_after``;
  ``every_for`` the smallest bucket within a row budget.
- ``extreme_rows``: whole rows at each column's bucket extremes (checked by the same loop).
- The thesis baseline ride written with ``history.every: 10``: its largest |F| per slipper is the
  ride's peak bit for bit (the same history sampled at every 10th step misses it: the defect), and
  the 3-D ride's per-slipper vertical, lateral and resultant columns likewise.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli.main import main
from solver.ride.decimate import envelope, every_for, extreme_rows, rows_after
from solver.ride.formulation import run

ROOT = Path(__file__).resolve().parents[1]


def _buckets(n: int, every: int) -> list[range]:
    out, start = [range(0, 1)], 1
    while start < n:
        out.append(range(start, min(start + every, n)))
        start += every
    return out


@pytest.mark.parametrize("n, every", [(1, 10), (2, 10), (3, 10), (101, 10), (107, 10), (102, 10), (50, 1), (9, 7)])
def test_envelope_is_each_buckets_extremes_in_order(n, every):
    rng = np.random.default_rng(n * 31 + every)
    table = rng.standard_normal((n, 4))
    table[:, 0] = np.arange(n) * 0.1  # a time column
    out = envelope(table, every)
    assert len(out) == rows_after(n, every)
    if every == 1 or n <= 2:
        np.testing.assert_array_equal(out, table)
        return
    rows = []
    for b in _buckets(n, every):
        chunk = table[b.start : b.stop]
        if len(chunk) == 1:
            rows.append(chunk[0])
            continue
        lo, hi = chunk.argmin(axis=0), chunk.argmax(axis=0)
        first = np.where(lo <= hi, chunk.min(axis=0), chunk.max(axis=0))
        second = np.where(lo <= hi, chunk.max(axis=0), chunk.min(axis=0))
        rows += [first, second]
    np.testing.assert_array_equal(out, np.array(rows))
    np.testing.assert_array_equal(out.max(axis=0), table.max(axis=0))
    np.testing.assert_array_equal(out.min(axis=0), table.min(axis=0))
    assert np.all(np.diff(out[:, 0]) > 0)  # a monotonic column stays one: its buckets' first and last


@pytest.mark.parametrize("n, budget", [(48031, 4000), (48031, 3), (1000, 1000), (1001, 1000), (10, 5)])
def test_every_for_is_the_smallest_bucket_within_the_budget(n, budget):
    every = every_for(n, budget)
    assert rows_after(n, every) <= budget
    if every > 1:
        assert rows_after(n, every - 1) > budget


def test_extreme_rows_are_whole_rows_at_each_columns_bucket_extremes():
    rng = np.random.default_rng(3)
    table = rng.standard_normal((203, 3))
    rows = extreme_rows(table, 10)
    expected = {0, 202}
    for b in _buckets(203, 10)[1:]:
        chunk = table[b.start : b.stop]
        expected |= {b.start + int(i) for i in chunk.argmin(axis=0)} | {b.start + int(i) for i in chunk.argmax(axis=0)}
    assert set(rows.tolist()) == expected
    np.testing.assert_array_equal(table[rows].max(axis=0), table.max(axis=0))


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return [h.split(" [")[0] for h in rows[0]], np.array(rows[1:], dtype=float)


def test_the_thesis_baseline_history_keeps_every_peak(tmp_path, capsys):
    spec = yaml.safe_load((ROOT / "examples" / "thesis_baseline_ride.yaml").read_text())
    spec["model"] = str(ROOT / "examples" / spec["model"])
    spec["history"] = {"every": 10}
    path = tmp_path / "ride.yaml"
    path.write_text(yaml.safe_dump(spec))
    assert main(["ride", str(path), "--json", "--history", str(tmp_path / "h.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    names, table = _read_csv(tmp_path / "h.csv")
    assert summary["history"]["every"] == 10 and summary["history"]["rows"] == len(table)
    assert len(table) == rows_after(summary["integrator"]["n_steps"] + 1, 10)
    for peak in summary["slippers"]:
        column = table[:, names.index(f"{peak['slipper']}_force")]
        assert np.abs(column).max() == peak["peak_force"]  # bit for bit (the CSV holds exact reprs)
        assert np.isin(peak["force_at_peak"], column)
    # The defect this replaces: the same ride sampled at every 10th step misses its impacts' peaks.
    _, result = run(spec, tmp_path)
    sampled = np.abs(result.history.total[::10]).max(axis=0)
    peaks = np.array([p["peak_force"] for p in summary["slippers"]])
    assert np.all(np.abs(result.history.total).max(axis=0) == peaks)
    assert np.min(sampled / peaks) < 0.95


def test_a_3d_history_keeps_every_slippers_peaks():
    from solver.fe.io import load_model
    from solver.rail.profile import RailProfile
    from solver.ride.spatial.results import history_columns, history_table
    from solver.ride.spatial.ride import PEAK_KINDS, ride
    from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system

    grids = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 80.0, 4.8e5, 0.125, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in grids.items()
    ]  # the 8-mode sled of the other 3-D tests: one compiled kernel serves them all
    sled = build_spatial_system(load_model(ROOT / "examples" / "mx_forebody_a.bdf"), laws, n_modes=8)
    rng = np.random.default_rng(11)
    rows = [*np.cumsum(0.02 * rng.standard_normal((2, 300)), axis=1), *(0.2 * rng.standard_normal((2, 300)))]
    tracks = ("right", "left", "right.alignment", "left.alignment")
    profile = RailProfile("measured", 10.0, np.array([rows]), tracks)
    ens, hist = ride(sled, profile, velocity=24000.0, duration=0.05, history_every=1)
    names = [h.split(" [")[0] for h in history_columns(sled)]
    table = envelope(history_table(sled, hist), 10)
    assert ens.peak_force("lateral").max() > 0  # the alignment does load the side faces
    for s, name in enumerate(ens.slipper_names):
        for k, kind in enumerate(PEAK_KINDS):
            column = table[:, names.index(f"{name}_{kind}")]
            assert np.abs(column).max() == ens.peak[0, s, k, 0], (name, kind)  # bit for bit
