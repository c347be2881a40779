"""A case's payload environment over HTTP: the realizations re-ridden from the archive, levels
equal to an independent re-ride of each realization; archived once; bad requests are 422 naming
the field."""

from __future__ import annotations

import numpy as np
import pytest
from service_support import api_client, http_study, upload_deck

from archive.execute import work
from archive.materialize import ride_document
from archive.reduce import reduce
from archive.replay import locate, replay
from solver.environment.levels import environment_levels
from solver.environment.psd import WelchSettings
from solver.ride.environments import Channel, EnvironmentSettings, recover, spectra

QUERY = "grids=11,95&directions=z&resolution=50&fmin=50&realizations=3"


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    data = tmp_path_factory.mktemp("env") / "data"
    with api_client(data, max_cases=20, max_environment_rides=3) as (client, key, _):
        ref = upload_deck(client, key)["ref"]
        job = client.post("/api/v1/studies", json=http_study(ref), headers={"X-API-Key": key}).json()
        work(client.app.state.archive, study_id=job["id"])
        reduce(client.app.state.archive, job["id"])
        yield client, job["id"]


def test_a_cases_environment_is_its_realizations_ridden_again(finished):
    client, study = finished
    url = f"/api/v1/studies/{study}/cases/1/environment?{QUERY}"
    r = client.get(url)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["realizations"] == [0, 1, 2]  # the first chunk of the case and part of the second
    assert body["settings"]["psd"]["resolution_hz"] == 50.0
    # Independently: each realization replayed alone (the viewer's and the history's ride), its
    # channel recovered and processed, the levels taken here.
    archive = client.app.state.archive
    settings = EnvironmentSettings(WelchSettings(resolution=50.0), f_min=50.0)
    channels = [Channel(11), Channel(95)]
    per = []
    for k in range(3):
        where = locate(archive, study, 1, k)
        ridden = replay(ride_document(archive, where.ride), where.entropy, where.spawn, history_every=1)
        g = ridden.prepared.system.units.gravity
        per.append(spectra(recover(ridden.prepared, ridden.result.history, channels).T / g,
                           1.0 / ridden.result.integration.step, settings))  # fmt: skip
    for c, ch in enumerate(channels):
        srs = np.stack([p.srs_maximax[c] for p in per])
        levels = environment_levels(per[0].srs_frequency, srs)
        got = body["channels"][ch.name]["srs"]
        np.testing.assert_allclose(got["p95_50"], levels.p95_50, rtol=1e-12)
        np.testing.assert_array_equal(got["max"], srs.max(axis=0))  # the largest realization, bit for bit
        np.testing.assert_array_equal(body["channels"][ch.name]["peak_g"]["max"], max(p.peak[c] for p in per))
    # Archived once: the second request reads it.
    assert client.get(url).json() == body
    kinds = [a.kind for a in archive.list_artifacts(study_id=None, kind=None).items if a.kind.startswith("environment")]
    assert len(kinds) == 1
    csv = client.get(url + "&format=csv&channel=95.z").text.splitlines()
    assert csv[0] == "f [Hz],srs_p50 [g],srs_p95_50 [g],srs_max [g]"


@pytest.mark.parametrize(
    "query, field",
    [
        ("grids=abc", "grids"),
        ("grids=11&directions=w", "directions"),
        ("grids=11&directions=y&realizations=1", "environment.directions"),  # the planar ride has vertical motion only
        ("grids=999999&realizations=1", "environment.grids"),
        ("grids=11", "realizations"),  # all 4 of the case: over max_environment_rides = 3
        ("grids=11&window=nope&realizations=1", "window"),
        ("grids=11&fmin=100&fmax=50&realizations=1", "fmax"),
    ],
)
def test_bad_requests_name_the_field(finished, query, field):
    client, study = finished
    r = client.get(f"/api/v1/studies/{study}/cases/0/environment?{query}&resolution=50")
    assert r.status_code == 422, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    assert r.json()["errors"][0]["field"] == field


def test_an_unknown_case_is_404(finished):
    client, study = finished
    assert client.get(f"/api/v1/studies/{study}/cases/9/environment?grids=11").status_code == 404
