"""Work bounded and checked at submit (issue 17): what a worker would only find out after minutes (or
run out of memory on) is refused with 422 naming the field — the study's cost against the configured
limits, the model's grids and modes, malformed axes, non-finite numbers; and a study whose rides all
diverged is reported as failed, its job agreeing with it."""

import json

import pytest
from service_support import api_client, http_study, upload_deck


@pytest.fixture
def api(tmp_path):
    with api_client(tmp_path / "data", max_cases=20) as (client, key, _):
        model = upload_deck(client, key)
        yield client, {"X-API-Key": key}, model["ref"]


def submit(client, headers, doc):
    return client.post("/api/v1/studies", json=doc, headers=headers)


def fields(r) -> dict:
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == "application/problem+json"
    return {e["field"]: e for e in r.json()["errors"]}


# --- malformed input: 422 naming the field, never a 500 -------------------------------------------


@pytest.mark.parametrize(
    ("where", "axis", "field"),
    [
        ("grid", {"path": [], "values": [1]}, "grid.0.path"),
        ("zip", {"path": [], "values": [1]}, "zip.0.0.path"),
        ("grid", {"path": "", "values": [1]}, "grid.0.path"),
        ("grid", {"path": ["velocity", ""], "values": [1]}, "grid.0.path"),
    ],
)
def test_an_axis_without_a_path_is_422_naming_it(api, where, axis, field):
    client, h, ref = api
    doc = http_study(ref)
    if where == "grid":
        doc["grid"] = [axis]
    else:
        doc["grid"], doc["zip"] = [], [[axis]]
    r = submit(client, h, doc)
    got = fields(r)
    assert field in got
    assert got[field]["pointer"] == "/" + field.replace(".", "/")


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_a_json_nan_is_reported_against_its_field(api, constant):
    client, h, ref = api
    text = json.dumps(http_study(ref)).replace('"gap": 0.125', f'"gap": {constant}')
    assert constant in text
    r = client.post("/api/v1/studies", content=text, headers=h | {"Content-Type": "application/json"})
    got = fields(r)
    assert list(got) == ["base.slippers.gap"]
    assert got["base.slippers.gap"]["pointer"] == "/base/slippers/gap"


def test_a_body_that_is_not_json_is_still_reported_against_the_body(api):
    client, h, _ = api
    r = client.post("/api/v1/studies", content="{not json", headers=h | {"Content-Type": "application/json"})
    assert list(fields(r)) == ["body"]


# --- the study's cost and physical ranges, against the configured limits --------------------------


def _set(doc, path, value):
    node = doc
    *head, last = path.split(".")
    for key in head:
        node = node.setdefault(key, {})
    node[last] = value


@pytest.mark.parametrize(
    ("path", "value", "field", "limit"),
    [
        ("base.velocity", 1e30, "base.velocity", "SLEDYNE_MAX_VELOCITY_M_S"),
        ("base.duration", 1e6, "base.duration", "SLEDYNE_MAX_RIDE_STEPS"),
        ("base.integrator.steps_per_station", 1e7, "base.integrator.steps_per_station", "SLEDYNE_MAX_RIDE_STEPS"),
        ("base.modes", 10**6, "base.modes", "SLEDYNE_MAX_MODES"),
        ("base.profile.vmax", 1e30, "base.profile.vmax", "SLEDYNE_MAX_ROUGHNESS_M"),
        ("base.aero", {"times": [0.0], "thrust": [1e300]}, "base.aero.thrust", "SLEDYNE_MAX_LOAD"),
        ("base.history", {"every": 1}, None, None),  # the small study's history is small: accepted
    ],
)
def test_what_a_worker_would_run_out_of_memory_on_is_422_naming_the_field_and_the_limit(api, path, value, field, limit):
    client, h, ref = api
    doc = http_study(ref)
    _set(doc, path, value)
    r = submit(client, h, doc)
    if field is None:
        assert r.status_code == 202, r.text
        return
    got = fields(r)
    assert list(got) == [field]
    assert limit in got[field]["detail"]
    assert client.app.state.celery.sent == []  # nothing reached a worker


def test_a_bound_in_the_model_s_units(api):
    """10 km/s is 393 701 in/s for the in-lbf-s deck: just under is accepted (the cost allows it), just
    over is not."""
    client, h, ref = api
    doc = http_study(ref)
    doc["base"]["velocity"] = 390_000.0
    assert submit(client, h, doc).status_code == 202
    doc["base"]["velocity"] = 400_000.0
    assert "393701 in/s" in fields(submit(client, h, doc))["base.velocity"]["detail"]


