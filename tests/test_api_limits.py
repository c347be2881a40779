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
