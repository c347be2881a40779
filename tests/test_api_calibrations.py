"""Calibrations and model updates as jobs over HTTP (api/routes/calibrations.py, updates.py): on
SQLite and PostgreSQL, with the broker recorded and the job computed in process by the worker's task
body (archive.inference_run) — the report equals the CLI's ``--json`` output, the deck ``--out``'s;
progress while it computes; refusals at submit (422 naming the field, with the solver's checks);
idempotency, cancel, owner separation; a lost worker's job reaped and computed again."""

from __future__ import annotations

import json
import time

import pytest
import yaml
from service_support import DECK, api_client, upload_deck

from api.keys import create_key
from archive.execute import Heartbeat
from archive.inference import RUN_INFERENCE, InferenceJobs
from archive.inference_run import _Beats, _Progress, execute_job
from cli.main import main
from solver.ride.synthetic import thesis_like_sled

TARGETS = {"modes": [{"frequency_hz": 100.0, "mode": 1}], "parameters": [{"card": "PQUAD1", "id": 1, "field": "NSM", "bounds": [0.5, 2.0]}]}  # fmt: skip


@pytest.fixture
def api(settings):
    """(client, alice's headers, bob's headers, the modal sled's ref, the deck's ref)."""
    with api_client(settings.data_dir, database_url=settings.database_url) as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        h = {"X-API-Key": key}
        sled = client.post("/api/v1/models", content=thesis_like_sled().model_dump_json(), headers=h | {"Content-Type": "application/json"})  # fmt: skip
        assert sled.status_code in (200, 201), sled.text
        yield client, h, {"X-API-Key": bob}, sled.json()["ref"], upload_deck(client, key)["ref"]


def calibration(sled: str, **over) -> dict:
    """A small calibration of V_max (8 rails of 0.1 s, a coarse profile): seconds, not minutes."""
    ride = {"modal_model": sled, "slippers": {"stiffness": 9.6e5, "gap": 0.125}, "velocity": 24000.0, "duration": 0.1,
            "profile": {"kind": "montecarlo", "vmax": 0.08, "seed": 3}, "realizations": 8}  # fmt: skip
    doc = {
        "ride": ride,
        "parameters": [{"path": "profile.vmax", "bounds": [0.02, 0.3], "scale": "log"}],
        "observations": [{"quantity": "zdd", "slipper": s, "value": 3.0e4} for s in ("F1", "A2")],
        "optimizer": {"xatol": 0.02, "profile_points": 5},
    }
    return doc | over


def compute(client, job_id: int, worker: str = "test-worker") -> bool:
    """What a worker's task does with the job: claim it, compute it (archive.inference_run)."""
    archive = client.app.state.archive
    assert InferenceJobs(archive).claim(job_id, worker) is not None
    return execute_job(archive, job_id, worker, threads=1, heartbeat_s=0.05)


def without_elapsed(report: dict) -> dict:
    """The report but for the wall times (of the whole, and of its parts)."""
    return {k: v for k, v in report.items() if k not in ("elapsed_s", "timers_s")}


def test_a_calibration_is_a_job_whose_report_is_the_clis(api, tmp_path):
    client, h, _, sled, _ = api
    r = client.post("/api/v1/calibrations", json=calibration(sled) | {"name": "vmax"}, headers=h)
    assert r.status_code == 202, r.text
    job = r.json()
    assert r.headers["location"] == f"/api/v1/calibrations/{job['id']}"
    assert job["status"] == "queued" and job["kind"] == "calibration" and job["name"] == "vmax"
    assert [t.name for t in client.app.state.celery.sent] == [RUN_INFERENCE]
    assert client.get(f"/api/v1/calibrations/{job['id']}/result").status_code == 409
    assert compute(client, job["id"])
    done = client.get(f"/api/v1/calibrations/{job['id']}").json()
    assert done["status"] == "succeeded" and done["attempt"] == 1
    assert done["progress"]["stage"] == "done" and done["progress"]["evaluations"] > 5
    assert done["spec"]["ride"]["modal_model"] == sled
    result = client.get(done["links"]["result"])
    assert result.headers["content-type"] == "application/json"
    assert client.get(done["links"]["result"], headers={"If-None-Match": result.headers["etag"]}).status_code == 304
    # The CLI on the same spec, the model a local file: the same report (but for its wall time).
    (tmp_path / "sled.json").write_text(thesis_like_sled().model_dump_json())
    local = calibration("sled.json")
    (tmp_path / "cal.yaml").write_text(yaml.safe_dump(local))
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["calibrate", str(tmp_path / "cal.yaml"), "--json", "--threads", "1"]) == 0
    assert without_elapsed(result.json()) == without_elapsed(json.loads(out.getvalue()))
    assert [j["id"] for j in client.get("/api/v1/calibrations").json()["items"]] == [job["id"]]


