"""The view's state in the page's URL query: a reported URL opens its study, case and realization,
and the ride shown is put back in the URL (the page's side — opening the URL's tab, reporting the
query, keeping a tab change — is web.session's hook script)."""

from __future__ import annotations

import json

import pytest
from study_support import small_study
from web_support import run_study, session_on_server

from web.backend.local import LocalBackend
from web.session import url_state


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    data = tmp_path_factory.mktemp("url-archive")
    first = run_study(data, small_study(realizations=2, chunk=2, duration=0.05))
    second = run_study(data, dict(small_study(realizations=3, chunk=3, duration=0.05), name="second"))
    return data, first, second


def test_the_fragment_parses():
    assert url_state("?tab=Ride&study=3&case=1&realization=2") == {"tab": "Ride", "study": "3", "case": "1",
                                                                    "realization": "2"}  # fmt: skip
    assert url_state("") == {}


def test_a_reported_url_opens_its_ride_and_the_ride_is_put_back_in_the_url(archive):
    data, first, second = archive
    backend = LocalBackend(data)
    with session_on_server(backend) as session:
        panel = session.panels["Ride"]
        assert panel.replay.inputs.study_id == second  # the newest, to start with
        event = {"kind": "url", "value": f"?tab=Ride&study={first}&case=1&realization=1", "n": 1}
        session._on_page_event(json.dumps(event))
        i = panel.replay.inputs
        assert (i.study_id, i.case, i.realization) == (first, 1, 1)
        for key, value in (("study", first), ("case", 1), ("realization", 1)):  # JSON, escaped in the attribute
            assert f"p.set(&quot;{key}&quot;, &quot;{value}&quot;)" in session._url.content
    backend.close()
