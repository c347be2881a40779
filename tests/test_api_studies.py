"""Studies and jobs over HTTP without a queue: submission (202 + Location, one study per spec,
Idempotency-Key), invalid specs as 422 with field paths, portable references only, limits, cancel;
and, after the embedded runner works the study off, every result format with its ETag."""

import io
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from service_support import api_client, http_study, upload_deck

from archive.execute import work
from archive.queue import WORK_ON_STUDY
from archive.reduce import collect, reduce


@pytest.fixture
def api(tmp_path):
    with api_client(tmp_path / "data", max_spec_bytes=50_000, max_cases=20) as (client, key, read_key):
        model = upload_deck(client, key)
        yield client, {"X-API-Key": key}, {"X-API-Key": read_key}, model["ref"]


def submit(client, headers, doc, **kw):
    return client.post("/api/v1/studies", json=doc, headers=headers, **kw)


def test_submission_is_202_with_the_job_and_one_study_per_spec(api):
    client, h, _, ref = api
    r = submit(client, h, http_study(ref))
    assert r.status_code == 202, r.text
    job = r.json()
    assert r.headers["location"] == f"/api/v1/jobs/{job['id']}"
    assert r.headers["retry-after"] == "1"
    assert job["status"] == "queued"
    assert job["progress"] == {
        "done": 0, "total": 8, "unit": "rides", "rate_per_s": None,
        "runs": {"queued": 4, "running": 0, "succeeded": 0, "failed": 0, "canceled": 0},
    }  # fmt: skip
    sent = client.app.state.celery.sent
    assert [t.name for t in sent] == [WORK_ON_STUDY] * 4
    assert len({t.task_id for t in sent}) == 4
    # The same content, as YAML and with another key order: the same study, nothing published again.
    doc = http_study(ref)
    text = yaml.safe_dump(dict(reversed(list(doc.items()))))
    again = client.post("/api/v1/studies", content=text, headers=h | {"Content-Type": "application/yaml"})
    assert again.status_code == 202
    assert again.json()["id"] == job["id"]
    assert again.headers["idempotent-replayed"] == "true"
    assert len(sent) == 4
    assert len(client.get("/api/v1/studies").json()["items"]) == 1
    study = client.get(f"/api/v1/studies/{job['id']}").json()
    assert study["spec"]["base"]["model"] == ref
    assert study["n_runs"] == 4
    assert study["realizations"] == 4


def test_idempotency_key_replays_and_refuses_another_spec(api):
    client, h, _, ref = api
    first = submit(client, h | {"Idempotency-Key": "k-1"}, http_study(ref))
    replay = submit(client, h | {"Idempotency-Key": "k-1"}, http_study(ref))
    assert replay.json()["id"] == first.json()["id"]
    assert replay.headers["idempotent-replayed"] == "true"
    other = submit(client, h | {"Idempotency-Key": "k-1"}, http_study(ref, realizations=2))
    assert other.status_code == 422
    assert other.json()["errors"][0]["field"] == "Idempotency-Key"


def test_invalid_specs_are_422_with_the_offending_field(api):
    client, h, _, ref = api
    doc = http_study(ref)
    doc["base"]["slippers"]["stiffness"] = -1
    doc["realizations"] = 0
    r = submit(client, h, doc)
    assert r.status_code == 422
    assert r.headers["content-type"] == "application/problem+json"
    fields = {e["field"]: e for e in r.json()["errors"]}
    assert fields["base.slippers.stiffness"]["pointer"] == "/base/slippers/stiffness"
    assert "realizations" in fields
    doc = http_study(ref)
    doc["grid"][0]["path"] = "slippers.nonsense"
    r = submit(client, h, doc)
    assert r.status_code == 422
    assert "nonsense" in r.json()["detail"]
    for body, ctype in ((b"{", "application/json"), (b"[1]", "application/json"), (b"a: [1", "application/yaml"),
                        (b'{"x": NaN}', "application/json")):  # fmt: skip
        assert client.post("/api/v1/studies", content=body, headers=h | {"Content-Type": ctype}).status_code == 422, (
            body
        )
    bomb = b"a: &a [1, 1]\nb: &b [*a, *a]\nc: [*b, *b]\n"
    r = client.post("/api/v1/studies", content=bomb, headers=h | {"Content-Type": "application/yaml"})
    assert r.status_code == 422
    assert "alias" in r.json()["detail"]
    assert client.post("/api/v1/studies", content=b"x", headers=h | {"Content-Type": "text/csv"}).status_code == 415