def test_an_update_is_a_job_with_the_clis_report_and_deck(api, tmp_path):
    client, h, _, _, deck = api
    job = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS}, headers=h).json()
    assert job["kind"] == "update" and job["status"] == "queued"
    assert client.get(f"/api/v1/updates/{job['id']}/deck").status_code == 409
    assert compute(client, job["id"])
    done = client.get(f"/api/v1/updates/{job['id']}").json()
    assert done["status"] == "succeeded"
    assert done["progress"]["evaluations"] >= 2 and done["progress"]["max_evaluations"] == 100
    report = client.get(done["links"]["result"]).json()
    served = client.get(done["links"]["deck"])
    assert served.headers["content-type"].startswith("text/plain")
    (tmp_path / "targets.yaml").write_text(yaml.safe_dump(TARGETS))
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["update", str(DECK), "--targets", str(tmp_path / "targets.yaml"), "--json"]) == 0
    assert report == json.loads(out.getvalue())
    assert abs(report["modes"][0]["final_hz"] - 100.0) < 1e-6
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["update", str(DECK), "--targets", str(tmp_path / "targets.yaml"), "--out", str(tmp_path / "u.bdf")]) == 0  # fmt: skip
    assert served.text == (tmp_path / "u.bdf").read_text()
    # By the model's id instead of its ref: the same document, so the same job.
    model_id = client.get("/api/v1/models").json()["items"][-1]["id"]
    again = client.post("/api/v1/updates", json={"model": model_id, "targets": TARGETS}, headers=h)
    assert again.json()["id"] == job["id"] and again.headers["idempotent-replayed"] == "true"


def test_progress_is_reported_while_an_update_computes(api):
    """The heartbeat carries the evaluation count the update reports (polled while it computes)."""
    client, h, _, _, deck = api
    archive = client.app.state.archive
    jobs = InferenceJobs(archive)
    job = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS}, headers=h).json()
    jobs.claim(job["id"], "w")
    progress = _Progress("updating")
    progress.set(evaluations=3, max_evaluations=100)
    with Heartbeat(_Beats(jobs, progress), job["id"], "w", 0.02):
        time.sleep(0.2)
    seen = client.get(f"/api/v1/updates/{job['id']}").json()
    assert seen["status"] == "running"
    assert seen["progress"]["evaluations"] == 3 and seen["progress"]["stage"] == "updating"
    assert seen["progress"]["elapsed_s"] > 0


def fields(r) -> set[str]:
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == "application/problem+json"
    return {e["field"] for e in r.json()["errors"]}


