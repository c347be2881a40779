"""The archive's API on SQLite and PostgreSQL: idempotency, run lifecycle, reaper, cancel, resume, lists."""

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from archive_backends import study_of
from sqlalchemy import func, select

from archive import Archive, NotFoundError, RunConflictError, RunKey, RunStatus, StudyStatus
from archive.identity import content_hash
from archive.tables import Artifact, Case, Model, Run, Study, StudyRunLink


def count(archive, table):
    with archive.engine.connect() as c:
        return c.scalar(select(func.count()).select_from(table))


def arrays_of(seed):
    rng = np.random.default_rng(seed)
    return {f"history_{k}": rng.standard_normal(5000) for k in range(10)}


class Clock:
    """A settable clock, so heartbeat ages are exact rather than slept for."""

    def __init__(self):
        self.now = datetime(2026, 1, 1, tzinfo=UTC)

    def __call__(self):
        return self.now

    def advance(self, seconds):
        self.now += timedelta(seconds=seconds)


# --- models and studies --------------------------------------------------------------------------------


def test_put_model_is_idempotent_by_content(archive):
    deck = "SOL 103\nCEND\nBEGIN BULK\nGRID,1,,0.,0.,0.\nENDDATA\n"
    first = archive.put_model(deck, "bdf", title="MX forebody", units="in-lbf-s", owner="eng")
    assert archive.put_model(deck.encode(), "bdf").id == first.id
    assert archive.put_model(deck + "$ comment\n", "bdf").id != first.id  # a deck's bytes are its identity
    native = archive.put_model('{"grids": [1, 2], "units": "in-lbf-s"}', "json")
    same = archive.put_model('{ "units": "in-lbf-s",\n  "grids": [1,2] }', "json")  # JSON: by value
    assert same.id == native.id
    assert same.document == '{"grids": [1, 2], "units": "in-lbf-s"}'  # first kept
    assert count(archive, Model) == 3
    got = archive.get_model(first.content_hash)
    assert (got.document, got.title, got.units, got.owner) == (deck, "MX forebody", "in-lbf-s", "eng")
    assert got.created_at.tzinfo is not None
    with pytest.raises(ValueError, match="JSON"):
        archive.put_model("{not json", "json")


def test_create_study_is_idempotent_by_spec(archive):
    study = study_of(archive, 3, 4)
    assert (study.status, study.n_cases, study.n_runs) == (StudyStatus.QUEUED, 3, 12)
    again = study_of(archive, 3, 4)
    assert again.id == study.id
    assert (count(archive, Study), count(archive, Case), count(archive, Run), count(archive, StudyRunLink)) == (
        1,
        3,
        12,
        12,
    )
    cases = archive.list_cases(study.id)
    assert [c.index for c in cases] == [0, 1, 2]
    assert cases[1].parameters == {"slipper_stiffness": 960000.0, "gap": 0.125}
    assert cases[1].content_hash == content_hash(cases[1].parameters)


def test_run_identity_is_inputs_and_seed_and_runs_are_shared_between_studies(archive):
    key = RunKey(0, 0, {"ride": '{"v": 24000.0, "t_f": 2.001}'}, seed_entropy=7, spawn_key=(0,))
    same = RunKey(5, 9, {"ride": {"t_f": 2.001, "v": 24000.0}}, seed_entropy=7, spawn_key=(0,))
    assert key.content_hash == same.content_hash  # JSON text or value, any key order: same inputs
    assert RunKey(0, 0, key.inputs, seed_entropy=8, spawn_key=(0,)).content_hash != key.content_hash
    assert RunKey(0, 0, key.inputs, seed_entropy=7, spawn_key=(1,)).content_hash != key.content_hash

    a = archive.create_study('{"study": "a"}', [{"k": 1}], [key])
    run = archive.claim_next("w")
    archive.complete_run(run.id, {"peak": 3.0}, arrays_of(1))
    assert archive.get_study(a.id).status == StudyStatus.SUCCEEDED
    # A second study asking for the same computation: a cache hit, already succeeded, no new run.
    b = archive.create_study('{"study": "b"}', [{"k": 1}] * 6, [same])
    assert b.status == StudyStatus.SUCCEEDED
    assert count(archive, Run) == 1
    [member] = archive.study_runs(b.id)
    assert (member.case_index, member.realization, member.run.id) == (5, 9, run.id)
    assert archive.get_run(run.id).inputs == {"ride": '{"v": 24000.0, "t_f": 2.001}'}  # verbatim


