"""The Calibration panel (web/panels/calibration.py): a calibration's objective against its parameter
and its observations on the calibrated distributions, an update's frequencies and deck — the charts
checked against the job's report (the same numbers, the interval's ends where the profile crosses
the threshold), and the tab drawn in headless Chromium (a screenshot kept for a reader)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from service_support import DECK
from test_api_calibrations import TARGETS, calibration
from web_support import session_on_server, skip_client_build

from archive.inference import InferenceJobs
from archive.inference_run import execute_job
from archive.references import model_ref
from archive.settings import ArchiveSettings
from archive.store import Archive
from solver.ride.synthetic import thesis_like_sled
from web import headless
from web.backend.local import LocalBackend


def computed(archive: Archive, kind: str, document: dict, name: str) -> int:
    jobs = InferenceJobs(archive)
    job, _ = jobs.create(kind, document, title=name)
    jobs.claim(job.id, "test")
    assert execute_job(archive, job.id, "test", threads=1, heartbeat_s=0.05)
    return job.id


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return build_jobs(tmp_path_factory.mktemp("calibration-archive"))


MCAP_JOB = "V_max, MCAP interval"


def build_jobs(data: Path) -> Path:
    """An archive with two calibrations of V_max of a synthetic sled (four observations, the raw
    profile's interval; two observations, the Monte Carlo adjusted profile's) and one update."""
    archive = Archive.open(ArchiveSettings(data_dir=data))
    try:
        sled = archive.put_model(thesis_like_sled().model_dump_json(), "json", title="synthetic sled")
        deck = archive.put_model(DECK.read_text(), "bdf", title=DECK.name)
        doc = calibration(model_ref(sled.content_hash))
        doc["observations"] = [{"quantity": q, "slipper": s, "value": v}
                               for q, s, v in (("zdd", "F1", 3.0e4), ("zdd", "A2", 2.0e4), ("peak_force", "F1", 2.5e4),
                                               ("peak_force", "A2", 2.0e4))]  # fmt: skip
        computed(archive, "calibration", doc, "V_max from four peaks")
        mcap = calibration(model_ref(sled.content_hash), interval="mcap")  # the raw profile kept beside it
        mcap["optimizer"] |= {"mcap_points": 8}
        computed(archive, "calibration", mcap, MCAP_JOB)
        computed(archive, "update", {"model": model_ref(deck.content_hash), "targets": TARGETS}, "mode 1 to 100 Hz")
    finally:
        archive.close()
    return data


@pytest.fixture
def panel(data_dir):
    backend = LocalBackend(data_dir)
    with session_on_server(backend) as session:
        yield session.panels["Calibration"], backend
    backend.close()


def report_of(backend, kind: str, title: str | None = None) -> dict:
    job = next(j for j in InferenceJobs(backend.archive).list().items
               if j.kind == kind and (title is None or j.title == title))  # fmt: skip
    return json.loads(job.result)


def choose(panel, kind: str, title: str | None = None) -> None:
    label = next(e.label for e in panel.entries if e.kind == kind and (title is None or e.name == title))
    panel.choices.refill(panel.picker, panel.picker.options, keep=label)
    panel.show()


def test_the_objective_and_the_observations_are_the_reports(panel):
    panel, backend = panel
    assert [(e.kind, e.name) for e in panel.entries] == [
        ("update", "mode 1 to 100 Hz"), ("calibration", MCAP_JOB), ("calibration", "V_max from four peaks")]  # fmt: skip
    choose(panel, "calibration", "V_max from four peaks")
    report = report_of(backend, "calibration", "V_max from four peaks")
    p = report["parameters"][0]
    assert p["mcap"] is None  # the raw profile is the headline: the chart is the profile's, as before
    assert "succeeded" in panel.status.content
    assert len(panel.first.handle.series) == 5 and "(the headline)" in panel.summary.content
    assert f"{p['estimate']:.4g}" in panel.summary.content
    objective = panel.first.handle
    x, profile, threshold, estimate, _ends = (np.asarray(c) for c in objective.data)
    # Every evaluated point of the report's profile is on the line, at its log L.
    for v, ll in zip(report["profiles"][0]["values"], report["profiles"][0]["log_likelihood"], strict=True):
        k = int(np.searchsorted(x, v))
        assert x[k] == v and profile[k] == pytest.approx(ll, abs=1e-12)
    assert np.all(threshold == pytest.approx(report["log_likelihood"] - p["interval"]["threshold"] / 2, abs=1e-12))
    (mark,) = objective.series[3]["points"]["filter"]
    assert x[mark] == p["estimate"] and estimate[mark] == report["log_likelihood"]
    low, high = objective.series[4]["points"]["filter"]
    assert (x[low], x[high]) == (p["interval"]["low"], p["interval"]["high"])
    # An end located by the root finder is where the profile crosses the threshold: the profile's
    # points on either side of it lie on either side of the threshold.
    refined = [k for end, k in (("low", low), ("high", high)) if end in p["interval"]["refined"]]
    assert refined, p["interval"]
    for k in refined:
        assert (profile[k - 1] - threshold[k]) * (profile[k + 1] - threshold[k]) <= 0
    ranks = panel.second.handle
    xs, p95, p5, median, observed = (np.asarray(c) for c in ranks.data)
    shown = ranks.series[4]["points"]["filter"]
    assert [xs[k] for k in shown] == [0.0, 1.0, 2.0, 3.0]
    assert [observed[k] for k in shown] == [100 * o["percentile"] for o in report["observations"]]
    assert set(p5) == {5.0} and set(p95) == {95.0} and set(median) == {50.0}
    assert ranks.axes[0]["values"] == ("zdd F1", "zdd A2", "peak_force F1", "peak_force A2")
    assert f"{report['uniformity']['p_value']:.4g}" in panel.second_caption.content


def test_the_mcap_objective_is_the_reports_smoothed_profile(panel):
    """A report whose headline is the MCAP: the raw points as markers, the smoothed curve (the same
    loess on the same points: it passes through the report's own samples of it), the cutoff
    max − δ, the MCAP estimate on the curve's maximum and its interval's ends on the cutoff; the
    table names the method and gives the raw profile's estimate and interval beside it."""
    panel, backend = panel
    choose(panel, "calibration", MCAP_JOB)
    report = report_of(backend, "calibration", MCAP_JOB)
    p = report["parameters"][0]
    m = p["mcap"]
    assert m is not None and p["interval"]["method"] == "mcap"
    chart = panel.first.handle
    x, raw, raw_mark, curve, cutoff, estimate, ends = (np.asarray(c) for c in chart.data)
    labels = [s["label"] for s in chart.series]
    assert "raw profile" in labels[1] and "smoothed profile" in labels[3] and "MCAP estimate" in labels[5]
    # The raw points: every finite evaluation in the MCAP's window, at its log L, drawn as markers.
    lo, hi = m["window"]
    used = [(v, ll) for v, ll in zip(report["profiles"][0]["values"], report["profiles"][0]["log_likelihood"],
                                      strict=True) if lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9) and np.isfinite(ll)]  # fmt: skip
    assert len(used) == m["points"]
    shown = chart.series[1]["points"]["filter"]
    assert {float(x[k]) for k in shown} == {v for v, _ in used}
    for v, ll in used:
        assert raw[int(np.searchsorted(x, v))] == pytest.approx(ll, abs=1e-12)
    assert chart.series[1]["width"] == 0  # markers, no line
    # The curve is the report's smoothed profile: the panel's smoother gives the report's own samples
    # of it (calibrate_mcap's grid, every 20th point), and the drawn curve between them is that smoother's.
    from web.panels.calibration import smoothed_profile

    samples = m["smoothed"]
    assert len(samples["values"]) >= 10
    again = smoothed_profile(report, 0, samples["values"])
    assert np.max(np.abs(again - samples["log_likelihood"])) < 1e-9
    off_estimate = np.arange(x.size) != int(np.searchsorted(x, p["estimate"]))
    assert np.array_equal(curve[off_estimate], smoothed_profile(report, 0, x)[off_estimate])
    drawn = np.interp(np.log(samples["values"]), np.log(x), curve)  # 400+ points: linear between them
    assert np.max(np.abs(drawn - samples["log_likelihood"])) < 1e-3  # ≈ a·h²/8 with h the grid step
    assert x.size >= 400 and np.all(np.diff(x) > 0)
    # The cutoff, the estimate and the interval's ends are the report's numbers.
    assert np.all(cutoff == m["smoothed_max"] - m["delta"])
    assert p["interval"]["threshold"] == pytest.approx(2 * m["delta"], rel=1e-12)
    (k,) = chart.series[5]["points"]["filter"]
    assert x[k] == p["estimate"] == m["estimate"] and estimate[k] == m["smoothed_max"]
    low, high = chart.series[6]["points"]["filter"]
    assert (x[low], x[high]) == (p["interval"]["low"], p["interval"]["high"])
    for end in (low, high):  # located by Brent's root finder on the same curve: on the cutoff
        assert ends[end] == pytest.approx(m["smoothed_max"] - m["delta"], abs=1e-9)
    # The curve's maximum is the estimate's: no drawn point of the curve is above it.
    assert curve.max() == pytest.approx(m["smoothed_max"], abs=1e-9)
    (r,) = chart.series[2]["points"]["filter"]
    assert x[r] == p["estimate_profile"] and raw_mark[r] == pytest.approx(report["log_likelihood_profile"], abs=1e-9)
    # The table: the headline's method, the raw profile's estimate and interval beside it.
    summary = panel.summary.content
    assert "MCAP" in summary and f"{p['estimate']:.4g}" in summary and f"{p['estimate_profile']:.4g}" in summary
    assert f"{p['interval_profile']['low']:.4g}" in summary and f"{m['delta']:.3g}" in summary
    assert f"{m['delta']:.3g}" in panel.first_caption.content


