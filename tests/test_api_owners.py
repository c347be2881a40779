"""Owners and identity (issue 17): one study per owner and spec (another owner's is a study of their own,
sharing the runs underneath), a canceled or failed study runs again when submitted again (or by
``POST /studies/{id}/rerun``), and ``DELETE /studies/{id}`` with its retention rule; on SQLite and
PostgreSQL (the ``settings`` fixture of archive_backends), with the broker recorded."""

from __future__ import annotations

import pytest
from service_support import api_client, http_study, upload_deck
from sqlalchemy import text

from api.keys import create_key
from archive import db
from archive.execute import work
from archive.queue import REDUCE_STUDY, WORK_ON_STUDY
from archive.reduce import reduce

PROBLEM = "application/problem+json"


@pytest.fixture
def api(settings):
    """(client, alice's headers, bob's headers, the uploaded model's ref) on a fresh archive."""
    with api_client(settings.data_dir, database_url=settings.database_url) as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        model = upload_deck(client, key)
        yield client, {"X-API-Key": key}, {"X-API-Key": bob}, model["ref"]


def submit(client, headers, doc, **kw):
    r = client.post("/api/v1/studies", json=doc, headers=headers, **kw)
    assert r.status_code == 202, r.text
    return r


def run_ids(client, study_id: int) -> list[int]:
    return [r["id"] for r in client.get(f"/api/v1/studies/{study_id}/runs").json()["items"]]


def sent_for(client, study_id: int, name: str = WORK_ON_STUDY) -> list:
    return [t for t in client.app.state.celery.sent if t.name == name and t.args[0] == study_id]


def finish(client, study_id: int) -> None:
    """Work the study off with the embedded runner (the workers' task body) and reduce it."""
    archive = client.app.state.archive
    work(archive, study_id=study_id)
    reduce(archive, study_id)


def problem(r, status: int) -> dict:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    return r.json()


# --- one study per owner and spec ---------------------------------------------------------------------


def test_another_owner_gets_a_study_of_their_own_on_the_same_runs(api):
    """Bob submitting Alice's spec used to get Alice's study (and a 403 when he canceled it)."""
    client, alice, bob, ref = api
    mine = submit(client, alice, http_study(ref, realizations=2)).json()
    r = submit(client, bob, http_study(ref, realizations=2))
    his = r.json()
    assert his["id"] != mine["id"]
    assert (his["owner"], mine["owner"]) == ("bob", "alice")
    assert "idempotent-replayed" not in r.headers
    assert r.headers["location"] == f"/api/v1/jobs/{his['id']}"
    assert sent_for(client, his["id"])  # his own messages
    assert len({t.task_id for t in client.app.state.celery.sent}) == len(client.app.state.celery.sent)
    # The computation underneath is one: the same runs (content-addressed: inputs and seed).
    assert run_ids(client, his["id"]) == run_ids(client, mine["id"])
    studies = [client.get(f"/api/v1/studies/{i}").json() for i in (mine["id"], his["id"])]
    assert studies[0]["content_hash"] == studies[1]["content_hash"]
    # Each owner's repeat is that owner's study.
    again = submit(client, alice, http_study(ref, realizations=2))
    assert (again.json()["id"], again.headers["idempotent-replayed"]) == (mine["id"], "true")
    # Bob cancels his; Alice's study and the runs it needs are untouched.
    canceled = client.post(f"/api/v1/jobs/{his['id']}/cancel", headers=bob)
    assert canceled.status_code == 202, canceled.text
    assert canceled.json()["status"] == "canceled"
    job = client.get(f"/api/v1/jobs/{mine['id']}").json()
    assert job["status"] == "queued"
    assert job["progress"]["runs"]["queued"] == 2
    assert client.post(f"/api/v1/jobs/{mine['id']}/cancel", headers=bob).status_code == 403
    assert len(client.get("/api/v1/studies").json()["items"]) == 2


