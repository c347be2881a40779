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
from hypothesis import HealthCheck, settings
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