def test_an_mcap_whose_points_cannot_be_recounted_draws_the_reports_samples(panel):
    """Where the profile's points in the window are not the MCAP's count (a report edited, or from
    other code), the curve is the report's own samples, interpolated, and the caption says so."""
    from web.panels.calibration import objective_chart

    _, backend = panel
    report = report_of(backend, "calibration", MCAP_JOB)
    m = report["parameters"][0]["mcap"]
    m["points"] += 1
    spec = objective_chart(report, 0)
    x, curve = spec.columns[0], spec.columns[3]
    samples = m["smoothed"]
    expected = np.interp(np.log(x), np.log(samples["values"]), samples["log_likelihood"])
    k = int(np.searchsorted(x, report["parameters"][0]["estimate"]))
    assert np.array_equal(np.delete(curve, k), np.delete(expected, k))
    assert "report's samples" in spec.caption


def test_an_update_shows_its_frequencies_and_offers_its_deck(panel):
    panel, backend = panel
    choose(panel, "update")
    report = report_of(backend, "update")
    _x, target, initial, final = (np.asarray(c) for c in panel.first.handle.data)
    m = report["modes"][0]
    assert (target[0], initial[0], final[0]) == (m["target_hz"], m["initial_hz"], m["final_hz"])
    assert panel.deck_button.visible
    panel._download_deck()
    ((name, content),) = panel.session.downloads.items()
    job = next(j for j in InferenceJobs(backend.archive).list().items if j.kind == "update")
    assert name == f"update-{job.id}.bdf" and content.decode() == job.output
    assert "No target gave a mode shape" in panel.second_caption.content