def test_what_the_worker_cannot_do_is_refused_at_submit(api):
    client, h, _, sled, deck = api
    post = lambda path, doc: client.post(f"/api/v1/{path}", json=doc, headers=h)  # noqa: E731
    bad = calibration(sled)
    bad["ride"]["modal_model"] = "/etc/passwd"
    assert fields(post("calibrations", bad)) == {"ride.modal_model"}
    bad = calibration(sled, parameters=[{"path": "profile.nonsense", "bounds": [0.02, 0.3]}])
    assert fields(post("calibrations", bad)) == {"parameters.0.path"}
    bad = calibration(sled, parameters=[{"path": "profile.vmax", "bounds": [0.02, 0.3], "start": 0.5}])
    assert fields(post("calibrations", bad)) == {"parameters.0.start"}
    bad = calibration(sled, parameters=[{"path": "slippers.stiffness", "bounds": [-1.0, 1e6]}])
    assert fields(post("calibrations", bad)) == {"parameters.0.bounds"}
    bad = calibration(sled, observations=[{"quantity": "zdd", "slipper": "Z9", "value": 1.0}])
    assert fields(post("calibrations", bad)) == {"observations.0.slipper"}
    bad = calibration(sled)
    bad["ride"]["realizations"] = 4
    assert fields(post("calibrations", bad)) == {"ride.realizations"}
    bad = calibration(sled)
    bad["ride"]["velocity"] = 1e9
    assert fields(post("calibrations", bad)) == {"ride.velocity"}
    assert fields(post("calibrations", calibration(sled, extra=1))) == {"extra"}
    assert fields(post("updates", {"model": sled, "targets": TARGETS})) == {"model"}  # a modal model
    assert fields(post("updates", {"model": 999, "targets": TARGETS})) == {"model"}
    card = {**TARGETS, "parameters": [{"card": "MAT1", "id": 99, "field": "E"}]}
    assert fields(post("updates", {"model": deck, "targets": card})) == {"targets.parameters.0"}
    field = {**TARGETS, "parameters": [{"card": "PQUAD1", "id": 1, "field": "XYZ"}]}
    assert fields(post("updates", {"model": deck, "targets": field})) == {"targets.parameters.0"}
    bounds = {**TARGETS, "parameters": [{"card": "PQUAD1", "id": 1, "field": "NSM", "bounds": [1.5, 2.0]}]}
    assert fields(post("updates", {"model": deck, "targets": bounds})) == {"targets.parameters.0.bounds"}
    grid = {**TARGETS, "modes": [{"frequency_hz": 100.0, "shape": {999999: {"T3": 1.0}}}]}
    assert fields(post("updates", {"model": deck, "targets": grid})) == {"targets.modes.0.shape"}
    assert fields(post("updates", {"model": deck, "targets": {"modes": []}})) >= {"targets.modes"}
    assert client.app.state.celery.sent == []
    assert client.get("/api/v1/calibrations").json()["items"] == []


def test_cancel_owners_idempotency_and_a_rerun(api):
    client, h, bob, sled, _ = api
    doc = calibration(sled)
    first = client.post("/api/v1/calibrations", json=doc, headers=h | {"Idempotency-Key": "k1"}).json()
    replay = client.post("/api/v1/calibrations", json=doc, headers=h | {"Idempotency-Key": "k1"})
    assert replay.json()["id"] == first["id"] and replay.headers["idempotent-replayed"] == "true"
    other = client.post("/api/v1/calibrations", json=calibration(sled, seed=5), headers=h | {"Idempotency-Key": "k1"})
    assert fields(other) == {"Idempotency-Key"}
    url = f"/api/v1/calibrations/{first['id']}"
    assert client.post(f"{url}/cancel", headers=bob).status_code == 403
    canceled = client.post(f"{url}/cancel", headers=h)
    assert canceled.status_code == 202 and canceled.json()["status"] == "canceled"
    assert not compute_canceled(client, first["id"])
    # Bob's submission of the same document is a job of his own; Alice's again re-runs hers.
    bobs = client.post("/api/v1/calibrations", json=doc, headers=bob).json()
    assert bobs["id"] != first["id"] and bobs["owner"] == "bob" and bobs["status"] == "queued"
    rerun = client.post("/api/v1/calibrations", json=doc, headers=h)
    assert rerun.json()["id"] == first["id"] and rerun.json()["status"] == "queued"
    assert "idempotent-replayed" not in rerun.headers
    assert compute(client, first["id"])
    assert client.post(f"{url}/cancel", headers=h).status_code == 409
    # A third owner's job of a document computed already is succeeded at once, with the same report.
    carol, _ = create_key(client.app.state.archive.engine, "carol")
    carols = client.post("/api/v1/calibrations", json=doc, headers={"X-API-Key": carol}).json()
    assert carols["status"] == "succeeded"
    assert client.get(f"/api/v1/calibrations/{carols['id']}/result").content == client.get(f"{url}/result").content
    assert client.get(f"/api/v1/updates/{first['id']}").status_code == 404  # a calibration is not an update


