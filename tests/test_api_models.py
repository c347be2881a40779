"""Models over HTTP: upload (deck, multipart, native, modal), validation, limits, keys, ownership, and
modes computed once and served with an ETag."""

import json

import numpy as np
import pytest
from service_support import DECK, SLIPPER_GRIDS, api_client, upload_deck


@pytest.fixture
def api(tmp_path):
    with api_client(tmp_path / "data", max_model_bytes=200_000) as c:
        yield c


def test_a_deck_is_stored_once_by_content_and_named_by_its_hash(api):
    client, key, _ = api
    first = upload_deck(client, key)
    assert first["kind"] == "structural"
    assert first["format"] == "bdf"
    assert first["units"] == "in-lbf-s"
    assert first["ref"] == "archive:" + first["content_hash"]
    r = client.post("/api/v1/models", files={"file": ("sled.bdf", DECK.read_bytes())}, headers={"X-API-Key": key})
    assert r.status_code == 200
    assert r.json()["id"] == first["id"]  # the same content: the same model
    assert r.headers["location"] == f"/api/v1/models/{first['content_hash']}"
    for ref in (first["id"], first["content_hash"]):
        assert client.get(f"/api/v1/models/{ref}").json()["id"] == first["id"]
    doc = client.get(f"/api/v1/models/{first['id']}/document")
    assert doc.content == DECK.read_bytes()
    assert doc.headers["etag"] == f'"{first["content_hash"]}"'
    again = client.get(f"/api/v1/models/{first['id']}/document", headers={"If-None-Match": doc.headers["etag"]})
    assert again.status_code == 304


def test_native_and_modal_models(api, tmp_path):
    from solver.fe.io import load_model
    from solver.fe.modal_model import build_modal_model

    client, key, _ = api
    model = load_model(DECK)
    native = client.post("/api/v1/models", json=json.loads(model.model_dump_json()), headers={"X-API-Key": key})
    assert native.status_code == 201
    assert native.json()["kind"] == "structural"
    assert native.json()["format"] == "json"
    modal, _ = build_modal_model(model, SLIPPER_GRIDS, 6)
    r = client.post(
        "/api/v1/models",
        content=modal.model_dump_json(),
        headers={"X-API-Key": key, "Content-Type": "application/json"},
    )
    assert r.status_code == 201
    assert r.json()["kind"] == "modal"
    modes = client.get(f"/api/v1/models/{r.json()['id']}/modes").json()
    assert modes["frequencies_hz"] == modal.frequencies_hz
    assert len(modes["shapes"]) == 6


def test_malformed_models_are_422_naming_the_problem(api):
    client, key, _ = api
    h = {"X-API-Key": key, "Content-Type": "text/plain"}
    bad_card = client.post(
        "/api/v1/models", content=b"GRID    1               0.      0.      0.\nCFOO    1       2\n", headers=h
    )
    assert bad_card.status_code == 422
    assert bad_card.headers["content-type"] == "application/problem+json"
    assert "CFOO" in bad_card.json()["detail"]
    for body, ctype in (
        (b"\xff\xfe\x00", "text/plain"),
        (b"[1, 2", "application/json"),
        (b"{}", "application/json"),
        (b"", "text/plain"),
    ):
        r = client.post("/api/v1/models", content=body, headers={"X-API-Key": key, "Content-Type": ctype})
        assert r.status_code == 422, (body, r.text)
    modal = {
        "frequencies_hz": [1.0],
        "stations": [0.0],
        "masses": [-1.0],
        "generalized_mass": [1.0],
        "phi": [[1.0]],
        "slippers": [],
    }
    r = client.post("/api/v1/models", json=modal, headers={"X-API-Key": key})
    assert r.status_code == 422
    assert any(e["field"] == "masses.0" for e in r.json()["errors"])
    r = client.post("/api/v1/models", content=b"x", headers={"X-API-Key": key, "Content-Type": "image/png"})
    assert r.status_code == 415


def test_oversized_uploads_are_413_before_they_are_read(api):
    client, key, _ = api
    big = b"$ padding\n" * 30_000
    r = client.post("/api/v1/models", content=big, headers={"X-API-Key": key, "Content-Type": "text/plain"})
    assert r.status_code == 413
    assert r.json()["limit"] == 200_000

    def stream():  # no Content-Length: the limit is enforced while reading
        for _ in range(30):
            yield b"$ padding\n" * 1000

    r = client.post("/api/v1/models", content=stream(), headers={"X-API-Key": key, "Content-Type": "text/plain"})
    assert r.status_code == 413


