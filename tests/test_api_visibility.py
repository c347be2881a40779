"""Visibility (issue 17): a model or study is private (its owner's) or shared (every key's), set at
upload or submission and changeable by its owner; where reading needs a key, a key reads only what
its owner may see — everywhere: the resource, its listings, its results, its runs, the models a
submission may name — and ``?owner=`` filters listings. Where reading is open, nothing is hidden
(anonymous reads as before). On SQLite and PostgreSQL (the ``settings`` fixture)."""

from __future__ import annotations

import pytest
from service_support import DECK, api_client, http_study, upload_deck
from sqlalchemy import text

from api.keys import create_key
from archive import db
from archive.execute import work
from archive.reduce import reduce

PROBLEM = "application/problem+json"


@pytest.fixture
def guarded(settings):
    """(client, {name: headers}, alice's private model ref) with SLEDYNE_READ_REQUIRES_KEY."""
    with api_client(settings.data_dir, database_url=settings.database_url, read_requires_key=True) as (
        client,
        key,
        _,
    ):
        engine = client.app.state.archive.engine
        keys = {"alice": key, **{name: create_key(engine, name)[0] for name in ("bob", "carol")}}
        headers = {name: {"X-API-Key": k} for name, k in keys.items()}
        yield client, headers, upload_deck(client, key)["ref"]


def submit(client, headers, doc, **params):
    r = client.post("/api/v1/studies", json=doc, headers=headers, params=params)
    assert r.status_code == 202, r.text
    return r.json()


def ids(client, path, headers, **params) -> list[int]:
    r = client.get(path, headers=headers, params=params)
    assert r.status_code == 200, r.text
    return [item["id"] for item in r.json()["items"]]


def not_found(r) -> None:
    assert r.status_code == 404, r.text
    assert r.headers["content-type"] == PROBLEM


def test_a_key_reads_only_its_own_and_shared_studies(guarded):
    """Any key used to read every study (and its results, runs and job) even with reading keyed."""
    client, h, ref = guarded
    model = f"/api/v1/models/{ref.removeprefix('archive:')}"
    assert client.patch(model, json={"visibility": "shared"}, headers=h["alice"]).status_code == 200  # for Bob's
    private = submit(client, h["alice"], http_study(ref, realizations=2))
    shared = submit(client, h["alice"], http_study(ref, realizations=1), visibility="shared")
    archive = client.app.state.archive
    work(archive, study_id=private["id"])
    reduce(archive, private["id"])
    alice = client.get(f"/api/v1/studies/{private['id']}", headers=h["alice"]).json()
    assert (alice["visibility"], alice["owner"]) == ("private", "alice")
    runs = ids(client, f"/api/v1/studies/{private['id']}/runs", h["alice"])
    base = f"/api/v1/studies/{private['id']}"
    hidden = [base, f"{base}/cases", f"{base}/runs", f"{base}/tables", f"{base}/realizations",
              f"{base}/cases/0/realizations/0/loads", f"/api/v1/jobs/{private['id']}",
              *(f"/api/v1/runs/{i}" for i in runs), f"/api/v1/runs/{runs[0]}/arrays"]  # fmt: skip
    for path in hidden:
        not_found(client.get(path, headers=h["bob"]))
        assert client.get(path, headers=h["alice"]).status_code == 200, path
    assert client.get(f"/api/v1/studies/{shared['id']}", headers=h["bob"]).json()["visibility"] == "shared"
    assert ids(client, "/api/v1/studies", h["bob"]) == [shared["id"]]
    assert ids(client, "/api/v1/jobs", h["bob"]) == [shared["id"]]
    assert ids(client, "/api/v1/studies", h["alice"]) == [private["id"], shared["id"]]
    # Writes to what one may not see are 404 too (not 403: nothing says the study exists).
    not_found(client.post(f"/api/v1/jobs/{private['id']}/cancel", headers=h["bob"]))
    not_found(client.delete(base, headers=h["bob"]))
    not_found(client.patch(base, json={"visibility": "shared"}, headers=h["bob"]))
    # Bob's own study of the same spec is his (private) study; it shares the runs underneath.
    his = submit(client, h["bob"], http_study(ref, realizations=2))
    assert ids(client, "/api/v1/studies", h["bob"]) == [shared["id"], his["id"]]
    assert ids(client, "/api/v1/studies", h["bob"], owner="me") == [his["id"]]
    assert ids(client, "/api/v1/studies", h["carol"]) == [shared["id"]]
    assert ids(client, "/api/v1/studies", h["carol"], owner="alice") == [shared["id"]]