def test_a_study_names_archived_models_never_server_paths(api, tmp_path):
    client, h, _, ref = api
    doc = http_study(ref)
    doc["base"]["model"] = "/etc/passwd"
    r = submit(client, h, doc)
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "base.model"
    doc["base"]["model"] = "archive:" + "0" * 64
    assert "no uploaded model" in submit(client, h, doc).json()["detail"]
    doc = http_study(ref)
    doc["grid"].append({"name": "sled", "path": "model", "values": [ref, "examples/mx_forebody_a.bdf"]})
    r = submit(client, h, doc)
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "grid.1.values"
    doc = http_study(ref)
    doc["base"]["profile"] = {"kind": "measured", "path": "/etc/hosts"}
    assert submit(client, h, doc).json()["errors"][0]["field"] == "base.profile.path"
    assert client.app.state.celery.sent == []


def test_limits_keys_and_unknown_jobs(api):
    client, h, read, ref = api
    doc = http_study(ref)
    doc["grid"][0]["values"] = [float(4e5 + i) for i in range(25)]
    r = submit(client, h, doc)
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "grid"
    doc = http_study(ref)
    doc["description"] = "x" * 60_000
    assert submit(client, h, doc).status_code == 413
    assert submit(client, {}, http_study(ref)).status_code == 401
    assert submit(client, read, http_study(ref)).status_code == 403
    assert submit(client, {"X-API-Key": "wrong"}, http_study(ref)).status_code == 401
    for path in ("/api/v1/jobs/12345", "/api/v1/studies/12345", "/api/v1/studies/12345/tables", "/api/v1/runs/12345"):
        r = client.get(path)
        assert r.status_code == 404, path
        assert r.json()["type"] == "urn:sledyne:problem:not-found", path
    assert client.get("/api/v1/jobs/abc").status_code == 422


def test_cancel_is_immediate_for_queued_work_and_refused_when_finished(api):
    from api.keys import create_key

    client, h, _, ref = api
    job = submit(client, h, http_study(ref)).json()
    bob, _ = create_key(client.app.state.archive.engine, "bob")
    assert client.post(f"/api/v1/jobs/{job['id']}/cancel", headers={"X-API-Key": bob}).status_code == 403
    r = client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=h)
    assert r.status_code == 202
    assert r.json()["status"] == "canceled"
    assert r.json()["progress"]["runs"]["canceled"] == 4
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "canceled"
    # A worker that gets the messages now finds nothing to do.
    assert work(client.app.state.archive, study_id=job["id"]) == 0
    other = submit(client, h, http_study(ref, realizations=2)).json()
    work(client.app.state.archive, study_id=other["id"])
    reduce(client.app.state.archive, other["id"])
    assert client.post(f"/api/v1/jobs/{other['id']}/cancel", headers=h).status_code == 409


@pytest.fixture
def finished(api):
    """A study worked off by the embedded runner (the same task body the workers run) and reduced."""
    client, h, _, ref = api
    job = submit(client, h, http_study(ref)).json()
    archive = client.app.state.archive
    work(archive, study_id=job["id"])
    # Before the reduce step the job is still running (the tables are not there yet) …
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["stage"] == "reduce"
    assert client.get(f"/api/v1/studies/{job['id']}/tables").status_code == 409
    reduce(archive, job["id"])
    return client, job["id"]


def test_the_finished_job_links_its_results(finished):
    client, study_id = finished
    job = client.get(f"/api/v1/jobs/{study_id}").json()
    assert job["status"] == "succeeded"
    assert job["progress"]["done"] == job["progress"]["total"] == 8
    assert job["finished_at"]
    assert job["links"]["tables"] == f"/api/v1/studies/{study_id}/tables"
    assert job["progress"]["rate_per_s"] > 0
    assert job["links"]["cancel"] is None
    runs = client.get(f"/api/v1/studies/{study_id}/runs?limit=3")
    assert len(runs.json()["items"]) == 3
    assert runs.json()["next_cursor"]
    assert 'rel="next"' in runs.headers["link"]
    run = runs.json()["items"][0]
    assert (run["case"], run["first_realization"], run["realizations"], run["status"]) == (0, 0, 2, "succeeded")
    detail = client.get(f"/api/v1/runs/{run['id']}").json()
    assert detail["inputs"]["ride"]["model"].startswith("archive:")
    assert detail["provenance"]["software"]
    h5 = client.get(run["arrays"])
    assert h5.headers["etag"] == f'"{run["arrays_hash"]}"'
    assert "immutable" in h5.headers["cache-control"]
    cases = client.get(f"/api/v1/studies/{study_id}/cases?limit=1").json()
    assert cases["items"][0]["parameters"] == {"k": 4.8e5}
    assert (
        client.get(f"/api/v1/studies/{study_id}/cases?cursor={cases['next_cursor']}").json()["items"][0]["index"] == 1
    )


