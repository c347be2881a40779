"""Studies through the archive: one study per spec, resume after interruption with the same
numbers, failed runs recorded with why, and the CLI's tables."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from study_support import small_study

from archive.execute import execute, work, worker_name
from archive.records import RunStatus
from archive.reduce import collect, reduce
from archive.settings import ArchiveSettings
from archive.store import Archive
from archive.submission import submit
from solver.study.spec import StudySpec


@pytest.fixture
def archive(tmp_path):
    a = Archive.open(ArchiveSettings(data_dir=tmp_path / "data"))
    yield a
    a.close()


def submit_small(archive, tmp_path, **kw):
    doc = small_study(**kw)
    text = yaml.safe_dump(doc)
    return submit(archive, StudySpec.model_validate(doc), text, base_dir=tmp_path)


def test_the_same_spec_is_one_study_and_models_are_stored_by_content(archive, tmp_path):
    first, plan1 = submit_small(archive, tmp_path)
    again, plan2 = submit_small(archive, tmp_path)
    assert first.id == again.id
    assert plan1.entropy == plan2.entropy
    assert len(archive.list_models().items) == 1
    ride = json.loads(archive.study_runs(first.id)[0].run.inputs["ride"])
    assert ride["model"].startswith("archive:")
    assert len(ride["model"]) == len("archive:") + 64


def test_an_interrupted_study_resumes_to_the_same_numbers(archive, tmp_path):
    study, _ = submit_small(archive, tmp_path)
    runs = archive.study_runs(study.id)
    # Half the work, then "crash": one run left claimed but never finished.
    for member in runs[:2]:
        archive.claim_run(member.run.id, "w")
        execute(archive, member.run.id, "w")
    archive.claim_run(runs[2].run.id, "dead-worker")
    assert len(archive.pending_runs(study.id)) == 2
    requeued = archive.reap_stale(0.0, max_attempts=3).requeued
    assert runs[2].run.id in requeued
    work(archive, study_id=study.id, worker=worker_name())
    resumed = collect(archive, study.id)
    # An undisturbed run of the same spec in a fresh archive.
    fresh = Archive.open(ArchiveSettings(data_dir=tmp_path / "fresh"))
    s2, _ = submit_small(fresh, tmp_path)
    work(fresh, study_id=s2.id)
    undisturbed = collect(fresh, s2.id)
    fresh.close()
    for a, b in zip(resumed.cases, undisturbed.cases, strict=True):
        for name in ("peak_force", "strain_energy", "peak_accelerations"):
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
        assert a.arrays["realization"].tolist() == [0, 1, 2, 3]


def test_a_run_that_cannot_run_is_failed_with_the_reason(archive, tmp_path):
    doc = small_study()
    doc["base"]["slippers"]["grids"]["F1"] = 99999  # not a grid of the model
    study, _ = submit(archive, StudySpec.model_validate(doc), yaml.safe_dump(doc), base_dir=tmp_path)
    work(archive, study_id=study.id)
    failed = archive.study_runs(study.id, status=RunStatus.FAILED)
    assert failed
    assert "grid 99999" in failed[0].run.error["message"]


def test_reduce_writes_a_per_realization_parquet_table(archive, tmp_path):
    import pyarrow.parquet as pq

    study, _ = submit_small(archive, tmp_path)
    work(archive, study_id=study.id)
    _, path = reduce(archive, study.id)
    table = pq.read_table(path)
    assert table.num_rows == 2 * 4
    assert {"case", "realization", "param.k", "F1.peak_force", "A2.strain_energy", "F1.q1dd"} <= set(table.column_names)
    assert table.column("param.k").to_pylist() == [4.8e5] * 4 + [1.92e6] * 4


def test_cli_study_json_and_thesis_tables(tmp_path):
    doc = small_study(realizations=1, chunk=1)
    doc["grid"].append(
        {
            "name": "profile",
            "path": "profile",
            "values": [{"kind": "sledyne", "vmax": 0.1}, {"kind": "montecarlo", "vmax": 0.1}],
        }
    )
    doc["tables"] = "thesis"
    spec = tmp_path / "study.yaml"
    spec.write_text(yaml.safe_dump(doc))
    cmd = [
        sys.executable,
        "-m",
        "cli",
        "study",
        str(spec),
        "--out",
        str(tmp_path / "data"),
        "--workers",
        "0",
        "--quiet",
    ]
    text = subprocess.run(cmd, capture_output=True, text=True)
    assert text.returncode == 0, text.stderr
    for heading in (
        "TABLE 2a. RESULTS OF ORIGINAL SLEDYNE PROFILE",
        "TABLE 2b. RESULTS OF MONTE CARLO PROFILE",
        "TABLE 3a.",
        "TABLE 3b.",
    ):
        assert heading in text.stdout
    out = json.loads(subprocess.run([*cmd, "--json"], capture_output=True, text=True).stdout)
    assert len(out["cases"]) == 4
    assert out["cases"][0]["realizations"] == 1
    assert set(out["cases"][0]["table3"]) == {"F1", "F2", "A1", "A2"}


def _cli_study(doc: dict, tmp_path, name: str, workers: str):
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = tmp_path / name
    cmd = [sys.executable, "-m", "cli", "study", str(spec), "--out", str(out), "--workers", workers, "--quiet"]
    return subprocess.run([*cmd, "--json"], capture_output=True, text=True), out


def test_cli_worker_processes_ride_what_one_process_rides_each_chunk_once(tmp_path):
    """``sledyne study`` executes its chunks in worker processes forked from it (threads of it off
    Linux): the same arrays as in the calling process (--workers 0), every chunk claimed once under a
    worker's own name, and a case that cannot run failed with its reason (exit 1)."""
    from cli.study import FORK_WORKERS

    doc = small_study(realizations=4, chunk=1)  # 2 cases × 4 chunks for 3 workers
    threaded, out_threads = _cli_study(doc, tmp_path, "threads", "3")
    alone, out_alone = _cli_study(doc, tmp_path, "alone", "0")
    assert threaded.returncode == alone.returncode == 0, threaded.stderr + alone.stderr
    results, runs = [], []
    for out in (out_threads, out_alone):
        with Archive.open(ArchiveSettings(data_dir=out)) as a:
            study = a.list_studies().items[-1]
            runs.append([m.run for m in a.study_runs(study.id)])
            results.append(collect(a, study.id))
    for done in runs:
        assert len(done) == 8 and all(r.status == RunStatus.SUCCEEDED and r.attempt == 1 for r in done)
    # host:pid for each of up to 3 forked processes; host:pid.i for threads 0, 1 and 2 of one process
    # (which of them took a chunk is the scheduler's)
    names = {r.worker.rpartition(":")[2] for r in runs[0]}
    if FORK_WORKERS:
        assert 1 <= len(names) <= 3 and all(n.isdigit() for n in names)
    else:
        assert len({n.partition(".")[0] for n in names}) == 1 and {n.partition(".")[2] for n in names} <= {
            "0",
            "1",
            "2",
        }
    for a, b in zip(*(r.cases for r in results), strict=True):
        for name in ("peak_force", "strain_energy", "peak_accelerations", "realization"):
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)

    bad = small_study(realizations=2, chunk=1)
    bad["base"]["slippers"]["grids"]["F1"] = 99999  # not a grid of the model
    failed, out = _cli_study(bad, tmp_path, "bad", "2")
    assert failed.returncode == 1, failed.stderr
    with Archive.open(ArchiveSettings(data_dir=out)) as a:
        runs = [m.run for m in a.study_runs(a.list_studies().items[-1].id)]
    assert runs and all(r.status == RunStatus.FAILED and "grid 99999" in r.error["message"] for r in runs)