def test_the_owner_changes_a_studys_visibility(guarded):
    client, h, ref = guarded
    study = submit(client, h["alice"], http_study(ref, realizations=1))
    url = f"/api/v1/studies/{study['id']}"
    not_found(client.get(url, headers=h["bob"]))
    r = client.patch(url, json={"visibility": "shared"}, headers=h["alice"])
    assert r.status_code == 200, r.text
    assert r.json()["visibility"] == "shared"
    assert client.get(url, headers=h["bob"]).status_code == 200
    refused = client.patch(url, json={"visibility": "private"}, headers=h["bob"])
    assert refused.status_code == 403, refused.text
    bad = client.patch(url, json={"visibility": "public"}, headers=h["alice"])
    assert bad.status_code == 422
    assert [e["field"] for e in bad.json()["errors"]] == ["visibility"]
    assert client.patch(url, json={"visibility": "private"}, headers=h["alice"]).json()["visibility"] == "private"
    not_found(client.get(url, headers=h["bob"]))
    # Submitted again by its owner, the study stays as its owner last set it.
    again = client.post("/api/v1/studies", json=http_study(ref, realizations=1), headers=h["alice"],
                        params={"visibility": "shared"})  # fmt: skip
    assert again.headers["idempotent-replayed"] == "true"
    assert client.get(url, headers=h["alice"]).json()["visibility"] == "private"
    bad_query = client.post("/api/v1/studies", json=http_study(ref), headers=h["alice"], params={"visibility": "x"})
    assert [e["field"] for e in bad_query.json()["errors"]] == ["visibility"]


def test_a_private_model_is_its_owners_and_theirs_who_upload_it_too(guarded):
    client, h, ref = guarded
    digest = ref.removeprefix("archive:")
    for path in (f"/api/v1/models/{digest}", f"/api/v1/models/{digest}/document", f"/api/v1/models/{digest}/modes"):
        not_found(client.get(path, headers=h["bob"]))
    assert ids(client, "/api/v1/models", h["bob"]) == []
    assert ids(client, "/api/v1/models", h["alice"], owner="me") == [client.get(
        f"/api/v1/models/{digest}", headers=h["alice"]).json()["id"]]  # fmt: skip
    # Naming a model one may not see is naming no model.
    r = client.post("/api/v1/studies", json=http_study(ref, realizations=1), headers=h["bob"])
    assert r.status_code == 422, r.text
    assert r.json()["errors"][0]["field"] == "base.model"
    assert r.json()["errors"][0]["detail"] == f"case 0: no uploaded model {digest}"  # the first case naming it
    # Bob uploads the same deck: the archive's model (Alice's, private), which he may read from now on.
    mine = client.post("/api/v1/models", content=DECK.read_bytes(),
                       headers=h["bob"] | {"Content-Type": "text/plain"}, params={"visibility": "shared"})  # fmt: skip
    assert mine.status_code == 200, mine.text
    assert (mine.json()["owner"], mine.json()["visibility"]) == ("alice", "private")
    assert client.get(f"/api/v1/models/{digest}", headers=h["bob"]).status_code == 200
    assert submit(client, h["bob"], http_study(ref, realizations=1))["owner"] == "bob"
    not_found(client.get(f"/api/v1/models/{digest}", headers=h["carol"]))
    # Only the owner changes it; shared, every key reads it.
    assert client.patch(f"/api/v1/models/{digest}", json={"visibility": "shared"}, headers=h["bob"]).status_code == 403
    r = client.patch(f"/api/v1/models/{digest}", json={"visibility": "shared"}, headers=h["alice"])
    assert r.status_code == 200, r.text
    assert r.json()["visibility"] == "shared"
    assert len(ids(client, "/api/v1/models", h["carol"])) == 1
    # A model uploaded shared is shared at once.
    other = client.post("/api/v1/models", content=DECK.read_bytes() + b"$ carol's\n",
                        headers=h["carol"] | {"Content-Type": "text/plain"}, params={"visibility": "shared"})  # fmt: skip
    assert other.status_code == 201, other.text
    assert client.get(f"/api/v1/models/{other.json()['content_hash']}", headers=h["bob"]).status_code == 200


