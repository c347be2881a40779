"""What the service must not leak or let linger (issue 17): ids never reused, run errors in summary for
readers and in full for owners, revocation at once across processes, Host and CORS allow-lists."""

from __future__ import annotations

import pytest
from service_support import DECK, api_client, upload_deck
from sqlalchemy import text

from archive import db


@pytest.fixture
def api(tmp_path):
    with api_client(tmp_path / "data") as c:
        yield c


# --- ids are never reused -------------------------------------------------------------------------------


def _upload(client, key: str, body: bytes) -> dict:
    r = client.post("/api/v1/models", content=body, headers={"X-API-Key": key, "Content-Type": "text/plain"})
    assert r.status_code == 201, r.text
    return r.json()


def test_a_deleted_models_id_names_no_other_model(api):
    """Deleting the newest model and uploading another used to hand the new one the deleted id (SQLite
    rowid reuse): a stored ``/models/2`` then meant another sled."""
    client, key, _ = api
    first = upload_deck(client, key)
    second = _upload(client, key, DECK.read_bytes() + b"$ a second sled\n")
    assert client.delete(f"/api/v1/models/{second['id']}", headers={"X-API-Key": key}).status_code == 204
    third = _upload(client, key, DECK.read_bytes() + b"$ a third sled\n")
    assert third["id"] > second["id"] > first["id"]
    assert client.get(f"/api/v1/models/{second['id']}").status_code == 404


def test_the_migration_keeps_every_row_and_stops_reuse(settings):
    """An archive made at revision 0001 (ids reusable on SQLite) is upgraded with its rows, their ids and
    their references intact; afterwards a deleted id is not given again (PostgreSQL: never was)."""
    engine = db.make_engine(settings.database_url)
    now = "2026-01-01 00:00:00"
    try:
        db.upgrade(engine, "0001")
        with engine.begin() as c:
            for h in ("a", "b", "c"):
                c.execute(
                    text("INSERT INTO models (content_hash, format, document, created_at) VALUES (:h, 'bdf', 'x', :t)"),
                    {"h": h, "t": now},
                )
            c.execute(
                text(
                    "INSERT INTO studies (content_hash, spec, spec_format, status, n_cases, n_runs, created_at)"
                    " VALUES ('s', '{}', 'json', 'queued', 1, 1, :t)"
                ),
                {"t": now},
            )
            study = c.scalar(text("SELECT id FROM studies"))
            c.execute(
                text("INSERT INTO cases (study_id, \"index\", parameters, content_hash) VALUES (:s, 0, '{}', 'c')"),
                {"s": study},
            )
            model_b = c.scalar(text("SELECT id FROM models WHERE content_hash = 'b'"))
            c.execute(
                text(
                    "INSERT INTO artifacts (content_hash, kind, path, size, media_type, model_id, study_id, created_at)"
                    " VALUES ('f', 'modes', 'p', 1, 'application/json', :m, :s, :t)"
                ),
                {"m": model_b, "s": study, "t": now},
            )
            newest = c.scalar(text("SELECT max(id) FROM models"))
            c.execute(text("DELETE FROM models WHERE id = :i"), {"i": newest})
        db.upgrade(engine)
        assert db.current_revision(engine) == db.head_revision()
        with engine.begin() as c:
            assert c.scalar(text("SELECT count(*) FROM cases")) == 1  # the rebuild did not cascade
            assert c.execute(text("SELECT model_id, study_id FROM artifacts")).one() == (model_b, study)
            c.execute(
                text("INSERT INTO models (content_hash, format, document, created_at) VALUES ('d', 'bdf', 'x', :t)"),
                {"t": now},
            )
            d = c.scalar(text("SELECT id FROM models WHERE content_hash = 'd'"))
            c.execute(text("DELETE FROM models WHERE id = :i"), {"i": d})
            c.execute(
                text("INSERT INTO models (content_hash, format, document, created_at) VALUES ('e', 'bdf', 'x', :t)"),
                {"t": now},
            )
            assert c.scalar(text("SELECT id FROM models WHERE content_hash = 'e'")) > d
            if engine.dialect.name == "sqlite":
                assert c.scalar(text("PRAGMA foreign_keys")) == 1  # back on for the pooled connection
    finally:
        engine.dispose()


# --- run errors: a summary for readers, the whole for owners --------------------------------------------


