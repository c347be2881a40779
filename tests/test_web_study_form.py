"""Issue 15's defects of the Study panel's charts and the New-study form, each checked where it was:
the chart options and data as they are sent to the browser (pure Python, no browser), the
Deformation panel's one "max |u|", and the form, which checks its slipper grids against the model,
offers damping, gravity and the integrator, previews and downloads its spec, clones a study's
spec — once through the GUI handles and once in headless Chromium."""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from study_support import EXAMPLES
from web_support import session_on_server, skip_client_build

from solver.study.spec import StudySpec
from web import charts, headless
from web.backend.base import CaseResult, StudyData, StudyEntry
from web.backend.local import LocalBackend
from web.panels import deformation, study, submit

SLIPPERS = ["F1", "F2", "A1", "A2"]
PROFILES = [{"kind": "sledyne", "vmax": 0.1}, {"kind": "montecarlo", "vmax": 0.1, "correlation": "slipper"}]


def _study(ks=(4.8e5, 9.6e5, 1.92e6), gaps=(0.1, 0.125, 0.15, 0.2), profiles=None, realizations=5, seed=0):
    """A study's results without running it: k × gap (× profile), peak forces ∝ k with noise."""
    rng = np.random.default_rng(seed)
    grid = [{"name": "k", "path": "slippers.stiffness", "values": list(ks)}]
    grid.append({"name": "gap", "path": "slippers.gap", "values": list(gaps)})
    if profiles:
        grid.append({"name": "profile", "path": "profile", "values": profiles})
    cases = []
    for i, combo in enumerate(itertools.product(ks, gaps, profiles or [None])):
        k, gap, profile = combo
        params = {"k": k, "gap": gap} | ({"profile": profile} if profile else {})
        force = k * 0.2 * (1 + gap) * (1 + 0.05 * rng.standard_normal((realizations, 4)))
        arrays = {
            "status": np.zeros(realizations, int),
            "realization": np.arange(realizations),
            "peak_force": force,
            "strain_energy": force / 1e5,
            "peak_time": np.full((realizations, 4), 0.5),
            "lateral_force_at_peak": np.full((realizations, 4), -1e-13),
        }
        cases.append(CaseResult(i + 1, params, arrays))
    spec = {"name": "synthetic", "base": {}, "grid": grid, "realizations": realizations}
    return StudyData(1, "synthetic", spec, cases, SLIPPERS, ["z", "theta"], "in-lbf-s")


def _medians(chart):
    return [(i, s) for i, s in enumerate(chart.series) if i and not re.search(r" p\d+$", s["label"])]


# ---- the result-against-parameter chart


def test_every_group_has_its_own_colour_and_dash():
    data = _study()  # 4 gaps: 4 groups against k
    for slippers in (SLIPPERS, ["F1"], [None]):
        chart = study.sweep_chart(data, "peak slipper force", "k", slippers)
        styles = [(s["stroke"], s.get("dash")) for _, s in _medians(chart)]
        assert len(styles) == 4 * len(slippers)
        assert len(set(styles)) == len(styles), styles  # before: groups 2, 3, … shared colour and dash
        dashes = {s.get("dash") for _, s in _medians(chart)}
        assert len(dashes) == 4  # a dash per group
    # with several slippers each slipper keeps its hue's family; with one, the groups differ in hue
    one = study.sweep_chart(data, "peak slipper force", "k", ["F1"])
    assert len({s["stroke"] for _, s in _medians(one)}) == 4
    assert all(len(set(charts.group_style(g, "F1", slippers=4) for g in range(n))) == n for n in (8, 20))


def test_a_categorical_axis_is_evenly_spaced_labelled_points_without_lines():
    data = _study(ks=(9.6e5,), gaps=(0.125,), profiles=[*PROFILES, {"kind": "montecarlo", "correlation": "rail"}])
    chart = study.sweep_chart(data, "peak slipper force", "profile", SLIPPERS)
    assert list(chart.columns[0]) == [0.0, 1.0, 2.0]
    x_axis = chart.axes[0]
    assert x_axis["splits"] == (0.0, 1.0, 2.0)
    assert x_axis["values"] == ("sledyne", "montecarlo, correlation=slipper", "montecarlo, correlation=rail")
    assert chart.x_range == (-0.5, 2.5)  # half a step of room: the end points are not on the frame
    assert "0 =" not in x_axis["label"]  # before: "profile: 0 = sledyne, 1 = montecarlo" on a 0–1 axis
    for _, s in _medians(chart):
        assert s["width"] == 0 and s["stroke"] == "rgba(0,0,0,0)"  # no joining line
        assert s["points"]["show"] and s["points"]["stroke"] != "rgba(0,0,0,0)"
    assert not chart.bands  # a band would join the categories too