def test_a_finished_study_of_another_owner_is_reused_not_recomputed(api):
    client, alice, bob, ref = api
    spec = http_study(ref, realizations=2)
    del spec["seed"]  # the seed is drawn at the first submission, and reused for the second owner
    mine = submit(client, alice, spec).json()
    finish(client, mine["id"])
    before = client.get(f"/api/v1/studies/{mine['id']}/runs").json()["items"]
    his = submit(client, bob, spec).json()
    assert his["id"] != mine["id"]
    # Every run was a cache hit: finished at once; only its reduce step is published, no ride work.
    assert his["progress"]["runs"]["succeeded"] == 2
    assert his["progress"]["done"] == his["progress"]["total"] == 4
    assert sent_for(client, his["id"]) == []
    assert len(sent_for(client, his["id"], REDUCE_STUDY)) == 1
    after = client.get(f"/api/v1/studies/{his['id']}/runs").json()["items"]
    assert [(r["id"], r["arrays_hash"], r["attempt"]) for r in after] == [
        (r["id"], r["arrays_hash"], r["attempt"]) for r in before
    ]
    reduce(client.app.state.archive, his["id"])
    assert client.get(f"/api/v1/jobs/{his['id']}").json()["status"] == "succeeded"
    tables = [client.get(f"/api/v1/studies/{i}/tables?format=json").json() for i in (mine["id"], his["id"])]
    assert tables[0].pop("study") != tables[1].pop("study")
    assert tables[0] == tables[1]  # the same numbers


# --- re-run after cancel (or failure) -------------------------------------------------------------------


def test_a_canceled_study_submitted_again_runs_again_under_its_id(api):
    """A canceled study used to be the answer to its spec forever."""
    client, alice, _, ref = api
    job = submit(client, alice, http_study(ref, realizations=2)).json()
    first_messages = {t.task_id for t in sent_for(client, job["id"])}
    assert client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=alice).json()["status"] == "canceled"
    r = submit(client, alice, http_study(ref, realizations=2))
    again = r.json()
    assert again["id"] == job["id"]
    assert "idempotent-replayed" not in r.headers
    assert again["status"] == "queued"
    assert again["finished_at"] is None
    assert again["progress"]["runs"]["queued"] == 2
    new_messages = {t.task_id for t in sent_for(client, job["id"])} - first_messages
    assert new_messages  # fresh messages, with ids of their own
    finish(client, job["id"])
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "succeeded"
    # A succeeded study is final: the same spec is that study, not run again.
    replay = submit(client, alice, http_study(ref, realizations=2))
    assert replay.headers["idempotent-replayed"] == "true"
    assert problem(client.post(f"/api/v1/studies/{job['id']}/rerun", headers=alice), 409)["study_status"] == "succeeded"


def test_rerun_endpoint_runs_a_failed_study_again_for_its_owner_only(api, monkeypatch):
    import archive.execute

    client, alice, bob, ref = api
    job = submit(client, alice, http_study(ref, realizations=2)).json()
    rerun = f"/api/v1/studies/{job['id']}/rerun"
    conflict = problem(client.post(rerun, headers=alice), 409)
    assert conflict["type"] == "urn:sledyne:problem:conflict"
    assert conflict["study_status"] == "queued"
    assert problem(client.post("/api/v1/studies/987654/rerun", headers=alice), 404)["detail"] == "no study 987654"
    assert problem(client.post(rerun), 401)["type"] == "urn:sledyne:problem:unauthorized"

    def broken(*_, **__):
        raise RuntimeError("the ride kernel broke")

    archive_ = client.app.state.archive
    with monkeypatch.context() as patch:
        patch.setattr(archive.execute, "run_chunk", broken)
        work(archive_, study_id=job["id"])
    reduce(archive_, job["id"])
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "failed"
    assert problem(client.post(rerun, headers=bob), 403)["type"] == "urn:sledyne:problem:forbidden"
    r = client.post(rerun, headers=alice)
    assert r.status_code == 202, r.text
    assert r.headers["location"] == f"/api/v1/jobs/{job['id']}"
    assert r.json()["status"] == "queued"
    assert r.json()["links"]["tables"] is None  # the failed attempt's tables are gone
    runs = client.get(f"/api/v1/studies/{job['id']}/runs", headers=alice).json()["items"]
    assert [(r["status"], r["attempt"], r["error"]) for r in runs] == [("queued", 0, None)] * 2
    finish(client, job["id"])
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "succeeded"