def _failed_run(client, key: str, monkeypatch) -> tuple[int, int]:
    """A study of alice's with one run failed in the worker's code path by an exception whose message
    names a server path."""
    from service_support import http_study

    import archive.execute

    def broken(*_, **__):
        open("/srv/sledyne-secret/arrays/missing.h5")  # noqa: SIM115 - raises

    model = upload_deck(client, key)
    job = client.post("/api/v1/studies", json=http_study(model["ref"]), headers={"X-API-Key": key}).json()
    store = client.app.state.archive
    run = store.claim_next("test-worker", study_id=job["id"])
    monkeypatch.setattr(archive.execute, "run_chunk", broken)
    assert archive.execute.execute(store, run.id, "test-worker") is False
    return job["id"], run.id


def test_run_errors_are_summaries_for_readers_and_whole_for_owners(api, monkeypatch, caplog):
    from api.jobs import _error

    client, key, read_key = api
    with caplog.at_level("ERROR", logger="archive.execute"):
        study_id, run_id = _failed_run(client, key, monkeypatch)
    logged = [r for r in caplog.records if r.name == "archive.execute"]
    assert logged and logged[0].exc_info is not None  # the worker's log has the traceback
    owner = client.get(f"/api/v1/runs/{run_id}", headers={"X-API-Key": key}).json()["error"]
    assert "Traceback" in owner["traceback"]
    assert "/srv/sledyne-secret/arrays/missing.h5" in owner["message"]
    for headers in ({}, {"X-API-Key": read_key}):  # anonymous, and another owner's key
        r = client.get(f"/api/v1/runs/{run_id}", headers=headers)
        assert "/srv/" not in r.text
        error = r.json()["error"]
        assert "traceback" not in error
        assert error["type"] == "FileNotFoundError"
        assert error["detail"] == "[Errno 2] No such file or directory: '…/missing.h5'"
        listed = client.get(f"/api/v1/studies/{study_id}/runs?status=failed", headers=headers).json()["items"]
        assert listed[0]["error"] == error
    listed = client.get(f"/api/v1/studies/{study_id}/runs?status=failed", headers={"X-API-Key": key}).json()
    assert listed["items"][0]["error"] == owner
    store = client.app.state.archive
    job_error = _error(store, store.get_study(study_id))  # what a failed job shows anyone
    assert "/srv/" not in str(job_error)
    assert job_error["failed_runs"][0]["detail"].endswith("'…/missing.h5'")


# --- revocation is immediate, in every API process --------------------------------------------------------


def test_a_revoked_key_is_refused_at_once_by_another_api_process(tmp_path):
    """Two API applications on one archive (two server processes): a key revoked through one (or the
    CLI) is refused by the other's very next request — there used to be a 10 s cache per process."""
    from fastapi.testclient import TestClient
    from service_support import RecordingBroker, api_settings

    from api.keys import create_key, revoke
    from api.main import create_app

    apps = [create_app(api_settings(tmp_path / "data")) for _ in range(2)]
    for app in apps:
        app.state.celery = RecordingBroker(app.state.settings)
    key, info = create_key(apps[0].state.archive.engine, "alice")
    with TestClient(apps[0]) as first, TestClient(apps[1]) as second:
        for client in (first, second):
            assert client.get("/api/v1/models", headers={"X-API-Key": key}).status_code == 200
        assert revoke(apps[1].state.archive.engine, info.prefix)
        for client in (first, second):
            r = client.get("/api/v1/models", headers={"X-API-Key": key})
            assert r.status_code == 401, r.text
            assert r.headers["content-type"] == "application/problem+json"
            assert r.json()["detail"] == "unknown or revoked API key"


# --- Host allow-list and CORS ---------------------------------------------------------------------------


@pytest.fixture
def loopback(tmp_path):
    """An API with the default allow-lists (loopback only), and a TestClient addressing it as 127.0.0.1."""
    from fastapi.testclient import TestClient
    from service_support import RecordingBroker

    from api.main import create_app
    from api.settings import ApiSettings

    app = create_app(ApiSettings(data_dir=tmp_path / "data", broker_url="redis://127.0.0.1:9/0"))
    app.state.celery = RecordingBroker(app.state.settings)
    with TestClient(app, base_url="http://127.0.0.1:8000") as client:
        yield client