def test_every_axis_carries_its_unit_and_the_key_lists_every_group():
    data = _study()
    chart = study.sweep_chart(data, "peak slipper force", "k", SLIPPERS)
    assert chart.axes[0]["label"] == "k [lbf/in]"  # before: "k"
    assert chart.axes[1]["label"] == "peak slipper force [lbf]"
    assert study.sweep_chart(data, "peak slipper force", "gap", SLIPPERS).axes[0]["label"] == "gap [in]"
    for g in (0.1, 0.125, 0.15, 0.2):
        assert f"gap = {g}" in chart.key  # before: two groups, then "…"
    assert "…" not in chart.key
    assert chart.key.count("<svg") == 4 * 4  # a swatch per line, drawn with the line's colour and dash
    assert 'stroke-dasharray="8 4"' in chart.key
    assert chart.legend == {"show": True, "live": True}  # the legend shows the values under the cursor
    hist = study.histogram_chart("peak slipper force", "lbf", {"F1": np.array([1.0, 2.0, 3.0])})
    assert hist.axes[0]["label"] == "peak slipper force [lbf]" and "[count]" in hist.axes[1]["label"]


def test_tick_labels_have_room_and_the_y_label_clears_them():
    data = _study()
    chart = study.sweep_chart(data, "peak slipper force", "k", SLIPPERS)
    widest_x = max(charts.label_width(charts.tick_text(v)) for v in chart.columns[0])
    assert chart.axes[0]["space"] > widest_x  # uPlot puts ticks at least `space` px apart
    top = max(np.nanmax(c) for c in chart.columns[1:])
    # the y axis (ticks 10 px, gap 5 px, values) is wider than its widest tick label, e.g. "450,000"
    assert chart.axes[1]["size"] >= charts.label_width(f"{top:,.0f}") + 15
    assert chart.axes[1]["size"] > 60  # before: 60 px for "1,000,000"-wide labels


def test_titles_leave_the_expand_button_room_and_charts_grow_when_expanded():
    data = _study()
    for q in study.quantities(data):
        assert len(study.sweep_chart(data, q, "k", SLIPPERS).title) <= 48, q
    assert len(study.exceedance_chart("lateral force at its peak F_y (+ toward +y)", "lbf",
                                      {"F1": np.arange(5.0)}).title) <= 48  # fmt: skip
    gui = SimpleNamespace(add_folder=lambda *a, **k: None)
    chart = charts.Chart(gui, aspect=study.CHART_ASPECT)
    assert chart.aspect == study.CHART_ASPECT and chart.height is None


def test_no_minus_zero_in_the_data_sent():
    column = charts._signless_zero(np.array([-0.0, -1e-13, 2.0, -3.0]))
    assert not np.signbit(column[:2]).any() and list(column) == [0.0, 0.0, 2.0, -3.0]
    x, y = charts.staircase(np.array([0.0, 1.0, 2.0]), np.array([3, 4]))
    assert x.min() == 0.0 and np.all(np.diff(x) > 0)  # before: the first edge at 0 − ε read "-0"
    assert list(y) == [0, 3, 3, 4, 4, 0]
    assert charts.tick_text(-1e-9) == "0"


def test_exceedance_entries_have_swatches():
    chart = study.exceedance_chart("peak slipper force", "lbf", {"F1": np.arange(1.0, 9.0), "A2": np.arange(8.0)})
    observed = [s for s in chart.series[1:] if s["label"].endswith("observed")]
    assert len(observed) == 2
    for s in observed:
        # uPlot draws a series' legend marker in its stroke, or, when its width is 0, its points'
        assert s["width"] == 0 and s["points"]["stroke"] in (charts.SLIPPER_COLORS["F1"], charts.SLIPPER_COLORS["A2"])


# ---- the panel: one realization, and the sweep as drawn


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    backend = LocalBackend(tmp_path_factory.mktemp("empty-archive"))
    with session_on_server(backend) as s:
        yield s
    backend.close()


def _show(panel, data):
    panel.studies.data = data
    panel._show_study(StudyEntry(data.id, data.title, "succeeded", len(data.cases), 0), data)


def test_one_realization_says_there_is_nothing_to_histogram(session):
    panel = session.panels["Study"]
    _show(panel, _study(realizations=1))
    assert not panel.histogram.visible and not panel.exceedance.visible
    assert "nothing to histogram" in panel.distribution_note.content
    assert "one realization" in panel.distribution_note.content
    _show(panel, _study(realizations=6))
    assert panel.histogram.visible and panel.exceedance.visible
    sweep = panel.sweep.handle
    assert sweep.legend["live"] and sweep.axes[0]["label"] == "gap [in]"  # the first swept parameter
    assert "against" in panel.sweep_caption.content


# ---- the Deformation panel's max |u|


def test_the_deformation_note_and_table_give_one_max_u():
    # grid 2 has the largest component (3.0), grid 1 the largest magnitude (|(2.5, 2.5, 0)| = 3.54)
    disp = np.array([[2.5, 2.5, 0.0, 0, 0, 0], [0.0, 0.0, 3.0, 0, 0, 0]])
    case = SimpleNamespace(time=0.1, strain_energy=1.0, displacements=disp)
    table = deformation.cases_markdown({"F1": case}, SimpleNamespace(length="in", force="lbf"))
    assert deformation.largest_displacement(disp) == pytest.approx(np.hypot(2.5, 2.5))
    assert f"{np.hypot(2.5, 2.5):.4g}" in table and "| 3 |" not in table  # before: 3 (a component's max)