def test_keys_unknown_ids_and_ownership(api, tmp_path):
    from api.keys import create_key, revoke

    client, key, read_key = api
    assert client.post("/api/v1/models", content=DECK.read_bytes()).status_code == 401
    r = client.post("/api/v1/models", content=DECK.read_bytes(), headers={"X-API-Key": "sk_nope_nope"})
    assert r.status_code == 401
    assert r.headers["www-authenticate"].startswith("ApiKey")
    assert client.post("/api/v1/models", content=DECK.read_bytes(), headers={"X-API-Key": read_key}).status_code == 403
    model = upload_deck(client, key)
    assert client.get("/api/v1/models/999").status_code == 404
    assert client.get("/api/v1/models/" + "0" * 64).status_code == 404
    assert client.get("/api/v1/models/not-an-id").status_code == 422
    bob, _ = create_key(client.app.state.archive.engine, "bob")
    assert client.delete(f"/api/v1/models/{model['id']}", headers={"X-API-Key": bob}).status_code == 403
    assert client.delete(f"/api/v1/models/{model['id']}", headers={"X-API-Key": key}).status_code == 204
    assert client.get(f"/api/v1/models/{model['id']}").status_code == 404
    revoked, info = create_key(client.app.state.archive.engine, "carol")
    assert revoke(client.app.state.archive.engine, f"sk_{info.prefix}")
    assert client.post("/api/v1/models", content=DECK.read_bytes(), headers={"X-API-Key": revoked}).status_code == 401


def test_keys_are_stored_as_hashes(api):
    from sqlalchemy import select
    from sqlalchemy.orm import Session

    from api.tables import ApiKey

    client, key, _ = api
    with Session(client.app.state.archive.engine) as s:
        stored = [(r.key_hash, r.prefix) for r in s.scalars(select(ApiKey))]
    assert all(key not in h for h, _ in stored)
    assert all(len(h) == 64 for h, _ in stored)
    assert key.split("_")[1] in [p for _, p in stored]


def test_modes_are_computed_once_and_match_the_solver(api):
    from solver.fe.io import load_model
    from solver.fe.modal import solve_modes
    from solver.fe.modal_model import slipper_constraints

    client, key, _ = api
    model = upload_deck(client, key)
    query = "count=6&slippers=F1:61,F2:63,A1:11,A2:13"
    first = client.get(f"/api/v1/models/{model['id']}/modes?{query}")
    assert first.status_code == 200, first.text
    body = first.json()
    expected = solve_modes(load_model(DECK), 6, constrained=slipper_constraints(SLIPPER_GRIDS))
    np.testing.assert_allclose(body["frequencies_hz"], expected.frequencies_hz, rtol=1e-12)
    np.testing.assert_allclose(body["generalized_mass"], expected.generalized_mass, rtol=1e-12)
    assert 100 < body["frequencies_hz"][0] < 106  # the bundled sled's first mode (about 103.5 Hz)
    shapes = np.asarray(body["shapes"])
    assert shapes.shape == (6, len(body["grids"]), 6)
    archive = client.app.state.archive
    assert len(archive.list_artifacts(model_id=model["id"]).items) == 1
    second = client.get(f"/api/v1/models/{model['id']}/modes?{query}")
    assert second.headers["etag"] == first.headers["etag"]
    assert len(archive.list_artifacts(model_id=model["id"]).items) == 1
    assert (
        client.get(
            f"/api/v1/models/{model['id']}/modes?{query}", headers={"If-None-Match": first.headers["etag"]}
        ).status_code
        == 304
    )
    h5 = client.get(f"/api/v1/models/{model['id']}/modes?{query}", headers={"Accept": "application/x-hdf5"})
    assert h5.status_code == 200
    assert h5.content[:4] == b"\x89HDF"
    assert client.get(f"/api/v1/models/{model['id']}/modes?slippers=F1:99999").status_code == 422
    assert client.get(f"/api/v1/models/{model['id']}/modes?slippers=garbage").status_code == 422
    assert client.get(f"/api/v1/models/{model['id']}/modes", headers={"Accept": "image/png"}).status_code == 406


def test_listing_is_cursor_paginated(api):
    client, key, _ = api
    ids = []
    for n in range(3):
        r = client.post(
            "/api/v1/models",
            content=DECK.read_bytes() + f"$ copy {n}\n".encode(),
            headers={"X-API-Key": key, "Content-Type": "text/plain"},
        )
        ids.append(r.json()["id"])
    page = client.get("/api/v1/models?limit=2")
    assert [m["id"] for m in page.json()["items"]] == ids[:2]
    assert 'rel="next"' in page.headers["link"]
    rest = client.get(f"/api/v1/models?limit=2&cursor={page.json()['next_cursor']}").json()
    assert [m["id"] for m in rest["items"]] == ids[2:]
    assert rest["next_cursor"] is None
    assert client.get("/api/v1/models?cursor=bogus").status_code == 422
    assert client.get("/api/v1/models?limit=0").status_code == 422
