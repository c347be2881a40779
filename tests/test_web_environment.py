"""The Environment panel: a case's SRS and PSD levels at chosen grids, drawn from the realizations
ridden again, a test record overlaid with its per-band margin, the levels downloadable."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
import pytest
from study_support import small_study
from web_support import run_study, session_on_server

from archive.materialize import ride_document
from archive.replay import locate, replay
from solver.environment.psd import WelchSettings
from solver.ride.environments import Channel, EnvironmentSettings, recover, spectra
from web.backend.local import LocalBackend


@pytest.fixture(scope="module")
def panel_on(tmp_path_factory):

    data = tmp_path_factory.mktemp("environment-archive")
    study = run_study(data, small_study(realizations=4, chunk=2, duration=0.25))
    backend = LocalBackend(data)
    with session_on_server(backend) as session:
        panel = session.panels["Environment"]
        panel.choices.refill(panel.studies.dropdown, panel.studies.dropdown.options,
                             keep=next(o for o in panel.studies.dropdown.options if o.startswith(f"{study}:")))  # fmt: skip
        panel.studies.pick()
        yield session, panel, backend, study
    backend.close()


def test_the_levels_are_the_realizations_ridden_again(panel_on):
    _, panel, backend, study = panel_on
    assert set(panel.grids.value.split(",")) == {"61", "63", "11", "13"}  # the slippers' grids to start with
    panel.grids.value = "11,95"
    panel.rides.value = 4
    panel.run()
    assert "⚠" not in panel.status.content, panel.status.content
    env = panel.env
    assert env.realizations == [0, 1, 2, 3]
    # Independently: each realization replayed alone and processed here.
    settings = EnvironmentSettings(WelchSettings(), q=10.0)
    case = panel._case()
    srs = []
    for r in range(4):
        where = locate(backend.archive, study, case.index, r)
        ridden = replay(ride_document(backend.archive, where.ride), where.entropy, where.spawn, history_every=1)
        g = ridden.prepared.system.units.gravity
        s = spectra(recover(ridden.prepared, ridden.result.history, [Channel(95)]).T / g,
                    1.0 / ridden.result.integration.step, settings)  # fmt: skip
        srs.append(s.srs_maximax[0])
    panel.channel.value = "95.z"
    panel._draw()
    chart = panel.srs_chart.handle
    labels = [s["label"] for s in chart.series[1:]]
    assert labels == ["P50 of 4", "P95/50 of 4", "max of 4"]
    np.testing.assert_array_equal(chart.data[3], np.max(srs, axis=0))  # the max line: the largest realization
    assert chart.scales["x"]["distr"] == 3 and chart.scales["y"]["distr"] == 3  # log-log
    assert chart.axes[1]["label"].startswith("SRS maximax [g]")
    assert "P95/50 g rms" in panel.table.content


def test_a_test_record_is_overlaid_with_its_margin(panel_on, tmp_path):
    session, panel, backend, study = panel_on
    if panel.env is None:
        panel.grids.value, panel.rides.value = "11,95", 4
        panel.run()
    # The record: realization 0's own channel 95.z, as an accelerometer CSV in g.
    case = panel._case()
    where = locate(backend.archive, study, case.index, 0)
    ridden = replay(ride_document(backend.archive, where.ride), where.entropy, where.spawn, history_every=1)
    a = recover(ridden.prepared, ridden.result.history, [Channel(95)])[:, 0] / ridden.prepared.system.units.gravity
    out = io.StringIO()
    np.savetxt(out, np.column_stack([ridden.result.history.t, a]), delimiter=",", header="t,acc95", comments="",
               fmt="%.17g")  # fmt: skip
    panel.channel.value = "95.z"
    panel._uploaded(SimpleNamespace(name="test.csv", content=out.getvalue().encode()))
    panel.test_column.value = "acc95"
    panel._compare()
    chart = panel.srs_chart.handle
    assert chart.series[-1]["label"] == "test: acc95"
    test, top = np.asarray(chart.data[-1]), np.asarray(chart.data[3])
    assert np.all(test <= top * (1 + 1e-12))  # one of the realizations: never above their maximum
    assert "test SRS − P95/50 [dB]" in panel.table.content
    panel._export()
    content = next(v for k, v in session.downloads.items() if k.endswith("95.z-environment.csv"))
    header = content.decode().splitlines()[0]
    assert header.startswith("srs f [Hz],srs P50 of 4 [g]") and "test: acc95" in header


def test_another_case_is_overlaid(panel_on):
    _, panel, _, _ = panel_on
    panel.grids.value, panel.rides.value = "95", 3
    panel.other.value = next(o for o in panel.other.options if o.startswith("case 1"))
    panel.run()
    assert "⚠" not in panel.status.content, panel.status.content
    chart = panel.srs_chart.handle
    labels = [s["label"] for s in chart.series[1:]]
    assert labels[3:5] == ["case 1 P50 of 3", "case 1 P95/50 of 3"]
    lv = panel.other_env.levels("srs")["95.z"]
    np.testing.assert_allclose(chart.data[5], lv.p95_50, rtol=1e-12)  # same grid: the levels themselves
    panel.other.value = panel.other.options[0]


@pytest.mark.browser
def test_the_charts_download_as_png_in_a_browser(tmp_path_factory):
    from pathlib import Path

    from web_support import skip_client_build

    from web import headless
    from web.app import Viewer

    if not Path(headless.CHROMIUM).exists():
        pytest.skip(f"no Chromium at {headless.CHROMIUM}")
    skip_client_build()
    data = tmp_path_factory.mktemp("environment-png")
    run_study(data, small_study(realizations=3, chunk=3, duration=0.25))
    viewer = Viewer(LocalBackend(data), port=0, verbose=False)
    try:
        with headless.chromium() as browser:
            page = headless.open_viewer(browser, viewer.url, viewport={"width": 1280, "height": 900})
            headless.open_tab(page, "Environment")
            page.get_by_text("Pick grids and press Compute").first.wait_for(timeout=60_000)
            page.get_by_role("button", name="Compute environment").click()
            page.get_by_text("realizations at f_s").first.wait_for(timeout=120_000)
            page.locator(".uplot canvas").nth(1).wait_for(timeout=30_000)
            downloads = []
            page.on("download", downloads.append)
            page.get_by_role("button", name="Download charts (PNG)").click()
            assert headless.wait_until(lambda: len(downloads) == 2, timeout_s=20)
            names = sorted(d.suggested_filename for d in downloads)
            assert names[0].startswith("Acceleration_PSD_at_") and names[1].startswith("Shock_response_spectrum_at_")
            for d in downloads:
                png = Path(d.path()).read_bytes()
                assert png[:8] == b"\x89PNG\r\n\x1a\n"
                assert headless.blank_fraction(png) < 0.97  # the lines, axes and legend are drawn
    finally:
        viewer.stop()
