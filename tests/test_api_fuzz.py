"""A schema-driven fuzz of the API: schemathesis generates requests from our own OpenAPI document —
valid ones and, through its negative mode, invalid ones — for every operation, with a valid write
key, and the API must never answer 5xx, must answer in the media types it declares and with the
status codes it documents. The archive holds an uploaded model and a finished study, so reads of
existing ids reach the result code paths too.

The default run is short (25 examples an operation, derandomized: the same examples every time). A
longer search, e.g. for an hour of a release check::

    SLEDYNE_FUZZ_EXAMPLES=400 SLEDYNE_FUZZ_RANDOM=1 .venv/bin/pytest -q tests/test_api_fuzz.py \
        --hypothesis-show-statistics

``SLEDYNE_FUZZ_EXAMPLES`` is the examples per operation (and per generation mode), ``SLEDYNE_FUZZ_RANDOM``
draws fresh examples instead of the fixed ones, ``SLEDYNE_FUZZ_OPERATIONS`` (comma-separated
operation ids, e.g. ``studies-submit_study``) fuzzes only those. docs/service.md (Tests) has the last
long run."""

from __future__ import annotations

import os

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import content_type_conformance, status_code_conformance
from service_support import api_client, http_study, upload_deck

from archive.execute import work
from archive.reduce import reduce

_STATE: dict = {}
EXAMPLES = int(os.environ.get("SLEDYNE_FUZZ_EXAMPLES", "25"))
DERANDOMIZE = not os.environ.get("SLEDYNE_FUZZ_RANDOM")
OPERATIONS = [o.strip() for o in os.environ.get("SLEDYNE_FUZZ_OPERATIONS", "").split(",") if o.strip()]


def _app():
    """One app for the whole fuzz (schemathesis loads the schema when the module is imported)."""
    import tempfile
    from pathlib import Path

    from api.keys import create_key

    if "app" not in _STATE:
        holder = api_client(Path(tempfile.mkdtemp(prefix="sledyne-fuzz-")) / "data")
        client, key, _ = holder.__enter__()
        _STATE.update(app=client.app, key=key, holder=holder)
        ref = upload_deck(client, key)["ref"]
        # The finished study is another owner's: the fuzzed key's DELETE /studies/{id} is a 403 for it,
        # so the result routes fuzzed after it still find it.
        keeper, _ = create_key(client.app.state.archive.engine, "keeper")
        job = client.post("/api/v1/studies", json=http_study(ref, realizations=2), headers={"X-API-Key": keeper}).json()
        work(client.app.state.archive, study_id=job["id"])
        reduce(client.app.state.archive, job["id"])
        # Re-riding a history compiles the single-ride kernel (numba, cached on disk); on a clean
        # clone that first compile takes longer than schemathesis' 10 s read timeout. The fuzz is
        # about answers, not compile latency, so compile it here, at the spec's own decimation.
        history = f"/api/v1/studies/{job['id']}/cases/0/realizations/0/history"
        assert client.get(history, params={"max_points": 3}, headers={"X-API-Key": key}).status_code == 200
    return _STATE["app"]


schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", _app())
if OPERATIONS:
    schema = schema.include(operation_id=OPERATIONS)


@pytest.fixture(scope="module", autouse=True)
def _close_app():
    yield
    holder = _STATE.pop("holder", None)
    if holder is not None:
        holder.__exit__(None, None, None)


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=DERANDOMIZE)
def test_no_server_errors_and_documented_answers(case):
    case.call_and_validate(
        headers={"X-API-Key": _STATE["key"]},
        checks=[not_a_server_error, status_code_conformance, content_type_conformance],
    )


# --- the study axes, on a valid base -----------------------------------------------------------------------
#
# The OpenAPI fuzz above almost never reaches a study's axes: a generated StudySpec's ``base`` (a whole
# RideSpec) is valid too rarely, and every other check answers first. Run for 100 random examples with
# the bug put back (an axis with "path": [] and no name: IndexError, 500), it did not find it.
# So the axes are fuzzed here on the valid small study: ``grid`` and ``zip`` drawn by the shape of
# AxisSpec (path a string or a list of strings, possibly empty; name or none; values any JSON, extra
# keys now and then), paths mostly real ones of the ride spec. Every answer must be a 202 or a 422
# problem document whose errors name a field (never ``body``: the document itself is valid JSON).