def test_a_cancel_stops_a_running_job_at_its_next_evaluation(api):
    """Canceled while its worker computes: the next evaluation's callback finds the heartbeat refused
    and stops the update; nothing is stored and the job stays canceled."""
    client, h, _, _, deck = api
    archive = client.app.state.archive
    job = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS}, headers=h).json()
    assert InferenceJobs(archive).claim(job["id"], "w") is not None
    assert client.post(f"/api/v1/updates/{job['id']}/cancel", headers=h).json()["status"] == "canceled"
    assert not execute_job(archive, job["id"], "w", threads=1, heartbeat_s=0.01)
    stopped = InferenceJobs(archive).get(job["id"])
    assert stopped.status == "canceled" and stopped.result is None and stopped.output is None
    assert client.get(f"/api/v1/updates/{job['id']}/result").status_code == 409


def test_listing_by_status_and_the_ride_quota(api, settings):
    client, h, _, sled, deck = api
    done = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS}, headers=h).json()
    queued = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS | {"max_iterations": 7}}, headers=h).json()  # fmt: skip
    assert compute(client, done["id"])
    page = client.get("/api/v1/updates", params={"status": "succeeded"}).json()
    assert [j["id"] for j in page["items"]] == [done["id"]]
    first = client.get("/api/v1/updates", params={"limit": 1})
    assert [j["id"] for j in first.json()["items"]] == [done["id"]] and 'rel="next"' in first.headers["link"]
    rest = client.get("/api/v1/updates", params={"limit": 1, "cursor": first.json()["next_cursor"]}).json()
    assert [j["id"] for j in rest["items"]] == [queued["id"]]
    assert client.get("/api/v1/updates", params={"status": "nonsense"}).status_code == 422
    # A calibration counts its ensemble times (profile points + 1) against the ride quota.
    client.app.state.settings.ride_quota = 40
    r = client.post("/api/v1/calibrations", json=calibration(sled), headers=h)
    assert fields(r) == {"realizations"} and "48 rides" in r.json()["detail"]


def test_where_reading_needs_a_key_a_job_is_its_owners(tmp_path):
    """With SLEDYNE_READ_REQUIRES_KEY another owner's job is not there (404, not listed), and a
    private model of another owner cannot be named (422 'no uploaded model', as for studies)."""
    with api_client(tmp_path / "data", read_requires_key=True) as (client, key, _):
        h = {"X-API-Key": key}
        bob = {"X-API-Key": create_key(client.app.state.archive.engine, "bob")[0]}
        deck = upload_deck(client, key)  # private: alice's
        job = client.post("/api/v1/updates", json={"model": deck["ref"], "targets": TARGETS}, headers=h).json()
        assert client.get(f"/api/v1/updates/{job['id']}", headers=h).status_code == 200
        for path in ("", "/result", "/deck"):
            r = client.get(f"/api/v1/updates/{job['id']}{path}", headers=bob)
            assert r.status_code == 404, path
        assert client.post(f"/api/v1/updates/{job['id']}/cancel", headers=bob).status_code == 404
        assert client.get("/api/v1/updates", headers=bob).json()["items"] == []
        assert [j["id"] for j in client.get("/api/v1/updates", headers=h).json()["items"]] == [job["id"]]
        for model in (deck["ref"], deck["id"]):
            r = client.post("/api/v1/updates", json={"model": model, "targets": TARGETS}, headers=bob)
            assert fields(r) == {"model"} and "no uploaded model" in r.json()["detail"]


def compute_canceled(client, job_id: int) -> bool:
    """A worker that finds the job canceled: its claim returns None."""
    return InferenceJobs(client.app.state.archive).claim(job_id, "w") is not None


def test_a_lost_workers_job_is_reaped_and_computed_again(api):
    """A worker claims the job and dies (no heartbeat): the reaper queues it again (attempt 1 kept),
    another worker computes it; a late result from the lost worker is refused. After max_attempts
    the job fails, saying where and why."""
    client, h, _, _, deck = api
    archive = client.app.state.archive
    jobs = InferenceJobs(archive)
    job = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS}, headers=h).json()
    assert jobs.claim(job["id"], "lost") is not None
    assert jobs.reap_stale(-1.0, max_attempts=3) == ([job["id"]], [])
    assert jobs.get(job["id"]).error["title"] == "worker lost"
    assert compute(client, job["id"], "second")
    assert jobs.get(job["id"]).attempt == 2
    assert not jobs.complete(job["id"], "lost", "{}", None, {})  # the lost worker's late result
    served = client.get(f"/api/v1/updates/{job['id']}/result").json()
    assert served["converged"]
    other = client.post("/api/v1/updates", json={"model": deck, "targets": TARGETS | {"max_iterations": 5}}, headers=h).json()  # fmt: skip
    for attempt in range(2):
        assert jobs.claim(other["id"], f"w{attempt}") is not None
        jobs.reap_stale(-1.0, max_attempts=2)
    failed = client.get(f"/api/v1/updates/{other['id']}").json()
    assert failed["status"] == "failed"
    assert failed["error"]["title"] == "worker lost" and failed["error"]["where"] == "worker"