# --- delete ----------------------------------------------------------------------------------------------


def test_delete_is_the_owners_after_cancel_and_the_study_is_gone(api):
    client, alice, bob, ref = api
    r = submit(client, alice | {"Idempotency-Key": "k-1"}, http_study(ref, realizations=2))
    job = r.json()
    runs = run_ids(client, job["id"])
    url = f"/api/v1/studies/{job['id']}"
    assert problem(client.delete(url), 401)["type"] == "urn:sledyne:problem:unauthorized"
    assert problem(client.delete(url, headers=bob), 403)["detail"] == "only the study's owner may delete it"
    assert problem(client.delete("/api/v1/studies/987654", headers=alice), 404)["type"].endswith("not-found")
    live = problem(client.delete(url, headers=alice), 409)
    assert live["cancel"] == f"/api/v1/jobs/{job['id']}/cancel"
    assert "cancel it first" in live["detail"]
    assert client.post(live["cancel"], headers=alice).status_code == 202
    r = client.delete(url, headers=alice)
    assert r.status_code == 204, r.text
    for path in (url, f"{url}/runs", f"{url}/cases", f"{url}/tables", f"/api/v1/jobs/{job['id']}",
                 *(f"/api/v1/runs/{i}" for i in runs)):  # fmt: skip
        assert problem(client.get(path), 404)["type"] == "urn:sledyne:problem:not-found", path
    assert problem(client.delete(url, headers=alice), 404)
    assert client.get("/api/v1/studies").json()["items"] == []
    assert client.get("/api/v1/jobs").json()["items"] == []
    # The spec (even with the same Idempotency-Key) makes a new study; the deleted id is never given again.
    new = submit(client, alice | {"Idempotency-Key": "k-1"}, http_study(ref, realizations=2)).json()
    assert new["id"] > job["id"]
    assert new["status"] == "queued"


def test_delete_keeps_what_another_study_shares_and_removes_the_rest(api):
    client, alice, bob, ref = api
    archive = client.app.state.archive
    mine = submit(client, alice, http_study(ref, realizations=2)).json()
    finish(client, mine["id"])
    his = submit(client, bob, http_study(ref, realizations=2)).json()
    reduce(archive, his["id"])
    arrays = [r["arrays_hash"] for r in client.get(f"/api/v1/studies/{mine['id']}/runs").json()["items"]]
    tables = sorted(p.relative_to(archive.table_dir) for p in archive.table_dir.rglob("*.parquet"))
    assert len(tables) == 1  # both studies' per-realization tables: one file (the same content)
    assert all(archive.arrays.exists(h) for h in arrays)
    # Bob's goes: Alice's runs, their arrays and her tables stay (the same content is one file).
    assert client.delete(f"/api/v1/studies/{his['id']}", headers=bob).status_code == 204
    assert all(archive.arrays.exists(h) for h in arrays)
    assert client.get(f"/api/v1/studies/{mine['id']}/runs").json()["items"]
    assert client.get(f"/api/v1/studies/{mine['id']}/tables").status_code == 200
    assert client.get(f"/api/v1/studies/{mine['id']}/realizations").status_code == 200
    # Alice's goes: nothing references the runs or the files any more, so they go at once.
    assert client.delete(f"/api/v1/studies/{mine['id']}", headers=alice).status_code == 204
    assert not any(archive.arrays.exists(h) for h in arrays)
    assert list(archive.table_dir.rglob("*.parquet")) == []
    assert archive.list_runs().items == []
    assert archive.list_artifacts().items == []
    assert client.get(f"/api/v1/models/{ref.removeprefix('archive:')}").status_code == 200  # models stay