# ---- the New-study form


def test_the_form_spec_has_damping_gravity_and_integrator_and_validates():
    spec = submit.build_spec(
        name="x", slipper_grids={"F1": 61, "F2": 63, "A1": 11, "A2": 13}, stiffness=[4.8e5, 9.6e5], gap=[0.125],
        speed=[24000.0], duration=0.05, profile="Monte Carlo, per rail", vmax=0.1, realizations=2, seed=3, modes=6,
        damping={"kind": "coefficients", "forward": 40.0, "aft": 20.0}, modal_damping=0.05, gravity=False,
        integrator={"method": "converged", "steps_per_station": 5.0, "tolerance": 0.01},
    )  # fmt: skip
    spec["base"]["model"] = str(EXAMPLES / "mx_forebody_a.bdf")
    parsed = StudySpec.model_validate(spec)
    assert parsed.base.gravity is False and parsed.base.modal_damping == 0.05
    assert parsed.base.slippers.damping.kind == "coefficients" and parsed.base.slippers.damping.aft == 20.0
    assert parsed.base.integrator.method == "converged" and parsed.base.integrator.tolerance == 0.01


def test_a_studys_spec_comes_back_into_the_form():
    doc = yaml.safe_load((EXAMPLES / "thesis_study.yaml").read_text())
    values, left = submit.form_values(doc)
    assert values["stiffness"] == "480000, 960000, 1.92e+06"
    assert values["profile"] == "both SLEDYNE and Monte Carlo (the thesis study)"
    assert values["slippers"] == "F1=61 F2=63 A1=11 A2=13"
    assert values["seed"] == 1980 and values["gravity"] is True and values["modal_damping"] == 0.02
    assert values["integrator"] == "SLEDYNE fixed step (thesis)" and values["steps_per_station"] == 10
    assert left == []
    doc["grid"].append({"name": "t", "path": "duration", "values": [1.0, 2.0]})
    assert submit.form_values(doc)[1] == ["swept parameter t"]  # said, not silently dropped


def test_the_form_refuses_a_grid_the_model_lacks_and_submits_nothing(session):
    panel = session.panels["New study"]
    panel.slippers.value = "F1=61 F2=63 A1=99999 A2=13"
    before = len(session.backend.list_studies())
    panel._submit()
    assert "slipper A1: grid 99999 not in the model mx_forebody_a.bdf" in panel.status.content
    assert "Nothing was submitted" in panel.status.content
    assert len(session.backend.list_studies()) == before  # before: a failed study was left behind
    assert not panel.submit.disabled
    panel.slippers.value = "F1=61 F2=63 A1=11 A2=13"
    panel.gravity.value = False
    panel._preview()
    text = re.sub(r"<[^>]+>", "", panel.preview.content)
    assert "gravity: false" in text and "method: sledyne" in text and "kind: appendix_a" in text
    panel._download()
    saved = yaml.safe_load(session.downloads["viewer-study.yaml"])
    assert saved["base"]["model"] == "mx_forebody_a.bdf" and saved["base"]["gravity"] is False


# ---- in the browser


@pytest.mark.browser
@pytest.mark.skipif(not Path(headless.CHROMIUM).exists(), reason=f"no Chromium at {headless.CHROMIUM}")
def test_in_the_browser_the_form_names_the_missing_grid_and_previews_its_spec(tmp_path):
    from web.app import Viewer

    skip_client_build()
    viewer = Viewer(LocalBackend(tmp_path), port=0, verbose=False)
    try:
        with headless.chromium() as browser:
            page = headless.open_viewer(browser, viewer.url, viewport={"width": 1100, "height": 900})
            headless.open_tab(page, "New study")
            page.get_by_text("Damping, gravity and integrator").first.wait_for(timeout=30_000)
            for label in ("Slipper damping", "Modal damping ξ_j", "Integrator", "Steps per station"):
                assert headless.field(page, label).is_visible(), label
            headless.type_into(page, "Slipper grids", "F1=61 F2=63 A1=99999 A2=13")
            headless.press(page, "Submit study")
            page.get_by_text(re.compile("slipper A1: grid 99999 not in the model")).first.wait_for(timeout=30_000)
            page.get_by_text("Spec preview (YAML)").first.click()
            page.get_by_text(re.compile(r"A1: 99999")).first.wait_for(timeout=10_000)
            preview = page.locator("pre", has_text="integrator:").first.inner_text()
            assert "gravity: true" in preview and "steps_per_station: 10.0" in preview
            page.screenshot(path=str(tmp_path / "new-study.png"), full_page=True)
            assert viewer_studies(viewer) == 0
    finally:
        viewer.stop()


def viewer_studies(viewer) -> int:
    session = next(iter(viewer.sessions.values()))
    return len(session.backend.list_studies())