def test_a_failure_says_where_and_why(api):
    """A job whose computation raises (here: more target modes than the model gives) is failed with
    the stage and the solver's message; readers other than its owner see no traceback."""
    client, h, bob, _, deck = api
    many = {"modes": [{"frequency_hz": 100.0 + i} for i in range(3)], "parameters": TARGETS["parameters"], "n_modes": 2}
    job = client.post("/api/v1/updates", json={"model": deck, "targets": many}, headers=h).json()
    assert not compute(client, job["id"])
    mine = client.get(f"/api/v1/updates/{job['id']}", headers=h).json()
    assert mine["status"] == "failed"
    assert mine["error"]["where"] == "updating" and "3 targets" in mine["error"]["detail"]
    assert "traceback" in mine["error"]
    theirs = client.get(f"/api/v1/updates/{job['id']}", headers=bob).json()
    assert "traceback" not in theirs["error"] and "3 targets" in theirs["error"]["detail"]


@pytest.mark.integration
def test_a_sigkilled_celery_worker_s_job_is_redone_by_another(tmp_path):
    """Real redis-server and Celery worker processes: the first worker is SIGKILLed while it computes
    an update; the recovery pass of a second worker (heartbeat stale after 3 s) queues and publishes
    it again, and the second computes it: attempt 2, converged, and the report of an undisturbed run."""
    from service_support import Processes, RedisServer, free_port, redis_or_skip, service_env, wait_for

    from api.queue import make_client
    from archive.inference import dispatch
    from archive.inference_run import report_text, structural_model
    from archive.settings import QueueSettings
    from archive.store import Archive
    from solver.fe.update import UpdateSpec, update_model

    redis_or_skip()
    redis = RedisServer(free_port())
    redis.start()
    processes = Processes(tmp_path)
    data, queue = tmp_path / "data", f"test-{free_port()}"
    settings = QueueSettings(data_dir=data, broker_url=redis.url, queue=queue)
    archive = Archive.open(settings)
    try:
        jobs = InferenceJobs(archive)
        ref = "archive:" + archive.put_model(DECK.read_text(), "bdf", title=DECK.name).content_hash
        targets = yaml.safe_load(
            (DECK.parent / "update_thesis_targets.yaml").read_text()
        )  # 4 parameters, ~30 evaluations
        job, _ = jobs.create("update", {"model": ref, "targets": targets}, owner="alice")
        assert dispatch(make_client(settings), job)
        processes.worker("doomed", service_env(data, redis.url, queue))
        wait_for(lambda: (jobs.get(job.id).progress or {}).get("evaluations"), 120, "the first worker to compute")
        processes.kill("doomed")  # SIGKILL to the worker and its pool child, mid-update
        assert jobs.get(job.id).status == "running"
        processes.worker("rescuer", service_env(data, redis.url, queue))
        try:
            done = wait_for(lambda: (j := jobs.get(job.id)).status in ("succeeded", "failed") and j, 300, "the job")
        except AssertionError:
            raise AssertionError(f"{jobs.get(job.id)}\n{processes.log('rescuer')[-3000:]}") from None
        assert done.status == "succeeded", (done.error, processes.log("rescuer")[-3000:])
        assert done.attempt == 2 and done.worker.split(":")[0] and done.error is None
        undisturbed = update_model(structural_model(archive, ref), UpdateSpec.model_validate(targets))
        assert done.result == report_text(undisturbed.as_json())
    finally:
        processes.stop_all()
        archive.close()
        redis.stop()
