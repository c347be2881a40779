"""Study summary tables: one row per (case, realization), typed columns, Parquet readable by pyarrow."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy import bindparam, update

from archive import RunKey
from archive.store import PARQUET_MEDIA_TYPE
from archive.summary_table import FIXED_SCHEMA, TableRow, build_study_table
from archive.tables import Run

# The columns every study table starts with, as the module documents them (its FIXED_SCHEMA).
FIXED = [(f.name, f.type) for f in FIXED_SCHEMA]


def thesis_like_study(archive, n_realizations=3):
    cases = [{"k": {"F": 4.8e5 * m, "A": 4.8e5 * m}, "gap": 0.125, "profile": "sledyne"} for m in (1, 2, 4)]
    runs = [
        RunKey(c, r, {"ride": {"case": c}}, seed_entropy=2**120 + 1, spawn_key=(c, r))
        for c in range(3)
        for r in range(n_realizations)
    ]
    return archive.create_study({"name": "thesis"}, cases, runs)


def summary_of(run_id):
    return {
        "slippers": {"F1": {"peak": 1000.0 + run_id, "t_peak": 0.5}, "A1": {"peak": 900.0 + run_id, "t_peak": 0.7}},
        "accel_at_peak": [1.0, 2.0, run_id],  # z̈, θ̈, q̈1 (one int among floats: still a float list)
        "strain_energy": 12.5 if run_id % 2 else np.nan,  # NaN (a diverged quantity) → null
        "steps": 48000,
        "converged": bool(run_id % 2),
        "integrator": "sledyne",
    }


def test_the_study_table_has_one_typed_row_per_study_run(archive):
    study = thesis_like_study(archive)
    for _ in range(5):  # 5 of 9 done; one failed; the rest pending
        run = archive.claim_next("w1", study_id=study.id)
        archive.complete_run(run.id, summary_of(run.id), {"z": np.zeros(10)})
    failed = archive.claim_next("w1", study_id=study.id)
    archive.fail_run(failed.id, {"title": "diverged", "detail": "at t = 1.2 s"})

    table = archive.study_table(study.id)
    assert table.num_rows == 9
    assert [(f.name, f.type) for f in table.schema][: len(FIXED)] == FIXED
    extra = {f.name: f.type for f in table.schema if f.name not in dict(FIXED)}
    assert list(extra) == sorted(extra)  # the same order whichever database kept the JSON
    assert extra == {
        "case.k.F": pa.float64(),
        "case.k.A": pa.float64(),
        "case.gap": pa.float64(),
        "case.profile": pa.string(),
        "summary.slippers.F1.peak": pa.float64(),
        "summary.slippers.F1.t_peak": pa.float64(),
        "summary.slippers.A1.peak": pa.float64(),
        "summary.slippers.A1.t_peak": pa.float64(),
        "summary.accel_at_peak": pa.list_(pa.float64()),
        "summary.strain_energy": pa.float64(),
        "summary.steps": pa.int64(),
        "summary.converged": pa.bool_(),
        "summary.integrator": pa.string(),
    }
    rows = table.to_pylist()
    assert [(r["case_index"], r["realization"]) for r in rows] == [(c, r) for c in range(3) for r in range(3)]
    by_status = {}
    for r in rows:
        by_status.setdefault(r["status"], []).append(r)
    assert {k: len(v) for k, v in by_status.items()} == {"succeeded": 5, "failed": 1, "queued": 3}
    done = by_status["succeeded"][0]
    assert done["summary.slippers.F1.peak"] == 1000.0 + done["run_id"]
    assert done["seed_entropy"] == str(2**120 + 1)
    assert done["spawn_key"] == [done["case_index"], done["realization"]]
    assert done["duration_s"] >= 0
    assert done["arrays_hash"] is not None
    assert [r["summary.strain_energy"] is None for r in by_status["succeeded"]] == [
        r["run_id"] % 2 == 0 for r in by_status["succeeded"]
    ]
    pending = by_status["queued"][0]
    assert pending["summary.slippers.F1.peak"] is None
    assert pending["started_at"] is None
    assert '"diverged"' in by_status["failed"][0]["error"]
    assert rows[4]["case.k.F"] == 9.6e5


def test_write_parquet_is_readable_and_content_addressed(archive):
    study = thesis_like_study(archive)
    while (run := archive.claim_next("w", study_id=study.id)) is not None:
        archive.complete_run(run.id, summary_of(run.id))
    path = archive.write_parquet(study.id)
    assert path.parent.parent == archive.table_dir
    assert path.suffix == ".parquet"
    back = pq.read_table(path)
    assert back.equals(archive.study_table(study.id))
    assert back.schema.field("summary.steps").type == pa.int64()
    assert pq.ParquetFile(path).metadata.num_rows == 9
    assert archive.write_parquet(study.id) == path  # unchanged content: the same file, one artifact
    [artifact] = archive.list_artifacts(study_id=study.id).items
    assert (artifact.kind, artifact.media_type) == ("study-table", PARQUET_MEDIA_TYPE)
    assert archive.artifact_path(artifact) == path
    assert artifact.size == path.stat().st_size


def test_mixed_and_odd_values_fall_back_to_json_text():
    def row(i, summary, parameters=None):
        return TableRow(1, 0, i, i, "h", "succeeded", 1, None, None, [], None, None, None, None, parameters, summary)

    table = build_study_table(
        [
            row(0, {"mixed": 1, "nested_list": [[1, 2]], "big": 2**70, "empty": {}, "ints": [1, 2]}, {"x": 1}),
            row(1, {"mixed": "one", "nested_list": [[3]], "big": 1, "empty": {}, "ints": [3]}, {"x": 2.5}),
            row(2, None, None),
        ]
    )
    types = {f.name: f.type for f in table.schema}
    assert types["summary.mixed"] == pa.string()
    assert types["summary.nested_list"] == pa.string()
    assert types["summary.big"] == pa.string()  # beyond int64: exact as JSON text
    assert types["summary.ints"] == pa.list_(pa.int64())
    assert types["case.x"] == pa.float64()
    assert table.column("summary.mixed").to_pylist() == ["1", '"one"', None]
    assert table.column("summary.big").to_pylist() == [str(2**70), "1", None]


def test_parquet_of_a_study_of_6000_runs(archive):
    """6 cases × 1000 realizations with 40 summary quantities each: the table and its Parquet file.
    Measured on the 2-core workplace: about 1 s on SQLite (reading 6000 JSON summaries dominates)."""
    cases = [{"case": c} for c in range(6)]
    keys = [RunKey(c, r, {"ride": {"c": c}}, seed_entropy=1, spawn_key=(c, r)) for c in range(6) for r in range(1000)]
    study = archive.create_study({"large": True}, cases, keys)
    rng = np.random.default_rng(0)
    values = rng.gumbel(5e4, 3e3, (6000, 40))
    with archive.engine.begin() as c:  # bulk-complete directly: this test times the table, not the runs
        c.execute(
            update(Run).where(Run.id == bindparam("rid")).values(status="succeeded", summary=bindparam("s")),
            [
                {"rid": m.run.id, "s": {f"q{k}": v for k, v in enumerate(values[i].tolist())}}
                for i, m in enumerate(archive.study_runs(study.id))
            ],
        )
    path = archive.write_parquet(study.id)
    assert pq.ParquetFile(path).metadata.num_rows == 6000
    assert pq.read_schema(path).field("summary.q39").type == pa.float64()