def test_open_reading_hides_nothing_as_before(tmp_path):
    """Without SLEDYNE_READ_REQUIRES_KEY, anonymous callers (and every key) read private things."""
    with api_client(tmp_path / "data") as (client, key, _):
        bob, _ = create_key(client.app.state.archive.engine, "bob")
        model = upload_deck(client, key)
        study = submit(client, {"X-API-Key": key}, http_study(model["ref"], realizations=1))
        assert (model["visibility"], study["id"]) == ("private", study["id"])
        for headers in ({}, {"X-API-Key": bob}):
            assert client.get(f"/api/v1/studies/{study['id']}", headers=headers).status_code == 200
            assert client.get(f"/api/v1/models/{model['content_hash']}", headers=headers).status_code == 200
            assert ids(client, "/api/v1/studies", headers) == [study["id"]]
        r = client.get("/api/v1/studies", params={"owner": "me"})
        assert r.status_code == 422
        assert [e["field"] for e in r.json()["errors"]] == ["owner"]
        assert ids(client, "/api/v1/studies", {"X-API-Key": bob}, owner="me") == []


def test_the_migration_shares_what_every_key_read_before(settings):
    """Models and studies made at revision 0004 were read by every key: they become shared."""
    engine = db.make_engine(settings.database_url)
    now = "2026-01-01 00:00:00"
    try:
        db.upgrade(engine, "0004")
        with engine.begin() as c:
            c.execute(text("INSERT INTO models (content_hash, format, document, created_at, owner)"
                           " VALUES ('m', 'bdf', '', :t, 'alice')"), {"t": now})  # fmt: skip
            c.execute(text("INSERT INTO studies (content_hash, identity_hash, spec, spec_format, status, n_cases,"
                           " n_runs, created_at, owner) VALUES ('s', 'i', '{}', 'json', 'queued', 0, 0, :t, 'alice')"),
                      {"t": now})  # fmt: skip
        db.upgrade(engine)
        with engine.begin() as c:
            assert c.execute(text("SELECT visibility FROM models")).scalars().all() == ["shared"]
            assert c.execute(text("SELECT visibility FROM studies")).scalars().all() == ["shared"]
            model_id = c.execute(text("SELECT id FROM models")).scalar()
            c.execute(text("INSERT INTO model_readers (model_id, owner) VALUES (:m, 'bob')"), {"m": model_id})
            c.execute(text("DELETE FROM models"))  # its readers go with it
            assert c.execute(text("SELECT count(*) FROM model_readers")).scalar() == 0
    finally:
        engine.dispose()


def test_a_patch_body_that_is_not_json_is_a_422_naming_body(tmp_path):
    """Found by the long fuzz: FastAPI answered an undecodable PATCH body with a bare, undocumented 400."""
    with api_client(tmp_path / "data") as (client, key, _):
        model = upload_deck(client, key)
        study = submit(client, {"X-API-Key": key}, http_study(model["ref"], realizations=1))
        for url in (f"/api/v1/models/{model['id']}", f"/api/v1/studies/{study['id']}"):
            headers = {"X-API-Key": key, "Content-Type": "application/json"}
            for body, field in ((b"\xff\x1b\x07", "body"), (b"{", "body"), (b'{"visibility": 1}', "visibility")):
                r = client.patch(url, content=body, headers=headers)
                assert r.status_code == 422, (url, body, r.text)
                assert [e["field"] for e in r.json()["errors"]] == [field]
            assert client.patch(url, content=b"{", headers={"Content-Type": "application/json"}).status_code == 401
