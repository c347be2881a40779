"""A study's reduce step: its finished runs collected per case and turned into tables.

``collect`` concatenates every succeeded chunk of a case in realization order; ``reduce`` writes
the per-realization Parquet table (``study-results``) and stores the summary tables (statistics,
Tables 2 and 3, the printed text) as the study's ``study-tables`` artifact. Everything is
content-addressed, so reducing the same runs again gives the same files. The Celery reduce task,
the CLI and the viewer's local runner reduce here; the API reads what it stored.

**Large studies** (more than ``STREAM_ABOVE`` realizations a case; ``SLEDYNE_REDUCE_STREAM_ABOVE``
overrides it) are reduced in memory independent of their size: the Parquet table is written chunk
by chunk (``ParquetWriter``, one row group per ``ROW_GROUP_ROWS`` rows of one case, the same
columns, rows and values as ``results_table``), and every statistic is computed exactly from that
file's columns read a row group at a time (``solver.study.streaming``). Their tables document
has the same keys plus P99.9, P99.99 and every percentile's standard error, and an exceedance
curve thinned to ≈ 2,000 points (``exceedance_thinned``); below the threshold nothing changes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from archive.identity import canonical_json, json_safe, parse_document
from archive.records import RunStatus, StudyRecord
from archive.store import Archive
from solver.study.spec import StudySpec

RESULTS_TABLE = "study-results"  # artifact kind of the per-realization Parquet table
TABLES = "study-tables"  # artifact kind of the summary tables (JSON document and printed text)
STREAM_ABOVE = 10_000  # realizations a case above which the reduce step streams (module docstring)
STREAM_ENV = "SLEDYNE_REDUCE_STREAM_ABOVE"
ROW_GROUP_ROWS = 32_768  # rows of one Parquet row group in a streamed table (≈ 16 MB of columns)


@dataclass
class CaseResults:
    index: int
    parameters: dict
    arrays: dict[str, np.ndarray]  # per realization, realizations in order
    realizations_done: int
    failed_runs: list[dict] = field(default_factory=list)


@dataclass
class StudyResults:
    study: StudyRecord
    spec: StudySpec
    cases: list[CaseResults]
    slippers: list[str]
    dof_names: list[str]
    units: str
    entropy: int


def load_spec(study: StudyRecord) -> StudySpec:
    return StudySpec.model_validate(parse_document(study.spec, study.spec_format))


def collect(archive: Archive, study_id: int) -> StudyResults:
    """Every finished chunk of the study, concatenated per case in realization order."""
    return _collected(archive, archive.get_study(study_id))


def _collected(archive: Archive, study: StudyRecord) -> StudyResults:
    results, chunks = _cases_and_chunks(archive, study)
    for case in results.cases:
        parts = [archive.arrays.get(digest) for _, digest, _ in chunks[case.index]]
        if parts:
            case.arrays = {n: np.concatenate([p[n] for p in parts]) for n in parts[0]}
            case.realizations_done = len(case.arrays["status"])
    return results


def results_table(results: StudyResults):
    """One row per (case, realization): the axis values and every per-realization quantity."""
    import pyarrow as pa

    columns: dict[str, list] = {"case": [], "realization": [], "spawn_key": [], "status": []}
    axis_names = sorted({k for c in results.cases for k in c.parameters})
    for name in axis_names:
        columns[f"param.{name}"] = []
    quantity_columns: dict[str, list] = {}
    for case in results.cases:
        a = case.arrays
        if not a:
            continue
        n = len(a["status"])
        columns["case"] += [case.index] * n
        columns["realization"] += a["realization"].tolist()
        columns["spawn_key"] += a["spawn_key"].tolist()
        columns["status"] += ["succeeded" if s == 0 else "diverged" for s in a["status"]]
        for name in axis_names:
            v = case.parameters.get(name)
            columns[f"param.{name}"] += [json.dumps(v) if isinstance(v, dict | list) else v] * n
        for col, values in per_realization_quantities(results, a).items():
            quantity_columns.setdefault(col, []).extend(values.tolist())
    return pa.table({**columns, **quantity_columns})


SPATIAL_COLUMNS = ("peak_vertical_force", "peak_vertical_time", "peak_lateral_force", "lateral_force_at_peak",
                   "peak_lateral_time")  # fmt: skip


def per_realization_quantities(results: StudyResults, a: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Named per-realization columns: peak force, time, strain energy, accelerations per slipper."""
    out = {}
    for s, slipper in enumerate(results.slippers):
        out[f"{slipper}.peak_force"] = a["peak_force"][:, s]
        out[f"{slipper}.peak_time"] = a["peak_time"][:, s]
        out[f"{slipper}.strain_energy"] = a["strain_energy"][:, s]
        for d, dof in enumerate(results.dof_names):
            out[f"{slipper}.{dof}dd"] = a["peak_accelerations"][:, s, d]
        out[f"{slipper}.impacts"] = a["impacts"][:, s].astype(float)
        out[f"{slipper}.contact_fraction"] = a["contact_fraction"][:, s]
        for extra in SPATIAL_COLUMNS:  # the 3-D ride's peaks by direction
            if extra in a:
                out[f"{slipper}.{extra}"] = a[extra][:, s]
    out["max_node_acceleration"] = a["max_node_acceleration"]
    return out