@pytest.mark.parametrize("grid", [61, 99999], ids=["rides", "fails"])
def test_the_cli_warm_up_turns_collection_back_on_and_freezes_what_it_loaded(tmp_path, grid, monkeypatch):
    """``sledyne study``'s warm-up turns the garbage collector off while it loads what lives as long
    as the process, then freezes that and turns collection on again, whether its ride succeeds or the
    spec cannot ride (the workers report that error on the real chunk)."""
    import gc
    import threading

    import solver.study.ensemble
    from cli.study import _start_warm_up

    doc = small_study(realizations=2)
    doc["base"]["slippers"]["grids"]["F1"] = grid
    frozen = gc.get_freeze_count()
    riding, go_on = threading.Event(), threading.Event()
    ride = solver.study.ensemble.run_chunk

    def held_ride(*args, **kwargs):  # the warm-up's ride, held until the collector has been looked at
        riding.set()
        go_on.wait(30)
        return ride(*args, **kwargs)

    monkeypatch.setattr(solver.study.ensemble, "run_chunk", held_ride)
    thread = _start_warm_up(StudySpec.model_validate(doc), tmp_path)
    try:
        assert riding.wait(30)
        assert not gc.isenabled()  # off while the warm-up loads
    finally:
        go_on.set()
        thread.join()
    assert gc.isenabled()
    assert gc.get_freeze_count() > frozen
    gc.unfreeze()  # this test process is not a study's: leave its collector as it was


def test_worker_threads_ride_what_one_thread_rides_each_chunk_once(archive, tmp_path):
    """The workers off Linux, threads of one process (``cli.study._work_in_threads``): the same arrays
    as one thread alone, every chunk claimed once, under the names host:pid.0 … .2."""
    from cli.study import _work_in_threads

    study, _ = submit_small(archive, tmp_path, realizations=4, chunk=1)
    _work_in_threads(archive, study.id, 3, lambda: None)
    alone = Archive.open(ArchiveSettings(data_dir=tmp_path / "alone"))
    try:
        other, _ = submit_small(alone, tmp_path, realizations=4, chunk=1)
        work(alone, study_id=other.id)
        runs = [m.run for m in archive.study_runs(study.id)]
        assert len(runs) == 8 and all(r.status == RunStatus.SUCCEEDED and r.attempt == 1 for r in runs)
        assert {r.worker.rpartition(".")[2] for r in runs} <= {"0", "1", "2"}
        for a, b in zip(collect(archive, study.id).cases, collect(alone, other.id).cases, strict=True):
            for name in ("peak_force", "strain_energy", "peak_accelerations", "realization"):
                np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    finally:
        alone.close()