def test_only_loopback_host_names_are_served_by_default(loopback):
    for host in ("127.0.0.1:8000", "localhost", "LOCALHOST:8123", "[::1]:8000", "127.0.0.1"):
        assert loopback.get("/api/v1/health", headers={"Host": host}).status_code == 200, host
    for host in ("evil.example.com", "evil.example.com:8000", "127.0.0.1.evil.example", "[::2]", "", "a b"):
        r = loopback.get("/api/v1/models", headers={"Host": host})
        assert r.status_code == 400, host
        assert r.headers["content-type"] == "application/problem+json"
        assert r.json()["type"] == "urn:sledyne:problem:host-not-allowed"
        assert "SLEDYNE_ALLOWED_HOSTS" in r.json()["detail"]


def test_cors_allows_loopback_pages_only_by_default(loopback):
    for origin in ("http://127.0.0.1:8080", "http://localhost:3000", "http://[::1]:8080", "http://localhost"):
        r = loopback.get("/api/v1/health", headers={"Origin": origin})
        assert r.headers.get("access-control-allow-origin") == origin, origin
        pre = loopback.options(
            "/api/v1/studies",
            headers={"Origin": origin, "Access-Control-Request-Method": "POST",
                     "Access-Control-Request-Headers": "x-api-key, content-type"},
        )  # fmt: skip
        assert pre.status_code == 200, origin
        assert "x-api-key" in pre.headers["access-control-allow-headers"].lower()
        assert "access-control-allow-credentials" not in pre.headers
    for origin in ("https://evil.example.com", "http://127.0.0.1.evil.example", "http://localhost.evil:80"):
        r = loopback.get("/api/v1/health", headers={"Origin": origin})
        assert "access-control-allow-origin" not in r.headers, origin
        pre = loopback.options("/api/v1/studies", headers={"Origin": origin, "Access-Control-Request-Method": "POST"})
        assert pre.status_code == 400, origin


def test_hosts_and_origins_are_settings(tmp_path, monkeypatch):
    from fastapi.testclient import TestClient

    from api.main import create_app
    from api.settings import ApiSettings

    monkeypatch.setenv("SLEDYNE_ALLOWED_HOSTS", "sled.example.org, *.range.example.org")
    monkeypatch.setenv("SLEDYNE_CORS_ORIGINS", "https://sled.example.org")
    settings = ApiSettings(data_dir=tmp_path / "data", broker_url="redis://127.0.0.1:9/0")
    assert settings.allowed_hosts == ["sled.example.org", "*.range.example.org"]
    assert settings.cors_origins == ["https://sled.example.org"]
    with TestClient(create_app(settings), base_url="https://sled.example.org") as client:
        assert client.get("/api/v1/health").status_code == 200
        assert client.get("/api/v1/health", headers={"Host": "a.range.example.org"}).status_code == 200
        assert client.get("/api/v1/health", headers={"Host": "127.0.0.1:8000"}).status_code == 400
        ok = client.get("/api/v1/health", headers={"Origin": "https://sled.example.org"})
        assert ok.headers["access-control-allow-origin"] == "https://sled.example.org"
        assert (
            "access-control-allow-origin"
            not in client.get("/api/v1/health", headers={"Origin": "http://localhost:8080"}).headers
        )
    monkeypatch.setenv("SLEDYNE_CORS_ORIGINS", "")
    assert ApiSettings(data_dir=tmp_path / "data").cors_origins == []


# --- sledyne apikey create against a new archive ----------------------------------------------------------


def test_apikey_create_warns_when_the_archive_is_new(tmp_path, monkeypatch, capsys):
    """A key created against a fresh archive (another directory than the server's) landed there
    silently; now ``create`` names the archive it wrote to and warns when it was empty."""
    from cli.main import main

    monkeypatch.delenv("SLEDYNE_DATABASE_URL", raising=False)
    data = tmp_path / "elsewhere"
    assert main(["apikey", "--data", str(data), "create", "alice"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("sk_")
    assert f"stored in the archive sqlite:///{data}/archive.sqlite3" in err
    assert "warning: this archive had no keys, models or studies" in err
    assert "SLEDYNE_DATA_DIR or SLEDYNE_DATABASE_URL" in err
    # The archive now has a key: the second key is made without the warning.
    assert main(["apikey", "--data", str(data), "create", "bob"]) == 0
    assert "warning" not in capsys.readouterr().err
    # A served archive (its keys, a model): no warning either.
    with api_client(tmp_path / "served") as (client, key, _):
        upload_deck(client, key)
    assert main(["apikey", "--data", str(tmp_path / "served"), "create", "carol"]) == 0
    assert "warning" not in capsys.readouterr().err