def test_bad_studies_are_refused(archive):
    key = RunKey(0, 0, {"ride": {}})
    with pytest.raises(ValueError, match="no case 1"):
        archive.create_study("{}", [{}], [RunKey(1, 0, {})])
    with pytest.raises(ValueError, match="twice"):
        archive.create_study("{}", [{}], [key, key])
    with pytest.raises(ValueError, match="not JSON text"):
        archive.create_study("{}", [{}], [RunKey(0, 0, {"model": "not-json"})])
    with pytest.raises(ValueError):
        archive.create_study("{}", [{"gap": float("nan")}], [key])  # JSON has no NaN
    assert count(archive, Study) == 0


def test_yaml_specs_are_kept_verbatim_and_hashed_by_value(archive):
    spec = "# the thesis study\nvelocity: 24000.0\nstiffness: [480000.0, 960000.0]\n"
    study = archive.create_study(spec, [{}], [RunKey(0, 0, {"x": 1})], spec_format="yaml")
    assert archive.get_study(study.id).spec == spec
    same = archive.create_study(
        '{"stiffness": [480000.0, 960000.0], "velocity": 24000.0}', [{}], [], spec_format="json"
    )
    assert same.id == study.id


# --- the run lifecycle ---------------------------------------------------------------------------------


def test_claim_heartbeat_complete(archive):
    study = study_of(archive, 1, 2)
    first = archive.pending_runs(study.id)[0].run
    run = archive.claim_run(first.id, "worker-1")
    assert (run.status, run.attempt, run.worker) == (RunStatus.RUNNING, 1, "worker-1")
    assert archive.claim_run(first.id, "worker-2") is None  # one claim only
    assert archive.get_study(study.id).status == StudyStatus.RUNNING
    assert archive.heartbeat(run.id, "worker-1")
    assert not archive.heartbeat(run.id, "worker-2")
    done = archive.complete_run(run.id, {"peak_force": np.float64(5.5e4), "diverged_at": np.nan}, arrays_of(3))
    assert done.status == RunStatus.SUCCEEDED
    assert done.summary == {"peak_force": 5.5e4, "diverged_at": None}
    assert done.provenance["software"]["numpy"] == np.__version__
    assert done.provenance["worker"] == "worker-1"
    assert done.provenance["attempt"] == 1
    assert archive.claim_run(run.id, "worker-3") is None  # a succeeded run is never claimed again
    assert not archive.heartbeat(run.id, "worker-1")
    back = archive.arrays.get(done.arrays_hash, verify=True)
    np.testing.assert_array_equal(back["history_4"], arrays_of(3)["history_4"])
    [artifact] = archive.list_artifacts(run_id=run.id).items
    assert artifact.content_hash == done.arrays_hash
    assert archive.artifact_path(artifact).is_file()
    assert archive.study_progress(study.id) == {
        "queued": 1,
        "running": 0,
        "succeeded": 1,
        "failed": 0,
        "canceled": 0,
    }
    with pytest.raises(NotFoundError):
        archive.claim_run(10_000, "w")


def test_completing_twice_with_the_same_content_is_a_no_op(archive):
    study = study_of(archive, 1, 1)
    run = archive.claim_next("w", study_id=study.id)
    first = archive.complete_run(run.id, {"peak": 1.0}, arrays_of(9))
    again = archive.complete_run(run.id, {"peak": 1.0}, arrays_of(9), {"note": "redelivered"})
    assert again == first
    assert count(archive, Artifact) == 1
    assert len(list(archive.arrays.root.rglob("*.h5"))) == 1
    with pytest.raises(RunConflictError):
        archive.complete_run(run.id, {"peak": 2.0}, arrays_of(9))
    with pytest.raises(RunConflictError):
        archive.complete_run(run.id, {"peak": 1.0}, arrays_of(10))
    assert archive.get_run(run.id).summary == {"peak": 1.0}


def test_a_failure_never_overwrites_a_success(archive):
    study = study_of(archive, 1, 2)
    ok, bad = (m.run for m in archive.pending_runs(study.id))
    archive.claim_run(ok.id, "w")
    archive.complete_run(ok.id, {"peak": 1.0})
    assert archive.fail_run(ok.id, "late duplicate").status == RunStatus.SUCCEEDED
    archive.claim_run(bad.id, "w")
    try:
        raise FloatingPointError("diverged at t = 1.234 s")
    except FloatingPointError as exc:
        failed = archive.fail_run(bad.id, exc)
    assert failed.status == RunStatus.FAILED
    assert failed.error["title"] == "FloatingPointError"
    assert "1.234" in failed.error["detail"]
    assert "Traceback" in failed.error["traceback"]
    finished = archive.get_study(study.id)
    assert finished.status == StudyStatus.FAILED
    assert finished.error == {"failed_runs": 1}
    assert finished.finished_at is not None