def reduce(archive: Archive, study_id: int) -> tuple[StudyResults, Path | None]:
    """Collect the study, write its per-realization Parquet table and store its summary tables
    (statistics, Tables 2/3, the printed text) as the study's ``study-tables`` artifact: the
    study's reduce step. Idempotent: the same runs give the same files."""
    study = archive.get_study(study_id)
    if streams(load_spec(study)):
        return reduce_streamed(archive, study)
    results = _collected(archive, study)
    mark_outcome(archive, results)  # before the tables: a job reads as finished once they exist
    path = None
    if any(c.arrays for c in results.cases):
        path = archive.write_parquet(study_id, results_table(results), kind=RESULTS_TABLE)
    store_tables(archive, results)
    return results, path


def streams(spec: StudySpec) -> bool:
    """Whether a study is reduced by streaming (more than STREAM_ABOVE realizations a case)."""
    return spec.realizations > int(os.environ.get(STREAM_ENV, STREAM_ABOVE))


def outcome(results: StudyResults) -> dict:
    """Realizations ridden, diverged and lost with failed runs: a study whose every ride diverged (or
    failed) has no result and is ``failed``; one with some diverged is ``partial`` (its statistics
    are over the rides that did not diverge), else ``succeeded``."""
    ridden = sum(c.realizations_done for c in results.cases)
    diverged = sum(_diverged(c.arrays) for c in results.cases if c.arrays)
    failed = len([f for c in results.cases for f in c.failed_runs])
    state = "failed" if ridden == diverged else "partial" if diverged or failed else "succeeded"
    return {"status": state, "realizations": ridden, "diverged": diverged, "failed_runs": failed}


def _diverged(arrays) -> int:
    from solver.study.tables import CaseSummary

    if isinstance(arrays, CaseSummary):
        return arrays.diverged
    return int(np.count_nonzero(arrays["status"] != 0))


def mark_outcome(archive: Archive, results: StudyResults) -> None:
    """A study whose runs all succeeded but whose every ride diverged is ``failed`` (with the counts
    as its error), never ``succeeded``: the study's row says so, so its job does too. Only a
    ``succeeded`` study is changed (a canceled, running or already failed one is left as it is), so
    the reduce step stays idempotent and a retried reduce finds nothing to do."""
    from sqlalchemy import select

    from archive.lifecycle import locked
    from archive.records import StudyStatus
    from archive.tables import Study

    counts = outcome(results)
    if counts["status"] != "failed" or results.study.status != StudyStatus.SUCCEEDED:
        return
    with archive._write() as s:
        study = s.scalars(locked(select(Study).where(Study.id == results.study.id), s)).one()
        if study.status == StudyStatus.SUCCEEDED.value:
            study.status = StudyStatus.FAILED.value
            study.error = {"diverged_realizations": counts["diverged"], "realizations": counts["realizations"]}
    results.study = archive.get_study(results.study.id)