def test_tables_in_every_format_are_the_cli_tables(finished):
    from solver.study.tables import CaseData, tables_document

    client, study_id = finished
    results = collect(client.app.state.archive, study_id)
    expected = tables_document(
        [CaseData(c.index, c.parameters, c.arrays) for c in results.cases],
        results.slippers,
        results.dof_names,
        results.units,
    )
    r = client.get(f"/api/v1/studies/{study_id}/tables")
    doc = r.json()
    assert doc["cases"] == json.loads(json.dumps(expected["cases"]))
    assert doc["entropy"] == 7
    assert (
        client.get(f"/api/v1/studies/{study_id}/tables", headers={"If-None-Match": r.headers["etag"]}).status_code
        == 304
    )
    text = client.get(f"/api/v1/studies/{study_id}/tables", headers={"Accept": "text/plain"})
    assert text.headers["content-type"].startswith("text/plain")
    assert "STRAIN ENERGY" in text.text
    csv = client.get(f"/api/v1/studies/{study_id}/tables?format=csv").text.splitlines()
    assert csv[0].startswith('"case","param.k","quantity","n"')
    stats = pq.read_table(io.BytesIO(client.get(f"/api/v1/studies/{study_id}/tables?format=parquet").content))
    row = next(r for r in stats.to_pylist() if r["case"] == 0 and r["quantity"] == "F1.peak_force")
    assert row["mean"] == doc["cases"][0]["statistics"]["F1.peak_force"]["mean"]
    assert client.get(f"/api/v1/studies/{study_id}/tables?format=xml").status_code == 422


def test_per_realization_table_in_parquet_csv_and_json(finished):
    client, study_id = finished
    parquet = client.get(f"/api/v1/studies/{study_id}/realizations")
    table = pq.read_table(io.BytesIO(parquet.content))
    assert table.num_rows == 8
    assert parquet.headers["content-type"] == "application/vnd.apache.parquet"
    rows = client.get(f"/api/v1/studies/{study_id}/realizations?format=json").json()["rows"]
    assert [r["F1.peak_force"] for r in rows] == table.column("F1.peak_force").to_pylist()
    assert client.get(f"/api/v1/studies/{study_id}/realizations", headers={"Accept": "text/csv"}).text.count("\n") == 9


def test_a_history_is_the_realization_ridden_again(finished):
    client, study_id = finished
    archive = client.app.state.archive
    results = collect(archive, study_id)
    case, f1 = results.cases[1], results.slippers.index("F1")
    url = f"/api/v1/studies/{study_id}/cases/1/realizations/3/history"
    full = client.get(f"{url}?every=1")
    assert full.status_code == 200, full.text
    body = full.json()
    assert body["units"]["t"] == "s"
    assert body["units"]["F1_force"] == "lbf"
    force = np.abs(np.asarray(body["columns"]["F1_force"]))
    # Sampled at every step, the history's largest slipper force is the chunk's stored peak, bit for bit.
    assert force.max() == case.arrays["peak_force"][3, f1]
    assert body["columns"]["t"][int(force.argmax())] == case.arrays["peak_time"][3, f1]
    thin = client.get(f"{url}?every=1&max_points=100&columns=t,z_ddot").json()
    assert set(thin["columns"]) == {"t", "z_ddot"}
    assert thin["samples"] <= 100
    assert thin["stride"] > 1
    csv = client.get(f"{url}?format=csv&columns=t,F1_force").text.splitlines()
    assert csv[0] == "t [s],F1_force [lbf]"
    assert len(csv) > 10
    kinds = [a.kind for a in archive.list_artifacts(study_id=None, kind=None).items if a.kind.startswith("history")]
    assert sorted(kinds) == ["history-3-1", "history-3-10"]
    assert client.get(f"{url}?columns=nope").status_code == 422
    assert client.get(f"/api/v1/studies/{study_id}/cases/1/realizations/4/history").status_code == 404
    assert client.get(f"/api/v1/studies/{study_id}/cases/7/realizations/0/history").status_code == 404


def test_inertial_loads_and_deformations_are_table_3s(finished):
    client, study_id = finished
    results = collect(client.app.state.archive, study_id)
    case = results.cases[0]
    base = f"/api/v1/studies/{study_id}/cases/0/realizations/1"
    loads = client.get(f"{base}/loads").json()
    assert [s["slipper"] for s in loads["slippers"]] == results.slippers
    energies = [s["strain_energy"] for s in loads["slippers"]]
    np.testing.assert_allclose(energies, case.arrays["strain_energy"][1], rtol=1e-9)  # ½PᵀGP in the chunk
    assert [s["time"] for s in loads["slippers"]] == case.arrays["peak_time"][1].tolist()
    deck = client.get(f"{base}/loads?format=nastran").text
    assert deck.count("FORCE*") == 4 * len(loads["slippers"][0]["loads"])
    assert "SID 101" in deck
    deformed = client.get(f"{base}/deformations?slipper=A2").json()
    assert list(deformed["slippers"]) == ["A2"]
    assert len(deformed["grids"]) == 53
    a2 = deformed["slippers"]["A2"]
    assert a2["strain_energy"] == energies[results.slippers.index("A2")]
    assert np.asarray(a2["displacements"]).shape == (53, 6)