def test_a_failed_run_is_queued_again_by_a_new_study_that_needs_it(archive):
    key = RunKey(0, 0, {"ride": {"v": 1}})
    archive.create_study('{"s": 1}', [{}], [key])
    run = archive.claim_next("w")
    archive.fail_run(run.id, "out of memory")
    archive.create_study('{"s": 2}', [{}], [key])
    again = archive.get_run(run.id)
    assert (again.status, again.attempt) == (RunStatus.QUEUED, 0)


def test_stale_runs_are_requeued_then_failed_at_the_attempt_bound(settings):
    clock = Clock()
    archive = Archive.open(settings)
    archive.clock = clock
    try:
        study = study_of(archive, 1, 2)
        a, b = (m.run for m in archive.pending_runs(study.id))
        archive.claim_run(a.id, "w1")
        archive.claim_run(b.id, "w2")
        clock.advance(50)
        assert archive.heartbeat(b.id, "w2")  # w2 is alive; w1 went silent at t = 0
        clock.advance(20)
        result = archive.reap_stale(older_than_s=60, max_attempts=2)
        assert result.requeued == (a.id,)
        assert result.failed == ()
        lost = archive.get_run(a.id)
        assert (lost.status, lost.worker, lost.error["type"]) == (RunStatus.QUEUED, None, "stale-heartbeat")
        assert not archive.heartbeat(a.id, "w1")  # the lost worker, if it comes back, is told to stop
        assert archive.claim_run(a.id, "w3").attempt == 2
        clock.advance(61)  # t = 131: a (attempt 2) silent since 70, b (attempt 1) since 50
        result = archive.reap_stale(older_than_s=60, max_attempts=2)
        assert (result.requeued, result.failed) == ((b.id,), (a.id,))
        assert archive.get_run(a.id).status == RunStatus.FAILED
    finally:
        archive.close()


def test_the_attempt_bound_fails_a_run_that_keeps_losing_its_worker(settings):
    clock = Clock()
    with Archive.open(settings) as archive:
        archive.clock = clock
        study = study_of(archive, 1, 1)
        run_id = archive.pending_runs(study.id)[0].run.id
        for attempt in (1, 2, 3):
            assert archive.claim_run(run_id, f"w{attempt}").attempt == attempt
            clock.advance(600)
            result = archive.reap_stale(older_than_s=300, max_attempts=3)
            assert (result.requeued, result.failed) == (((run_id,), ()) if attempt < 3 else ((), (run_id,)))
        final = archive.get_run(run_id)
        assert final.status == RunStatus.FAILED
        assert final.attempt == 3
        assert final.error["attempt"] == 3
        assert archive.get_study(study.id).status == StudyStatus.FAILED
        assert archive.claim_run(run_id, "w4") is None


def test_cancel_study(archive):
    study = study_of(archive, 1, 3)
    running = archive.claim_next("w", study_id=study.id)
    # Another, live study needs the third run too (same inputs and seed).
    third = archive.pending_runs(study.id)[-1].run
    shared = RunKey(0, 0, dict(third.inputs), seed_entropy=third.seed_entropy, spawn_key=third.spawn_key)
    assert shared.content_hash == third.content_hash
    other = archive.create_study('{"other": true}', [{}], [shared])

    canceled = archive.cancel_study(study.id)
    assert canceled.status == StudyStatus.CANCELED
    assert canceled.finished_at is not None
    statuses = {m.run.id: m.run.status for m in archive.study_runs(study.id)}
    assert statuses[running.id] == RunStatus.RUNNING  # cooperative: told at its next heartbeat
    assert statuses[third.id] == RunStatus.QUEUED  # still needed by the other study
    assert sorted(statuses.values()).count(RunStatus.CANCELED) == 1
    assert not archive.heartbeat(running.id, "w")
    assert archive.get_run(running.id).status == RunStatus.CANCELED
    assert archive.get_study(other.id).status == StudyStatus.QUEUED
    assert archive.cancel_study(study.id) == archive.get_study(study.id)  # idempotent


