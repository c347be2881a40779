"""Several processes on one archive: SIGKILL mid-write leaves nothing half-written, claims are exclusive.

Writers are real processes (``tests/archive_worker.py``) on the same SQLite file or PostgreSQL schema.
A crash is made exact with the archive's pause hook: ``SLEDYNE_ARCHIVE_PAUSE_AT=<point>`` stops the
writer there, the test waits for its marker file and kills it with SIGKILL — no cleanup handler runs.
"""

import os
import signal
import time

import pytest
from archive_backends import start_worker, study_of
from archive_worker import result_of
from sqlalchemy import func, select

from archive import RunStatus, StudyStatus
from archive.arrays import PAUSE_ENV, PAUSE_MARKER_ENV, arrays_hash
from archive.tables import Artifact


def kill_at(settings, point, run_id, tmp_path):
    """Start a worker completing ``run_id``, let it reach ``point``, SIGKILL it."""
    marker = tmp_path / f"paused-{point}"
    proc = start_worker(settings, "complete", str(run_id), extra_env={PAUSE_ENV: point, PAUSE_MARKER_ENV: str(marker)})
    deadline = time.monotonic() + 120
    while not marker.exists():
        if proc.poll() is not None:
            pytest.fail(f"worker exited before {point}: {proc.communicate()[1]}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"worker never reached {point}")
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def start_together(settings, tmp_path, commands):
    """Start one worker per argument list, all held at a gate until every one is ready, then released."""
    gate = tmp_path / "start-gate"
    procs = [start_worker(settings, *args, extra_env={"ARCHIVE_TEST_START_GATE": str(gate)}) for args in commands]
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("start-gate.ready-*"))) < len(procs):
        if any(p.poll() is not None for p in procs) or time.monotonic() > deadline:
            for p in procs:
                p.kill()
            pytest.fail("a worker did not reach the start gate")
        time.sleep(0.02)
    gate.touch()
    return procs


def artifact_rows(archive):
    with archive.engine.connect() as c:
        return c.scalar(select(func.count()).select_from(Artifact))


def visible_files(archive):
    root = archive.arrays.root
    finals = sorted(p.name for p in root.rglob("*.h5") if not p.name.startswith(".tmp-"))
    temps = sorted(p.name for p in root.rglob(".tmp-*"))
    return finals, temps


@pytest.mark.parametrize("point", ["arrays-temp-written", "arrays-written", "run-row-written"])
def test_a_writer_killed_mid_completion_leaves_nothing_half_written(archive, settings, tmp_path, point):
    """Killed (1) with the array file still at its temporary name, (2) after publishing the file but
    before the database transaction, (3) inside the transaction, its UPDATE and INSERT made but not
    committed (holding SQLite's write lock). In every case the run is still the claimed, running run
    with no result and no artifact row; a published file is complete and verifies; and a retry — the
    reaper requeues, another worker claims and completes — gives exactly one row and one file."""
    study = study_of(archive, 1, 1)
    run = archive.claim_next("doomed-worker", study_id=study.id)
    summary, arrays = result_of(run.id)
    digest = arrays_hash(arrays)

    kill_at(settings, point, run.id, tmp_path)

    after = archive.get_run(run.id)
    assert (after.status, after.attempt, after.summary, after.arrays_hash) == (RunStatus.RUNNING, 1, None, None)
    assert artifact_rows(archive) == 0
    finals, temps = visible_files(archive)
    if point == "arrays-temp-written":
        assert finals == []
        assert len(temps) == 1  # an orphan under a temporary name only
        assert not archive.arrays.exists(digest)
    else:
        assert finals == [f"{digest}.h5"]
        assert temps == []
        archive.arrays.get(digest, verify=True)  # complete: it was published whole or not at all
    assert archive.get_study(study.id).status == StudyStatus.RUNNING

    assert archive.reap_stale(older_than_s=0, max_attempts=3).requeued == (run.id,)
    retry = archive.claim_next("healthy-worker", study_id=study.id)
    assert (retry.id, retry.attempt) == (run.id, 2)
    proc = start_worker(settings, "complete", str(run.id))
    assert proc.wait(timeout=120) == 0, proc.communicate()[1]

    done = archive.get_run(run.id)
    assert done.status == RunStatus.SUCCEEDED
    assert done.summary == summary
    assert done.arrays_hash == digest
    assert artifact_rows(archive) == 1
    assert visible_files(archive)[0] == [f"{digest}.h5"]
    assert archive.get_study(study.id).status == StudyStatus.SUCCEEDED
    assert archive.remove_temporaries(older_than_s=0) == (1 if point == "arrays-temp-written" else 0)
    assert visible_files(archive)[1] == []


@pytest.mark.slow
def test_draining_workers_claim_each_run_exactly_once(archive, settings, tmp_path):
    """Four processes, released together, loop claim_next → heartbeat → complete on one 60-run study
    until it is empty, each run taking 20 ms of "solver time"."""
    study = study_of(archive, 4, 15)
    procs = start_together(settings, tmp_path, [("drain", f"worker-{k}") for k in range(4)])
    claimed = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        claimed.append([int(x) for x in out.strip().split(",") if x])
    everything = [run_id for ids in claimed for run_id in ids]
    members = archive.study_runs(study.id)
    assert sorted(everything) == sorted(m.run.id for m in members)  # each run once, none missed
    assert all(m.run.status == RunStatus.SUCCEEDED for m in members)
    assert all(m.run.attempt == 1 for m in members)
    # They did contend: more than one worker got a share. (Not necessarily all four: SQLite's busy
    # handler is not fair, and at ~30 ms a run one worker can be shut out of a 60-run study.)
    assert sum(1 for ids in claimed if ids) >= 2, [len(ids) for ids in claimed]
    owner = {run_id: f"worker-{k}" for k, ids in enumerate(claimed) for run_id in ids}
    assert all(m.run.worker == owner[m.run.id] for m in members)
    assert archive.get_study(study.id).status == StudyStatus.SUCCEEDED


@pytest.mark.slow
def test_racing_claims_on_the_same_runs_have_one_winner_each(archive, settings, tmp_path):
    """Four processes, released together, all try claim_run on all 40 runs (a duplicated delivery, in the
    extreme), two in one order and two in the other."""
    study = study_of(archive, 2, 20)
    ids = [m.run.id for m in archive.study_runs(study.id)]
    order = ",".join(map(str, ids))
    backwards = ",".join(map(str, reversed(ids)))
    procs = start_together(
        settings, tmp_path, [("race", f"racer-{k}", order if k % 2 else backwards) for k in range(4)]
    )
    won = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        won.append({int(x) for x in out.strip().split(",") if x})
    assert sorted(run_id for w in won for run_id in w) == sorted(ids)
    for k, w in enumerate(won):
        assert all(archive.get_run(run_id).worker == f"racer-{k}" for run_id in w)
    assert {m.run.attempt for m in archive.study_runs(study.id)} == {1}