def test_an_axis_value_past_a_limit_names_the_axis(api):
    client, h, ref = api
    doc = http_study(ref)
    doc["grid"] = [{"name": "v", "path": "velocity", "values": [24000.0, 1e30]}]
    got = fields(submit(client, h, doc))
    assert list(got) == ["grid.0.values"]
    assert got["grid.0.values"]["detail"].startswith("case 1: ")


def test_chunk_memory_history_memory_and_total_work(tmp_path):
    with api_client(tmp_path / "data", max_chunk_bytes=10_000_000, max_history_bytes=10_000_000,
                    max_study_work=1e7) as (client, key, _):  # fmt: skip
        h, ref = {"X-API-Key": key}, upload_deck(client, key)["ref"]
        doc = http_study(ref, realizations=4000, chunk=4000)
        got = fields(submit(client, h, doc))
        assert "SLEDYNE_MAX_CHUNK_BYTES" in got["chunk"]["detail"]
        doc = http_study(ref)
        doc["base"]["duration"] = 2.0
        doc["base"]["history"] = {"every": 1}
        got = fields(submit(client, h, doc))
        assert "SLEDYNE_MAX_HISTORY_BYTES" in got["base.history.every"]["detail"]
        doc = http_study(ref, realizations=2000, chunk=100)
        got = fields(submit(client, h, doc))
        assert "SLEDYNE_MAX_STUDY_WORK" in got["realizations"]["detail"]
        assert submit(client, h, http_study(ref)).status_code == 202


# --- checks that need the model, run at submit ------------------------------------------------------


@pytest.mark.parametrize("formulation", ["thesis", "complete"])
def test_a_slipper_on_a_grid_the_model_lacks_is_422(api, formulation):
    client, h, ref = api
    doc = http_study(ref)
    doc["base"]["formulation"] = formulation
    doc["base"]["slippers"]["grids"]["F1"] = 99999
    got = fields(submit(client, h, doc))
    assert list(got) == ["base.slippers.grids.F1"]
    assert "99999" in got["base.slippers.grids.F1"]["detail"]
    assert got["base.slippers.grids.F1"]["pointer"] == "/base/slippers/grids/F1"


@pytest.mark.parametrize("formulation", ["thesis", "complete"])
def test_more_modes_than_the_model_has_is_422(api, formulation):
    client, h, ref = api
    doc = http_study(ref)
    doc["base"]["formulation"] = formulation
    doc["base"]["modes"] = 150  # the bundled deck held at its slippers has 147 massive DOFs
    got = fields(submit(client, h, doc))
    assert list(got) == ["base.modes"]
    assert "147" in got["base.modes"]["detail"]
    doc["grid"] = [{"name": "modes", "path": "modes", "values": [6, 150]}]
    del doc["base"]["modes"]
    assert list(fields(submit(client, h, doc))) == ["grid.0.values"]


# --- a study whose rides all diverged ----------------------------------------------------------------


def _ride_out(client, h, doc):
    from archive.execute import work
    from archive.reduce import reduce

    r = submit(client, h, doc)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    archive = client.app.state.archive
    work(archive, study_id=job_id)
    before = client.get(f"/api/v1/studies/{job_id}", headers=h).json()["status"]
    assert before == client.get(f"/api/v1/jobs/{job_id}", headers=h).json()["status"] == "running"  # not reduced
    reduce(archive, job_id)
    reduce(archive, job_id)  # a retried reduce step changes nothing
    job = client.get(f"/api/v1/jobs/{job_id}", headers=h).json()
    study = client.get(f"/api/v1/studies/{job_id}", headers=h).json()
    listed = {s["id"]: s["status"] for s in client.get("/api/v1/studies", headers=h).json()["items"]}
    tables = client.get(f"/api/v1/studies/{job_id}/tables?format=json", headers=h).json()
    return job, study, listed[job_id], tables


def test_a_study_whose_rides_all_diverged_is_failed_and_its_job_agrees(api):
    client, h, ref = api
    doc = http_study(ref)
    doc["base"]["divergence_bound"] = 1e-9  # every ride diverges at its first step
    job, study, listed, tables = _ride_out(client, h, doc)
    assert job["status"] == study["status"] == listed == "failed"
    assert tables["outcome"] == {"status": "failed", "realizations": 8, "diverged": 8, "failed_runs": 0}
    assert job["error"]["title"] == "Every ride of the study diverged"
    assert job["error"]["detail"].startswith("8 of 8 realizations diverged")


def test_a_study_that_rode_is_succeeded_with_its_counts(api):
    client, h, ref = api
    job, study, listed, tables = _ride_out(client, h, http_study(ref))
    assert job["status"] == study["status"] == listed == "succeeded"
    assert tables["outcome"]["status"] in ("succeeded", "partial")
    assert tables["outcome"]["realizations"] == 8
