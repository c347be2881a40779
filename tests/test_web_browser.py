"""The viewer in a real browser: Debian's headless Chromium through Playwright (web/headless.py).

One viewer on a small archive and one page serve the four checks, in order: the page connects and
draws the model (the canvas is not blank), selecting mode 1 animates it, the ride chart has the
ride's data, and a small study submitted from the form reaches "succeeded"."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from web_support import build_archive, skip_client_build

from web import headless

pytestmark = pytest.mark.browser
VIEWPORT = {"width": 1100, "height": 760}  # software WebGL: a smaller canvas draws faster

if not Path(headless.CHROMIUM).exists():
    pytest.skip(f"no Chromium at {headless.CHROMIUM} (.ci/run installs Debian's chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    from web.app import Viewer
    from web.backend.local import LocalBackend

    skip_client_build()
    data = tmp_path_factory.mktemp("browser-archive")
    build_archive(data)
    v = Viewer(LocalBackend(data), port=0, verbose=False)
    yield v
    v.stop()


@pytest.fixture(scope="module")
def page(viewer):
    with headless.chromium() as browser:
        p = headless.open_viewer(browser, viewer.url, viewport=VIEWPORT)
        yield p
        p.close()


def test_the_page_connects_and_draws_the_model(page):
    headless.wait_for_node(page, "/model/structure")
    headless.dismiss_webgl_notice(page)
    assert headless.drawn_objects(page, "/model/structure") >= 5  # four property surfaces, rods, shear outlines
    page.wait_for_timeout(500)
    canvas = page.locator("canvas").first.bounding_box()
    png = page.screenshot(clip={k: canvas[k] for k in ("x", "y", "width", "height")})
    assert headless.blank_fraction(png) < 0.95, "the 3-D view is blank"
    assert page.get_by_text("MX FOREBODY").first.is_visible()


def test_selecting_mode_1_animates_it(page):
    headless.open_tab(page, "Modes")
    options = _options(page, "Mode")
    headless.choose(page, "Mode", options[1])  # the first mode is preselected: pick another, then it
    headless.choose(page, "Mode", options[0])
    page.get_by_text("mode 1: displacement magnitude").first.wait_for(timeout=30_000)
    headless.wait_for_node(page, "/modes/shape/f00/surface")
    assert headless.node_visible(page, "/modes")
    seen = headless.sample_frames(page, "/modes/shape/", 3.0)
    # The server steps 20 frames a second; software WebGL on a busy CI machine shows fewer, but the
    # shape must visibly move: several different frames, always exactly one of them on screen.
    assert seen["changes"] >= 4, seen
    assert len(set(seen["frames"])) >= 3, seen
    assert all(seen["frames"]), seen
    assert all(f.startswith("/modes/shape/f") for f in seen["frames"]), seen


def test_the_ride_chart_has_the_rides_data(page):
    headless.open_tab(page, "Ride")
    page.get_by_text("Peaks match the archive.").first.wait_for(timeout=60_000)
    charts = page.evaluate(
        """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({chart}) => ({
            title: (chart.root.querySelector('.u-title') || {}).textContent || '',
            series: chart.data.length, samples: chart.data[0].length,
            finite: Array.from(chart.data[1]).filter(Number.isFinite).length }))"""
    )
    forces = next(c for c in charts if c["title"].startswith("Slipper forces"))
    assert forces["series"] == 5
    assert forces["samples"] > 100
    assert forces["finite"] == forces["samples"]


def test_a_small_study_submitted_from_the_form_succeeds(page):
    headless.open_tab(page, "New study")
    headless.type_into(page, "Study name", "browser study")
    headless.type_into(page, "Slipper stiffness k [lbf/in]", "480000, 960000")
    headless.type_into(page, "Duration t_f [s]", "0.05")
    headless.press(page, "Submit study")
    status = page.get_by_text(re.compile(r"Job local-\d+ \(study \d+\): (succeeded|failed)")).filter(visible=True)
    status.first.wait_for(timeout=120_000)
    assert "succeeded" in status.first.inner_text()
    assert "2 of 2 rides done" in status.first.inner_text()


def _options(page, label: str) -> list[str]:
    headless.field(page, label).click()
    options = page.get_by_role("option").all_inner_texts()
    page.keyboard.press("Escape")
    return options