def _leaf_paths(value, prefix: str = "") -> list[str]:
    if not isinstance(value, dict):
        return [prefix] if prefix else []
    paths = [prefix] if prefix else []
    for k, v in value.items():
        paths += _leaf_paths(v, f"{prefix}.{k}" if prefix else k)
    return paths


def _axis_strategies():
    from hypothesis import strategies as st
    from study_support import small_study

    from solver.study.spec import StudySpec, base_document

    real = sorted(set(_leaf_paths(base_document(StudySpec.model_validate(small_study())))))
    path_name = st.one_of(st.sampled_from(real), st.text(max_size=12), st.sampled_from(["", ".", "slippers.", "..x"]))
    path = st.one_of(path_name, st.lists(path_name, max_size=3))
    json_value = st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
        max_leaves=6,
    )
    axis = st.fixed_dictionaries(
        {"path": path, "values": st.lists(json_value, max_size=4)},
        optional={"name": st.none() | st.text(max_size=8), "extra": json_value},
    )
    return st.lists(axis, max_size=3), st.lists(st.lists(axis, max_size=3), max_size=2)


_GRID, _ZIP = _axis_strategies()


@pytest.fixture(scope="module")
def axes_api(tmp_path_factory):
    """The API with the deck uploaded, no limits of rate or quota (each example is a submission)."""
    with api_client(tmp_path_factory.mktemp("axes") / "data", submit_rate=0, ride_quota=0) as (client, key, _):
        yield client, {"X-API-Key": key, "Content-Type": "application/json"}, upload_deck(client, key)["ref"]


@given(grid=_GRID, zipped=_ZIP)
@settings(max_examples=4 * EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=DERANDOMIZE)
def test_study_axes_answer_202_or_a_422_naming_the_field(axes_api, grid, zipped):
    import json

    client, headers, ref = axes_api
    doc = http_study(ref, realizations=1) | {"grid": grid, "zip": zipped}
    r = client.post("/api/v1/studies", content=json.dumps(doc), headers=headers)  # NaN/Infinity as JSON allows
    assert r.status_code in (202, 422), (r.status_code, r.text, doc["grid"], doc["zip"])
    if r.status_code == 422:
        assert r.headers["content-type"] == "application/problem+json"
        fields = [e["field"] for e in r.json()["errors"]]
        assert fields and "body" not in fields, r.text


def test_an_empty_zip_group_is_a_422_naming_it(axes_api):
    """Found by the axes fuzz: ``"zip": [[]]`` answered 500 (IndexError in solver.study.expand)."""
    client, headers, ref = axes_api
    r = client.post("/api/v1/studies", json=http_study(ref, realizations=1) | {"zip": [[]]}, headers=headers)
    assert r.status_code == 422, r.text
    assert [e["field"] for e in r.json()["errors"]] == ["zip.0"]


def test_a_content_hash_of_digits_only_names_a_model_not_an_id(axes_api):
    """Found by the long OpenAPI fuzz: a 64-character hash made of digits only was read as an id, and
    the SQLite driver's OverflowError answered 500 on GET, DELETE, /document and /modes."""
    client, headers, _ = axes_api
    digits = "0" * 43 + "1" + "0" * 20
    for method, suffix in (("GET", ""), ("DELETE", ""), ("GET", "/document"), ("GET", "/modes")):
        r = client.request(method, f"/api/v1/models/{digits}{suffix}", headers=headers)
        assert r.status_code == 404, (method, suffix, r.text)
        assert r.json()["detail"] == f"no model {digits}"


def test_nearly_all_the_modes_of_a_small_model_are_solved_not_a_500(axes_api):
    """Found by the long OpenAPI fuzz: ``/modes?count=74`` of the bundled deck answered 500 (ARPACK
    error -9999: asked for nearly as many roots as it has massive DOFs, it cannot build its basis).
    Such a model is now solved dense; its first roots are ARPACK's (1e-9 relative; 1e-14 measured)."""
    import numpy as np

    client, headers, ref = axes_api
    url = f"/api/v1/models/{ref.removeprefix('archive:')}/modes"
    many = client.get(url, params={"count": 74}, headers=headers)
    assert many.status_code == 200, many.text
    few = client.get(url, params={"count": 20}, headers=headers).json()
    doc = many.json()
    assert len(doc["frequencies_hz"]) == 74
    assert doc["orthogonality_error"] < 1e-10
    np.testing.assert_allclose(doc["frequencies_hz"][:20], few["frequencies_hz"], rtol=1e-9, atol=1e-9)