def test_pending_runs_resume_an_interrupted_study(settings):
    """A runner does half a study and dies with one run in hand; a new runner reaps it and finishes."""
    clock = Clock()
    with Archive.open(settings) as first:
        first.clock = clock
        study = study_of(first, 2, 3)
        for _ in range(3):
            run = first.claim_next("runner-1", study_id=study.id)
            first.complete_run(run.id, {"peak": float(run.id)})
        in_hand = first.claim_next("runner-1", study_id=study.id)  # …and the process dies here
    clock.advance(3600)
    with Archive.open(settings) as second:
        second.clock = clock
        pending = second.pending_runs(study.id)
        assert [(m.case_index, m.realization) for m in pending] == [(1, 0), (1, 1), (1, 2)]
        assert pending[0].run.id == in_hand.id
        assert pending[0].run.status == RunStatus.RUNNING
        assert second.reap_stale(older_than_s=600, max_attempts=3).requeued == (in_hand.id,)
        while (run := second.claim_next("runner-2", study_id=study.id)) is not None:
            second.complete_run(run.id, {"peak": float(run.id)})
        assert second.pending_runs(study.id) == []
        done = second.get_study(study.id)
        assert done.status == StudyStatus.SUCCEEDED
        assert second.get_run(in_hand.id).attempt == 2


def test_cursor_pagination_is_stable_and_complete(archive):
    for i in range(7):
        archive.put_model(f"deck {i}\n", "bdf")
    seen, cursor = [], None
    while True:
        page = archive.list_models(cursor=cursor, limit=3)
        seen += [m.id for m in page.items]
        if page.next_cursor is None:
            break
        cursor = page.next_cursor
        archive.put_model(f"inserted after page {len(seen)}\n", "bdf")  # inserts do not shift pages
    assert seen == sorted(seen)
    assert len(seen) == len(set(seen)) == 9
    study = study_of(archive, 2, 5)
    page = archive.list_runs(study_id=study.id, limit=4)
    with pytest.raises(ValueError, match="different listing"):
        archive.list_runs(study_id=study.id, status="queued", cursor=page.next_cursor)
    with pytest.raises(ValueError, match="different listing"):
        archive.list_models(cursor=page.next_cursor)
    with pytest.raises(ValueError, match="not a cursor"):
        archive.list_models(cursor="garbage!")
    rest = archive.list_runs(study_id=study.id, limit=100, cursor=page.next_cursor)
    assert len(page.items) + len(rest.items) == 10
    assert rest.next_cursor is None
    assert [s.id for s in archive.list_studies(status="queued").items] == [study.id]
    assert archive.list_studies(status=StudyStatus.SUCCEEDED).items == []


def test_model_arrays_are_artifacts_of_the_model(archive):
    model = archive.put_model("deck\n", "bdf")
    modes = {"frequencies": np.array([103.0, 150.0, 212.0]), "shapes": np.ones((3, 53, 6))}
    first = archive.attach_arrays(modes, "mode-shapes", model_id=model.id)
    assert archive.attach_arrays(modes, "mode-shapes", model_id=model.id) == first
    assert archive.list_artifacts(model_id=model.id).items == [first]
    np.testing.assert_array_equal(archive.arrays.read(first.content_hash, "frequencies"), modes["frequencies"])
    with pytest.raises(ValueError, match="exactly one"):
        archive.attach_arrays(modes, "mode-shapes")


def test_json_safe_unwraps_numpy_nulls_nonfinite_results_and_names_where_an_input_is_not_json():
    from archive.identity import json_safe

    value = {"a": [1.5, float("nan"), np.float64(2.5), True, 3, [float("inf"), -0.0]], "b": np.array([[1.0, np.nan]])}
    assert json_safe(value) == {"a": [1.5, None, 2.5, True, 3, [None, -0.0]], "b": [[1.0, None]]}
    assert type(json_safe(value)["a"][2]) is float and json_safe(value)["a"][3] is True
    with pytest.raises(ValueError, match=r"spec\.a\[1\]\[1\]: inf is not a JSON number"):
        json_safe({"a": [1.0, [2.0, float("inf")]]}, "spec", nonfinite_as_null=False)
    with pytest.raises(TypeError, match=r"spec\.c\[1\]: object is not a JSON value"):
        json_safe({"c": [1.0, object()]}, "spec")


def test_a_materialized_model_is_read_from_its_row_once_and_written_again_if_its_file_goes(archive, monkeypatch):
    from archive.materialize import materialize_model

    text = "$ a deck\nGRID,1,,0.,0.,0.\n"
    record = archive.put_model(text, "bdf", title="deck.bdf")
    reads = []
    real = archive.get_model
    monkeypatch.setattr(archive, "get_model", lambda h: reads.append(h) or real(h))
    path = materialize_model(archive, record.content_hash)
    assert path.read_text() == text and materialize_model(archive, record.content_hash) == path
    assert reads == [record.content_hash]  # the second asked nothing of the database
    path.unlink()
    assert materialize_model(archive, record.content_hash).read_text() == text
    assert len(reads) == 2
