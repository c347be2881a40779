"""The viewer's HTTP-API backend against the real API app in process (no broker: the embedded
runner works the study off): what it reads equals the archive, what the API refuses is shown in
the API's own words."""

from __future__ import annotations

import numpy as np
import pytest
from service_support import DECK, api_client
from web_support import SLIPPERS

from archive.execute import work
from archive.reduce import reduce
from web.backend.base import BackendError
from web.backend.http import ApiBackend
from web.backend.local import LocalBackend
from web.panels.submit import build_spec
from web.replay import replay


def small_form_spec(**kw) -> dict:
    args = dict(
        name="viewer over http", slipper_grids=SLIPPERS, stiffness=[4.8e5, 1.92e6], gap=[0.125], speed=[24000.0],
        duration=0.05, profile="Monte Carlo, per slipper (thesis Table 1)", vmax=0.1, realizations=3, seed=11, modes=6,
    )  # fmt: skip
    return build_spec(**(args | kw))


@pytest.fixture
def api(tmp_path):
    with api_client(tmp_path / "data") as (client, key, read_key):
        yield client, key, read_key, tmp_path / "data"


def test_models_studies_jobs_and_results_through_the_api(api):
    client, key, _, data_dir = api
    backend = ApiBackend("http://testserver", api_key=key, client=client)
    entry = backend.add_model("mx_forebody_a.bdf", DECK.read_bytes())
    assert entry.key.startswith("archive:")
    assert "mx_forebody_a.bdf" in entry.title
    assert len(backend.load_model(entry.key).grids) == 53
    job = backend.submit_study(small_form_spec(), entry.key)
    assert job.status == "queued"
    assert job.total == 6
    assert job.done == 0
    archive = client.app.state.archive
    work(archive, study_id=job.study_id)
    reduce(archive, job.study_id)
    job = backend.job(job.id)
    assert job.status == "succeeded"
    assert job.done == job.total == 6
    assert job.percent == 100.0
    # The model list now knows the slippers the study rode it on.
    assert next(m for m in backend.list_models() if m.key == entry.key).slipper_grids == SLIPPERS
    assert [s.id for s in backend.list_studies()] == [job.study_id]
    over_http = backend.study_data(job.study_id)
    local = LocalBackend(data_dir, examples_dir=None)
    try:
        direct = local.study_data(job.study_id)
    finally:
        local.close()
    assert over_http.slippers == direct.slippers
    assert over_http.dof_names == direct.dof_names
    assert over_http.units == "in-lbf-s"
    assert over_http.entropy == 11
    for a, b in zip(over_http.cases, direct.cases, strict=True):
        assert a.parameters == b.parameters
        assert a.realizations == b.realizations == 3
        for name in ("peak_force", "peak_time", "strain_energy", "peak_accelerations", "impacts", "status"):
            assert np.array_equal(a.arrays[name], b.arrays[name].astype(a.arrays[name].dtype)), name
    # A realization ridden again from the run's inputs and the model's document, both from the API.
    rp = replay(backend.ride_inputs(job.study_id, 1, 2))
    s = over_http.slippers
    assert [rp.result.peaks[n].force for n in s] == list(over_http.cases[1].arrays["peak_force"][2])


def test_refusals_are_shown_as_the_api_words_them(api):
    client, key, read_key, _ = api
    backend = ApiBackend("http://testserver", api_key=key, client=client)
    entry = backend.add_model("mx_forebody_a.bdf", DECK.read_bytes())
    with pytest.raises(BackendError) as bad:
        backend.submit_study(small_form_spec(stiffness=[-1.0]), entry.key)
    text = str(bad.value)
    assert text.startswith("Invalid study spec (422): ")
    assert "base.slippers.stiffness" in text
    anonymous = ApiBackend("http://testserver", api_key="", client=client)
    with pytest.raises(BackendError) as unauthorized:
        anonymous.submit_study(small_form_spec(), entry.key)
    assert "(401)" in str(unauthorized.value)
    assert "SLEDYNE_API_KEY" in str(unauthorized.value)
    reader = ApiBackend("http://testserver", api_key=read_key, client=client)
    with pytest.raises(BackendError) as forbidden:
        reader.submit_study(small_form_spec(), entry.key)
    assert "(403)" in str(forbidden.value)
    with pytest.raises(BackendError) as missing:
        backend.study_data(999)
    assert "(404)" in str(missing.value)
    with pytest.raises(BackendError) as not_a_deck:
        backend.add_model("broken.bdf", b"GRID,1,,0.,0.,0.\nCQUAD4,1,1,1,2,3,4\n")
    assert "(422)" in str(not_a_deck.value)


def test_a_study_run_by_the_cli_gives_its_model_slippers_over_http(api):
    """``sledyne study`` names the model by file in its spec; the archive reference (and so the
    model the viewer lists) is only in its runs' inputs."""
    import yaml
    from service_support import SLIPPER_GRIDS
    from study_support import small_study

    from archive.submission import submit
    from solver.study.spec import StudySpec

    client, key, _, _ = api
    doc = small_study(realizations=1, chunk=1)
    assert not doc["base"]["model"].startswith("archive:")
    text = yaml.safe_dump(doc)
    study, _ = submit(client.app.state.archive, StudySpec.model_validate(doc), text, base_dir=DECK.parent)
    backend = ApiBackend("http://testserver", api_key=key, client=client)
    (entry,) = [m for m in backend.list_models() if "mx_forebody_a.bdf" in m.title]
    assert entry.key.startswith("archive:")
    assert entry.slipper_grids == SLIPPER_GRIDS
    assert [s.id for s in backend.list_studies()] == [study.id]
