"""Table 1 as shipped data, and the reconstructed 430-point set (thesis §IV)."""

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from solver.rail import reconstruct
from solver.rail.table1 import assumed_vmax, chi_square, segment_lengths, table1, table1_data

# The thesis's text (§IV), typed here from the thesis, not from the code's data file.
THESIS_SEGMENTS = (41, 61, 48, 40, 44, 36, 31, 21, 63, 45)


def test_table1_counts_and_intervals():
    h = table1()
    assert len(h.freq) == 18
    assert h.total == 430
    assert np.all(h.high[:-1] == h.low[1:])  # contiguous, left-closed intervals
    assert h.low[0] == -1.0
    assert h.high[-1] == 0.75
    assert np.all((h.val >= h.low) & (h.val <= h.high))
    assert "Tischler" in table1_data()["source"]


def test_table1_freq_reproduces_the_printed_pmf_and_cdf_columns():
    # The printed columns are FREQ/430 and its running sum rounded to 2 decimals: a check of the
    # transcribed counts against two other columns of the same table.
    d = table1_data()
    h = table1()
    assert np.all(np.abs(h.pmf - np.array(d["printed_pmf"])) <= 0.005 + 1e-12)
    assert np.all(np.abs(h.cdf - np.array(d["printed_cdf"])) <= 0.005 + 1e-12)
    assert h.cdf[-1] == 1.0


def test_table1_agrees_with_the_thesis_tables_transcription():
    """solver/data/table1.json (what the rails use) against the separate transcription of all the
    thesis's surviving tables (solver/data/thesis_tables.json, what docs/thesis-comparison.md uses)."""
    path = Path(__file__).resolve().parents[1] / "solver" / "data" / "thesis_tables.json"
    t = json.loads(path.read_text())["table1_rail_roughness_histogram"]
    h = table1()
    assert t["freq"] == h.freq.tolist()
    assert t["val"] == h.val.tolist()
    assert t["segment_lengths"] == list(segment_lengths())


def test_segment_lengths_are_the_thesis_ones():
    assert segment_lengths() == THESIS_SEGMENTS
    assert sum(THESIS_SEGMENTS) == 430


def test_interval_index_edges():
    h = table1()
    assert h.interval_index(-1.0) == 0
    assert h.interval_index(-0.95) == 1  # left-closed
    assert h.interval_index(0.0) == 10
    assert h.interval_index(0.7499) == 17
    assert h.interval_index(0.75) == -1
    assert h.interval_index(-1.01) == -1


def test_chi_square_matches_scipy():
    counts = np.array(table1().freq) * 3 + np.arange(18) % 3
    stat, dof, p = chi_square(counts)
    ref = stats.chisquare(counts, counts.sum() * table1().pmf)
    assert dof == 17
    assert stat == pytest.approx(ref.statistic)
    assert p == pytest.approx(ref.pvalue)


def test_assumed_vmax_is_converted_explicitly():
    assert assumed_vmax("in-lbf-s") == pytest.approx(0.1)
    assert assumed_vmax("m-N-s") == pytest.approx(0.00254)
    assert assumed_vmax("mm-N-s") == pytest.approx(2.54)


def test_the_thesis_examples_ride_the_inferred_vmax_and_say_so():
    """Every profile of the thesis examples has THESIS_VMAX_INCHES (the calibration's estimate, inside
    its own interval) and its source, which the rides' notes then carry."""
    import yaml

    from solver.rail.table1 import THESIS_VMAX_INCHES, THESIS_VMAX_INTERVAL_INCHES, THESIS_VMAX_SOURCE

    lo, hi = THESIS_VMAX_INTERVAL_INCHES
    assert lo <= THESIS_VMAX_INCHES <= hi
    examples = Path(__file__).resolve().parents[1] / "examples"
    ride = yaml.safe_load((examples / "thesis_baseline_ride.yaml").read_text())
    profiles = [ride["profile"]]
    for name in ("thesis_study.yaml", "thesis_ensemble.yaml"):
        study = yaml.safe_load((examples / name).read_text())
        profiles += [study["base"]["profile"], *next(a["values"] for a in study["grid"] if a["path"] == "profile")]
    assert len(profiles) == 7
    for p in profiles:
        assert (p["vmax"], p["vmax_source"]) == (THESIS_VMAX_INCHES, THESIS_VMAX_SOURCE)


# --- the reconstruction ---------------------------------------------------------------------


def test_reconstructed_counts_equal_table1_exactly():
    m = reconstruct.load_reconstructed()
    assert table1().counts(m.values).tolist() == table1().freq.tolist()
    assert m.values.size == 430


def test_reconstructed_segments_lengths_and_starts():
    m = reconstruct.load_reconstructed()
    assert m.lengths == THESIS_SEGMENTS
    assert all(s[0] == 0.0 for s in m.segments)
    # Normalized by V_max = max |V_i|: inside [-1, 1] with the extreme at -1 exactly.
    assert m.values.min() == -1.0
    assert np.abs(m.values).max() == 1.0


def test_reconstructed_is_labelled_a_reconstruction():
    doc = json.loads(resources.files("solver").joinpath(reconstruct.DATA_FILE).read_text())
    assert "RECONSTRUCTION" in doc["RECONSTRUCTION"]
    assert "NOT the Holloman measurements" in doc["warning"]
    assert doc["method"]["seed"]["entropy"] == reconstruct.RECONSTRUCTION_SEED
    m = reconstruct.load_reconstructed()
    assert any("RECONSTRUCTED" in n for n in m.notes)


def test_reconstructed_file_is_what_the_generator_makes():
    text = resources.files("solver").joinpath(reconstruct.DATA_FILE).read_text(encoding="utf-8")
    assert reconstruct.render(reconstruct.document()) == text


def test_reconstruction_is_spatially_correlated_not_white_noise():
    # White noise would give a lag-1 correlation of 0 ± 1/sqrt(420) ≈ 0.05; the AR(1) ordering
    # (rho = 0.9) must survive the rank mapping clearly.
    r = reconstruct.lag1_autocorrelation(list(reconstruct.load_reconstructed().segments))
    assert r > 0.7


def test_reconstruction_depends_on_its_seed_but_keeps_the_histogram():
    other = reconstruct.reconstruct(seed=7)
    values = np.concatenate(other)
    assert table1().counts(values).tolist() == table1().freq.tolist()
    assert not np.array_equal(values, reconstruct.load_reconstructed().values)


def test_reconstruct_check_command(capsys):
    assert reconstruct.main(["--check"]) == 0
    assert "up to date" in capsys.readouterr().out