def test_a_run_deleted_while_it_computes_is_dropped_quietly(api, monkeypatch):
    """A canceled study deleted while a worker still computes one of its runs: the run's row is gone,
    the worker's heartbeat says stop, its late failure report finds nothing and raises nothing."""
    import archive.execute

    client, alice, _, ref = api
    store = client.app.state.archive
    job = submit(client, alice, http_study(ref, realizations=2)).json()
    run = store.claim_next("test-worker", study_id=job["id"])
    deleted = []

    def deleted_meanwhile(*_, **__):
        assert client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=alice).status_code == 202
        assert client.delete(f"/api/v1/studies/{job['id']}", headers=alice).status_code == 204
        deleted.append(store.heartbeat(run.id, "test-worker"))
        raise RuntimeError("interrupted")

    monkeypatch.setattr(archive.execute, "run_chunk", deleted_meanwhile)
    assert archive.execute.execute(store, run.id, "test-worker") is False
    assert deleted == [False]  # the heartbeat said stop
    assert archive.execute.execute(store, run.id, "test-worker") is False  # claimed, then deleted


# --- the migration --------------------------------------------------------------------------------------


def test_the_migration_gives_existing_studies_their_identity(settings):
    """Studies made at revision 0002 (one per spec) get their owner-and-spec identity, keep their ids,
    and the next id is still above every id given before."""
    from archive.identity import study_identity

    engine = db.make_engine(settings.database_url)
    now = "2026-01-01 00:00:00"
    insert = text(
        "INSERT INTO studies (content_hash, spec, spec_format, status, n_cases, n_runs, created_at, owner)"
        " VALUES (:h, '{}', 'json', 'succeeded', 0, 0, :t, :o)"
    )
    try:
        db.upgrade(engine, "0002")
        with engine.begin() as c:
            for h, owner in (("a", "alice"), ("b", None), ("c", "bob")):
                c.execute(insert, {"h": h, "t": now, "o": owner})
            c.execute(text("DELETE FROM studies WHERE content_hash = 'c'"))  # the newest
        db.upgrade(engine)
        with engine.begin() as c:
            rows = c.execute(text("SELECT id, content_hash, owner, identity_hash FROM studies ORDER BY id")).all()
            assert [(h, o, i) for _, h, o, i in rows] == [
                ("a", "alice", study_identity("a", "alice")),
                ("b", None, study_identity("b", None)),
            ]
            c.execute(  # one spec, two owners
                text(
                    "INSERT INTO studies (content_hash, identity_hash, spec, spec_format, status, n_cases, n_runs,"
                    " created_at, owner) VALUES ('a', :i, '{}', 'json', 'queued', 0, 0, :t, 'bob')"
                ),
                {"i": study_identity("a", "bob"), "t": now},
            )
            newest = c.scalar(text("SELECT max(id) FROM studies"))
            assert newest == rows[-1][0] + 2  # the deleted study's id was not given again
    finally:
        engine.dispose()


def test_a_study_whose_every_ride_diverged_is_not_run_again(api):
    """Failed with every run succeeded (``archive.reduce.mark_outcome``: all rides diverged): the same
    inputs and seeds diverge again, so it is final like a succeeded study."""
    client, alice, _, ref = api
    job = submit(client, alice, http_study(ref, realizations=2)).json()
    finish(client, job["id"])
    with client.app.state.archive._write() as s:  # what mark_outcome writes for an all-diverged study
        s.execute(text("UPDATE studies SET status = 'failed' WHERE id = :i"), {"i": job["id"]})
    conflict = problem(client.post(f"/api/v1/studies/{job['id']}/rerun", headers=alice), 409)
    assert "diverged" in conflict["detail"]
    replay = submit(client, alice, http_study(ref, realizations=2))
    assert (replay.json()["id"], replay.headers["idempotent-replayed"]) == (job["id"], "true")
    assert replay.json()["status"] == "failed"


# --- sledyne study delete ----------------------------------------------------------------------------


