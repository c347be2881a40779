"""The streamed reduce step (archive.reduce, above STREAM_ABOVE realizations a case) against the
in-memory one on the same small study: the per-chunk Parquet table equal to ``results_table``,
every statistic of the tables document equal to ``summarize``'s (exact where exact), the same text."""

from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from study_support import small_study

from archive import reduce as reduce_module
from archive.execute import work
from archive.reduce import STREAM_ENV, collect, reduce, results_table, stored_tables, tables_of
from archive.settings import ArchiveSettings
from archive.store import Archive
from archive.submission import submit
from solver.study.spec import StudySpec
from solver.study.statistics import PERCENTILE_KEYS
from solver.study.tables import CaseData, CaseSummary, quantity_statistics, statistics_names, tables_document

EXACT = ("n", "n_excluded", "min", "max", *PERCENTILE_KEYS, "exceedance_thinned")
CLOSE = ("mean", "std", "se_mean", *("se_" + k for k in PERCENTILE_KEYS))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("streamed")
    archive = Archive.open(ArchiveSettings(data_dir=tmp / "data"))
    doc = small_study(realizations=13, chunk=5)  # 5 does not divide 13: a short last chunk
    profile = doc["base"]["profile"]
    doc["grid"].append({"name": "profile", "path": "profile", "values": [profile, dict(profile, vmax=0.03)]})
    spec = StudySpec.model_validate(doc)
    record, _ = submit(archive, spec, yaml.safe_dump(doc), base_dir=tmp)
    work(archive, study_id=record.id)
    yield archive, record.id
    archive.close()


@pytest.fixture(scope="module")
def both(study):
    """(in-memory results, its tables document, streamed results, Parquet path, its document)."""
    archive, study_id = study
    memory = collect(archive, study_id)
    memory_doc, memory_text = tables_of(memory)
    mp = pytest.MonkeyPatch()
    mp.setenv(STREAM_ENV, "0")
    mp.setattr(reduce_module, "ROW_GROUP_ROWS", 6)  # several row groups a case
    streamed, path = reduce(archive, study_id)
    mp.undo()
    doc, text, _ = stored_tables(archive, study_id)
    return memory, memory_doc, memory_text, streamed, path, doc, text


def test_the_chunked_parquet_table_equals_results_table(both):
    memory, _, _, _, path, _, _ = both
    table = pq.read_table(path)
    expected = results_table(memory)
    assert table.schema.equals(expected.schema)
    assert table.equals(expected)
    file = pq.ParquetFile(path)
    assert file.num_row_groups == 4 * 2  # 13 rows a case: 10 (two chunks ≥ 6) + 3
    for g in range(file.num_row_groups):  # no row group spans two cases
        assert len(set(file.read_row_group(g, columns=["case"]).column(0).to_pylist())) == 1


def test_every_statistic_matches_the_in_memory_document(both):
    _, memory_doc, _, _, _, doc, _ = both
    assert [c["realizations"] for c in doc["cases"]] == [c["realizations"] for c in memory_doc["cases"]]
    assert [c["diverged"] for c in doc["cases"]] == [c["diverged"] for c in memory_doc["cases"]]
    assert doc["outcome"] == memory_doc["outcome"]
    for mine, theirs in zip(doc["cases"], memory_doc["cases"], strict=True):
        assert sorted(mine["statistics"]) == sorted(theirs["statistics"])  # stored: canonical (sorted) JSON
        for name, ref in theirs["statistics"].items():
            st = mine["statistics"][name]
            assert set(ref) == set(st), name  # the same keys, small study or streamed
            for key in EXACT:
                assert st[key] == ref[key], (name, key)
            for key in CLOSE:
                assert _close(st[key], ref[key], 1e-12), (name, key)
            for key in ("location", "scale"):
                assert _close(st["gumbel"][key], ref["gumbel"][key], 1e-10), (name, key)
            assert st["exceedance"] == ref["exceedance"]  # 13 ≤ TOP: the whole curve
            assert st["p99_99"] is not None and st["se_p99_99"] is not None


def test_the_printed_tables_are_the_same(both):
    _, _, memory_text, _, _, _, text = both
    assert text == memory_text


def test_the_streamed_cases_load_their_arrays_on_demand(both):
    memory, _, _, streamed, _, _, _ = both
    for a, b in zip(streamed.cases, memory.cases, strict=True):
        assert isinstance(a.arrays, CaseSummary)
        assert a.realizations_done == b.realizations_done == 13
        assert set(a.arrays) == set(b.arrays)
        for name in ("peak_force", "status", "peak_accelerations"):
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name])
        # what the CLI prints from the reduce step's results: the stored document's cases
        again = tables_document([CaseData(a.index, a.parameters, a.arrays)], streamed.slippers, streamed.dof_names, "")
        assert again["cases"][0]["statistics"].keys() == a.arrays.statistics.keys()


def test_statistics_names_are_the_in_memory_quantities(both):
    memory, _, _, _, _, _, _ = both
    c = memory.cases[0]
    names = statistics_names(memory.slippers, memory.dof_names, c.arrays)
    assert names == list(
        quantity_statistics(CaseData(c.index, c.parameters, c.arrays), memory.slippers, memory.dof_names)
    )


def test_small_studies_are_not_streamed(study, monkeypatch):
    archive, study_id = study
    monkeypatch.delenv(STREAM_ENV, raising=False)
    results, _ = reduce(archive, study_id)
    assert all(isinstance(c.arrays, dict) for c in results.cases)


def _close(a, b, rel) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=rel, abs_tol=0) or a == b