def tables_of(results: StudyResults) -> tuple[dict, str]:
    """The study's summary tables as a JSON document (what ``sledyne study --json`` prints) and as
    the text ``sledyne study`` prints."""
    from solver.study.tables import CaseData, summary_tables, tables_document

    cases = [CaseData(c.index, c.parameters, c.arrays) for c in results.cases]
    doc = tables_document(cases, results.slippers, results.dof_names, results.units)
    doc.update(study=results.study.id, name=results.spec.name, entropy=results.entropy)
    doc["outcome"] = outcome(results)
    doc["failed_runs"] = [
        {"case": c.index, "realization": f["realization"], "error": f["error"]}
        for c in results.cases
        for f in c.failed_runs
    ]
    text = summary_tables(cases, results.slippers, results.dof_names, results.units, results.spec.tables)
    return doc, text


def store_tables(archive: Archive, results: StudyResults):
    """Archive the summary tables (UTF-8 bytes of the canonical JSON and of the text, in one HDF5 file:
    content-addressed like every other artifact, so an unchanged study keeps its file and its ETag)."""
    doc, text = tables_of(results)
    arrays = {
        "document_json": np.frombuffer(canonical_json(json_safe(doc, "tables")).encode(), dtype=np.uint8),
        "text": np.frombuffer(text.encode(), dtype=np.uint8),
    }
    return archive.attach_arrays(arrays, TABLES, study_id=results.study.id)


def stored_tables(archive: Archive, study_id: int):
    """(document, text, artifact) of the study's newest summary tables; None before its reduce step."""
    page = archive.list_artifacts(study_id=study_id, kind=TABLES, limit=1000)
    if not page.items:
        return None
    artifact = max(page.items, key=lambda a: a.id)
    arrays = archive.arrays.get(artifact.content_hash)
    doc = json.loads(arrays["document_json"].tobytes().decode())
    return doc, arrays["text"].tobytes().decode(), artifact


# ---------------------------------------------------------------- large studies, streamed


def reduce_streamed(archive: Archive, study: StudyRecord) -> tuple[StudyResults, Path | None]:
    """``reduce`` in memory independent of the study's size (module docstring): the counts from
    the runs' summaries, the Parquet table one chunk at a time, the statistics from its columns."""
    from solver.study.tables import CaseSummary

    results, chunks = _cases_and_chunks(archive, study)
    for case in results.cases:
        hashes = [h for _, h, _ in chunks[case.index]]
        if hashes:
            names = tuple(archive.arrays.names(hashes[0]))
            counts = [summary for _, _, summary in chunks[case.index]]
            case.arrays = CaseSummary(
                realizations=sum(c["realizations"] for c in counts),
                diverged=sum(c["diverged"] for c in counts),
                names=names,
                load=lambda name, hashes=hashes: np.concatenate([archive.arrays.read(h, name) for h in hashes]),
            )
            case.realizations_done = case.arrays.realizations
    mark_outcome(archive, results)  # before the tables: a job reads as finished once they exist
    path = None
    if any(chunks.values()):
        path, groups = write_results_streamed(archive, results, chunks)
        _streamed_statistics(results, path, groups)
    store_tables(archive, results)
    return results, path


def _cases_and_chunks(archive: Archive, study: StudyRecord) -> tuple[StudyResults, dict[int, list]]:
    """The study's cases (without arrays) and, per case, its succeeded chunks in realization order
    as (first realization, arrays hash, run summary)."""
    spec = load_spec(study)
    cases = {c.index: CaseResults(c.index, dict(c.parameters), {}, 0) for c in archive.list_cases(study.id)}
    chunks: dict[int, list] = {i: [] for i in cases}
    meta = entropy = None
    for member in archive.study_runs(study.id):
        run = member.run
        entropy = run.seed_entropy if entropy is None else entropy
        if run.status == RunStatus.SUCCEEDED and run.arrays_hash:
            chunks[member.case_index].append((member.realization, run.arrays_hash, run.summary))
            meta = meta or run.summary
        elif run.status == RunStatus.FAILED:
            cases[member.case_index].failed_runs.append({"realization": member.realization, "error": run.error})
    for parts in chunks.values():
        parts.sort(key=lambda p: p[0])
    meta = meta or {"slippers": [], "dof_names": [], "units": "in-lbf-s"}
    ordered = [cases[i] for i in sorted(cases)]
    return StudyResults(study, spec, ordered, meta["slippers"], meta["dof_names"], meta["units"], entropy), chunks