def test_cli_study_delete_has_the_apis_retention(api, monkeypatch, capsys):
    """``sledyne study delete ID`` (there was no way to delete a study from the CLI): refused while the
    study runs (exit 2, naming the cancel), then the study goes, its shared runs stay with the other
    owner's study, and once the last study is deleted its runs' files go too."""
    from cli.main import main

    client, alice, bob, ref = api
    archive = client.app.state.archive
    monkeypatch.setenv("SLEDYNE_DATABASE_URL", archive.settings.database_url)
    out = str(archive.settings.data_dir)
    mine = submit(client, alice, http_study(ref, realizations=2)).json()
    assert main(["study", "delete", str(mine["id"]), "--out", out]) == 2
    assert "cancel it first (--cancel" in capsys.readouterr().err
    assert client.get(f"/api/v1/studies/{mine['id']}").status_code == 200  # untouched
    finish(client, mine["id"])
    his = submit(client, bob, http_study(ref, realizations=2)).json()
    reduce(archive, his["id"])
    arrays = [r["arrays_hash"] for r in client.get(f"/api/v1/studies/{mine['id']}/runs").json()["items"]]
    assert main(["study", "delete", str(his["id"]), "--out", out]) == 0
    assert f"deleted study {his['id']}" in capsys.readouterr().out
    assert client.get(f"/api/v1/studies/{his['id']}").status_code == 404
    assert all(archive.arrays.exists(h) for h in arrays)  # Alice's study still links them
    assert main(["study", "delete", str(mine["id"]), "--out", out]) == 0
    assert not any(archive.arrays.exists(h) for h in arrays)
    assert list(archive.table_dir.rglob("*.parquet")) == []
    assert main(["study", "delete", str(mine["id"]), "--out", out]) == 2
    assert f"no study {mine['id']}" in capsys.readouterr().err
    assert main(["study", "delete", "seven", "--out", out]) == 2


def test_cli_study_delete_cancel_deletes_a_live_study(api, monkeypatch):
    from cli.main import main

    client, alice, _, ref = api
    archive = client.app.state.archive
    monkeypatch.setenv("SLEDYNE_DATABASE_URL", archive.settings.database_url)
    monkeypatch.setenv("SLEDYNE_DATA_DIR", str(archive.settings.data_dir))  # the archive, without --out
    job = submit(client, alice, http_study(ref, realizations=2)).json()
    assert main(["study", "delete", str(job["id"]), "--cancel"]) == 0
    assert client.get(f"/api/v1/jobs/{job['id']}").status_code == 404
    assert archive.list_runs().items == []


# --- the loads format's one name -------------------------------------------------------------------------


def test_loads_bulk_data_is_bdf_and_nastran_is_its_deprecated_alias(tmp_path):
    """One name for NASTRAN bulk data, ``bdf``, as in ``sledyne export --format bdf`` and
    ``POST /models?format=bdf`` (the loads were ``?format=nastran`` only); ``nastran`` still answers,
    the same bytes and ETag, marked deprecated with its successor."""
    with api_client(tmp_path / "data") as (client, key, _):
        headers = {"X-API-Key": key}
        job = submit(client, headers, http_study(upload_deck(client, key)["ref"], realizations=2)).json()
        finish(client, job["id"])
        url = f"/api/v1/studies/{job['id']}/cases/0/realizations/1/loads"
        bdf = client.get(url, params={"format": "bdf"})
        old = client.get(url, params={"format": "nastran"})
        assert bdf.status_code == old.status_code == 200, (bdf.text, old.text)
        assert bdf.content == old.content
        assert bdf.content.count(b"FORCE*") > 0
        assert bdf.headers["etag"] == old.headers["etag"]
        assert "deprecation" not in bdf.headers
        assert old.headers["deprecation"] == "true"
        assert old.headers["link"].endswith('format=bdf>; rel="successor-version"')
        assert client.get(url, headers={"Accept": "text/plain"}).content == bdf.content
        assert problem(client.get(url, params={"format": "fem"}), 422)["errors"][0]["field"] == "format"
        spec = client.get("/api/v1/openapi.json").json()
        loads = spec["paths"]["/api/v1/studies/{study_id}/cases/{case}/realizations/{realization}/loads"]["get"]
        (param,) = [p for p in loads["parameters"] if p["name"] == "format"]
        assert "deprecated name of bdf" in param["description"]