@pytest.mark.browser
@pytest.mark.skipif(not Path(headless.CHROMIUM).exists(), reason=f"no Chromium at {headless.CHROMIUM}")
def test_the_tab_in_a_browser(data_dir, tmp_path):
    """The Calibration tab in headless Chromium: both charts drawn with the report's points; the
    screenshot is kept (SLEDYNE_SCREENSHOT_DIR, else the test's directory) for a person to look at."""
    from web.app import Viewer

    skip_client_build()
    viewer = Viewer(LocalBackend(data_dir), port=0, verbose=False)
    try:
        with headless.chromium() as browser:
            page = headless.open_viewer(browser, viewer.url, viewport={"width": 1280, "height": 900})
            headless.dismiss_webgl_notice(page)
            headless.open_tab(page, "Calibration")
            headless.choose(page, "Job", next(e.label for e in viewer_entries(data_dir) if e.name == MCAP_JOB))
            page.get_by_text("Objective against profile.vmax").first.wait_for(timeout=60_000)
            page.wait_for_timeout(1000)
            # The objective chart at the top of the panel's scroll: its caption, the chart, the legend.
            page.get_by_text("the Monte Carlo adjusted profile (MCAP, the headline)").first.evaluate(
                "e => e.scrollIntoView({block: 'start'})"
            )
            page.wait_for_timeout(500)
            titles = page.evaluate(
                """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({chart}) =>
                    [(chart.root.querySelector('.u-title') || {}).textContent || '', chart.data[0].length])"""
            )
            drawn = dict(titles)
            assert drawn["Observations on the calibrated distributions"] == 2 + 2  # two, and the band's ends
            assert drawn["Objective against profile.vmax"] >= 400  # the smoothed curve's grid
            out = Path(os.environ.get("SLEDYNE_SCREENSHOT_DIR", tmp_path))
            page.screenshot(path=str(out / "viewer-calibration.png"))
            page.close()
    finally:
        viewer.stop()


def viewer_entries(data_dir):
    from web.panels.calibration import Jobs

    backend = LocalBackend(data_dir)
    try:
        return Jobs(backend).list()
    finally:
        backend.close()


def test_the_panel_reads_the_jobs_over_http(tmp_path):
    """Pointed at the API (``sledyne view --api``), the panel lists the jobs and shows an update's
    report and deck as the API serves them."""
    from service_support import api_client, upload_deck
    from test_api_calibrations import compute

    from web.backend.http import ApiBackend
    from web.panels.calibration import Jobs

    with api_client(tmp_path / "data") as (client, key, _):
        deck = upload_deck(client, key)
        job = client.post("/api/v1/updates", json={"model": deck["ref"], "targets": TARGETS, "name": "http"},
                          headers={"X-API-Key": key}).json()  # fmt: skip
        jobs = Jobs(ApiBackend("http://testserver", api_key=key, client=client))
        (entry,) = jobs.list()
        assert (entry.kind, entry.id, entry.name, entry.status) == ("update", job["id"], "http", "queued")
        assert jobs.state(entry)[1:] == (None, None)
        assert compute(client, job["id"])
        state, report, text = jobs.state(jobs.list()[0])
        assert state["status"] == "succeeded"
        assert report == client.get(f"/api/v1/updates/{job['id']}/result").json()
        assert text == client.get(f"/api/v1/updates/{job['id']}/deck").text