def write_results_streamed(
    archive: Archive, results: StudyResults, chunks: dict[int, list]
) -> tuple[Path, dict[int, list[int]]]:
    """``results_table`` written chunk by chunk with a ParquetWriter (row groups of at most about
    ROW_GROUP_ROWS rows, never spanning two cases), content-addressed and registered like
    ``Archive.write_parquet``. Returns the file and each case's row groups."""
    axis_names = sorted({k for c in results.cases for k in c.parameters})
    with_rows = [c for c in results.cases if chunks[c.index]]
    # One value per case infers the type that one value per row would (results_table's lists).
    types = {name: _arrow_type([_param_value(c, name) for c in with_rows]) for name in axis_names}

    def write(temp: Path) -> dict[int, list[int]]:
        groups: dict[int, list[int]] = {c.index: [] for c in results.cases}
        writer = _GroupWriter(temp)
        for case in with_rows:
            pending, rows = [], 0
            for _, digest, _ in chunks[case.index]:
                table = _chunk_table(results, case, archive.arrays.get(digest), axis_names, types)
                pending.append(table)
                rows += table.num_rows
                if rows >= ROW_GROUP_ROWS:
                    groups[case.index].append(writer.write(pending))
                    pending, rows = [], 0
            if pending:
                groups[case.index].append(writer.write(pending))
        writer.close()
        return groups

    return archive.write_parquet_with(results.study.id, write, kind=RESULTS_TABLE)


class _GroupWriter:
    """A ParquetWriter opened on the first table, each ``write`` one row group (counted)."""

    def __init__(self, path: Path):
        self.path, self.writer, self.groups = path, None, 0

    def write(self, tables: list) -> int:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.concat_tables(tables)
        if self.writer is None:
            self.writer = pq.ParquetWriter(self.path, table.schema, compression="zstd")
        self.writer.write_table(table, row_group_size=table.num_rows)
        self.groups += 1
        return self.groups - 1

    def close(self) -> None:
        self.writer.close()


def _chunk_table(results: StudyResults, case: CaseResults, a: dict, axis_names: list[str], types: dict):
    """One chunk's rows, column for column as ``results_table`` builds them."""
    import pyarrow as pa

    n = len(a["status"])
    columns = {
        "case": pa.array(np.full(n, case.index, dtype=np.int64)),
        "realization": pa.array(np.asarray(a["realization"]).astype(np.int64)),
        "spawn_key": pa.array(np.asarray(a["spawn_key"]).astype(np.int64)),
        "status": pa.array(np.where(a["status"] == 0, "succeeded", "diverged").astype(object), type=pa.string()),
    }
    for name in axis_names:
        columns[f"param.{name}"] = pa.array([_param_value(case, name)] * n, type=types[name])
    for col, values in per_realization_quantities(results, a).items():
        columns[col] = pa.array(np.asarray(values, dtype=np.float64))
    return pa.table(columns)


def _param_value(case: CaseResults, name: str):
    v = case.parameters.get(name)
    return json.dumps(v) if isinstance(v, dict | list) else v


def _arrow_type(values: list):
    import pyarrow as pa

    return pa.array(values).type


def _streamed_statistics(results: StudyResults, path: Path, groups: dict[int, list[int]]) -> None:
    """Each case's statistics, every quantity from its Parquet column read one row group at a time."""
    import pyarrow.parquet as pq

    from solver.study.streaming import streamed_statistics
    from solver.study.tables import statistics_names

    file = pq.ParquetFile(path)
    for case in results.cases:
        if not groups.get(case.index):
            continue
        names = statistics_names(results.slippers, results.dof_names, case.arrays.names)

        def column(name: str, rows=groups[case.index]):
            return lambda: (file.read_row_group(g, columns=[name]).column(0).to_numpy() for g in rows)

        case.arrays.statistics.update({name: streamed_statistics(column(name)) for name in names})
