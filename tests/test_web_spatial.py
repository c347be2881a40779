"""The viewer on a study of the 3-D ride (``formulation: complete``), checked against the solver.

A small complete study (one case, three realizations, side faces on every slipper) and the planar
thesis study share a temporary archive. The Ride panel re-rides a realization and must mark the
archived vertical and lateral peaks; its 3-D animation must draw u = T η (the solver's own
``grid_displacements``) at the exaggeration it states, and its time cursor must move every chart;
the Deformation panel's 3-D load cases must have the archived strain energy; the Study panel must
offer the lateral peaks; a planar study afterwards shows what it always showed. One browser test
renders the 3-D ride in headless Chromium and saves screenshots (to ``SLEDYNE_SCREENSHOTS`` too,
when set).
"""

from __future__ import annotations

import csv
import io
import os
import time
from pathlib import Path

import numpy as np
import pytest
from web_support import complete_study, run_study, session_on_server, skip_client_build, thesis_spec

from solver.ride.decimate import rows_after
from solver.ride.kernel import W_RAIL, W_STATE
from web import headless
from web.backend.local import LocalBackend
from web.ride_animation import BEARING_COLOR, FREE_COLOR, LAYER, frame_samples
from web.surfaces import segment_points


@pytest.fixture(scope="module")
def archive_dir(tmp_path_factory):
    data = tmp_path_factory.mktemp("spatial-archive")
    ids = {"thesis": run_study(data, thesis_spec(duration=0.05)), "complete": run_study(data, complete_study())}
    return data, ids


@pytest.fixture(scope="module")
def session(archive_dir):
    data, _ = archive_dir
    backend = LocalBackend(data)
    with session_on_server(backend) as s:
        yield s
    backend.close()


def pick(panel, study_id: int) -> None:
    dropdown = panel.studies.dropdown
    label = next(o for o in dropdown.options if o.startswith(f"{study_id}:"))
    panel.choices.refill(dropdown, dropdown.options, keep=label)
    panel.studies.pick()


def handle(session, name):
    h = session.scene.get_handle_by_name(name)
    assert h is not None, f"no scene node {name}"
    return h


@pytest.fixture(scope="module")
def ride(session, archive_dir):
    """The Ride panel on realization 1 of the complete study."""
    _, ids = archive_dir
    panel = session.panels["Ride"]
    pick(panel, ids["complete"])
    panel.realization.value = 1  # the panel rides it again (on_update)
    assert panel.replay.inputs.realization == 1
    return panel


# ---- the Ride panel


def test_the_ride_panel_marks_the_archived_vertical_and_lateral_peaks(ride):
    rp = ride.replay
    assert rp.spatial
    assert "Peaks match the archive." in ride.status.content, ride.status.content
    arrays = ride.data.cases[0].arrays
    ens = rp.result.ensemble
    h = rp.history
    for chart, kind, force, when in (
        (ride.forces, "vertical", "peak_vertical_force", "peak_vertical_time"),
        (ride.lateral, "lateral", "peak_lateral_force", "peak_lateral_time"),
    ):
        assert chart.visible
        c = chart.handle
        assert c.title.startswith(f"{kind.capitalize()} slipper forces")
        assert "[lbf]" in c.title
        t = c.data[0]
        assert np.all(np.diff(t) > 0)
        forces = rp.result.slipper_forces(kind)
        for series, column, name in zip(c.series[1:5], c.data[1:5], ["F1", "F2", "A1", "A2"], strict=True):
            s = ride.data.slippers.index(name)
            archived = arrays[force][1, s]
            assert ens.peak_force(kind)[0, ens.slipper_names.index(name)] == archived  # bit for bit
            assert archived > 0, f"no {kind} contact at {name}: the lateral charts would show nothing"
            assert f"{archived:,.0f} at {arrays[when][1, s]:.4f} s" in series["label"]
            # The marked point is the archived peak itself: its time and its |F|.
            (i,) = series["points"]["filter"]
            assert t[i] == arrays[when][1, s]
            assert abs(column[i]) == archived
            assert np.abs(column).max() == archived
            # Every drawn point is a step of the history as the solver recorded it, at its own time.
            at = np.searchsorted(h.t, t)
            np.testing.assert_array_equal(h.t[at], t)
            recorded = forces[:, [x.name for x in rp.system.slippers].index(name)]
            np.testing.assert_array_equal(column, recorded[at])
    for name in ("F1", "A2"):
        s = ride.data.slippers.index(name)
        assert f"| {name} | {arrays['peak_vertical_force'][1, s]:,.0f} |" in ride.peaks.content


def test_the_cg_charts_are_the_rides_rigid_motion(ride):
    rp = ride.replay
    rb = rp.result.rigid_history()
    translation, rotation = ride.rigid.handle, ride.rotations.handle
    assert [s["label"] for s in translation.series[1:3]] == ["sway y [in]", "heave z [in]"]
    at = np.searchsorted(rp.history.t, translation.data[0])  # the drawn steps (each bucket's extremes)
    np.testing.assert_array_equal(rp.history.t[at], translation.data[0])
    np.testing.assert_array_equal(translation.data[1], rb[at, 0])
    np.testing.assert_array_equal(translation.data[2], rb[at, 1])
    assert np.max(translation.data[1]) == rb[:, 0].max() and np.min(translation.data[2]) == rb[:, 1].min()
    assert "[mrad]" in rotation.title
    at = np.searchsorted(rp.history.t, rotation.data[0])
    for col, a in zip(rotation.data[1:4], (2, 3, 4), strict=True):
        # the chart sends |values| ≤ 1e-9 of the column's largest as 0 (web.charts: no "-0" on hover)
        np.testing.assert_allclose(col, 1e3 * rb[at, a], rtol=1e-15, atol=1e-9 * np.abs(col).max())
        assert np.max(col) == np.max(1e3 * rb[:, a])  # every extreme drawn
    # The summary is the rigid part of the slipper motions: the rigid field it spans reproduces the
    # slippers' vertical travel to within their (small) elastic share.
    system = rp.system
    eta_rigid = rb @ system.rigid_coordinates[:, 1:].T
    z = [system.coordinates.index(f"{n}.z") for n in ("F1", "F2", "A1", "A2")]
    assert np.abs(eta_rigid[:, z] - rp.history.eta[:, z]).max() < 0.5 * np.abs(rp.history.eta[:, z]).max()


def test_the_contact_charts_follow_each_slippers_railhead(ride):
    rp = ride.replay
    system, h = rp.system, rp.history
    ride.slipper.value = "A1"  # redraws both contact charts (on_update)
    for chart, direction in ((ride.contact, "vertical"), (ride.contact_lateral, "lateral")):
        c = next(i for i, k in enumerate(system.contacts) if k.slipper == "A1" and k.direction == direction)
        contact = system.contacts[c]
        d = chart.handle.data
        assert chart.handle.title.startswith(f"A1 {direction}")
        at = np.searchsorted(h.t, d[0])  # the drawn steps: each bucket's extremes, every step in the window
        np.testing.assert_array_equal(h.t[at], d[0])
        rail = h.contacts[at, c, W_RAIL]  # the chart zeroes |values| ≤ 1e-9 of its largest (no "-0" on hover)
        np.testing.assert_allclose(d[1], rail, rtol=0, atol=1e-9 * np.abs(rail).max())
        np.testing.assert_allclose(d[2] - d[1], contact.half_gap, rtol=1e-12)
        np.testing.assert_allclose(d[4], h.eta[at, contact.dof], rtol=0, atol=1e-9 * np.abs(d[4]).max())
        np.testing.assert_array_equal(d[5], h.contacts[at, c, W_STATE])
        assert d[4].max() == h.eta[:, contact.dof].max() and d[4].min() == h.eta[:, contact.dof].min()
        assert set(np.unique(d[5])) <= {-1.0, 0.0, 1.0}
        assert len(set(np.unique(d[5]))) >= 2  # it bears and it floats


def test_the_animation_draws_u_equals_T_eta_at_the_stated_exaggeration(session, ride):
    rp = ride.replay
    anim = ride.animation
    session.show_layer(LAYER)
    assert handle(session, "/ride").visible
    assert not handle(session, "/supports").visible  # the ride draws its own rails and slippers
    handle(session, "/ride/rails/rail_0")
    g = anim.geometry
    assert list(anim.samples) == list(frame_samples(len(rp.history.t), len(g.grid_ids)))  # evenly spaced steps
    assert len(anim._frames) == len(anim.samples)
    rows = [list(rp.system.grids).index(int(gid)) for gid in g.grid_ids]
    u_all = np.stack([rp.result.grid_displacements(k)[rows, :3] for k in anim.samples])
    top = np.linalg.norm(u_all, axis=2).max()
    assert anim.scale * top == pytest.approx(anim.exaggeration.value / 100 * g.size, rel=1e-12)
    assert f"×{anim.scale:,.0f}" in anim.legend.content
    assert "[in]" in anim.legend.content
    segments = g.wireframe()
    states = rp.history.contacts[:, :, W_STATE]
    for k in (0, anim.player.step, len(anim._frames) - 1):
        lines = handle(session, f"/ride/shape/f{k:03d}/lines")
        expected = segment_points(g.xyz + anim.scale * u_all[k], segments)
        np.testing.assert_allclose(lines.points, expected, atol=1e-4 * g.size)  # float32 on the wire
        assert handle(session, f"/ride/shape/f{k:03d}/time").text == f"t = {rp.history.t[anim.samples[k]]:.4f} s"
        dots = handle(session, f"/ride/shape/f{k:03d}/slippers")
        for row, slipper in zip(dots.colors, g.slippers, strict=True):
            mine = [c for c, contact in enumerate(rp.system.contacts) if contact.slipper == slipper.name]
            want = BEARING_COLOR if np.any(states[anim.samples[k], mine] != 0) else FREE_COLOR
            assert tuple(int(v) for v in row) == want, (k, slipper.name)


def test_the_time_cursor_moves_the_view_and_every_chart(session, ride):
    rp = ride.replay
    anim = ride.animation
    label = next(o for o in anim.go_to.options if o.startswith("A2 lateral peak"))
    anim.go_to.value = label  # on_update: seek there
    t = anim._instants[label]
    k = anim.player.step
    frame_step = rp.history.t[anim.samples[1]] - rp.history.t[anim.samples[0]]
    assert abs(rp.history.t[anim.sample] - t) <= 0.5 * frame_step * (1 + 1e-9)  # the nearest frame
    assert [i for i, f in enumerate(anim._frames) if f.visible] == [k]
    assert anim.time.value == pytest.approx(rp.history.t[anim.sample], abs=anim.time.step)
    for chart in ride.time_charts:
        assert chart.visible
        spike = chart.handle.data[-1]
        assert chart.handle.series[-1]["label"].startswith("▏")
        (i,) = np.flatnonzero(spike)
        assert chart.handle.data[0][i] == rp.history.t[anim.sample], chart.handle.title
    # The slider moves it too, to the nearest frame.
    tenth = int(anim.samples[10])
    anim.time.value = float(rp.history.t[tenth])
    assert anim.sample == tenth
    (i,) = np.flatnonzero(ride.forces.handle.data[-1])
    assert ride.forces.handle.data[0][i] == rp.history.t[tenth]
    # Playing steps through the frames, one on screen at a time; off the ride layer it stops.
    anim._toggle_play()
    seen = set()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and len(seen) < 5:
        seen.add(tuple(i for i, f in enumerate(anim._frames) if f.visible))
        time.sleep(0.02)
    assert len(seen) >= 5
    assert all(len(v) == 1 for v in seen)
    session.show_layer("Model")
    assert not anim.player.playing
    assert handle(session, "/supports").visible
    anim._toggle_play()  # pause again (it would resume on the ride layer)
    assert anim.play.label == "Play"


def test_the_history_csv_has_the_3d_columns(session, ride):
    ride._export()
    name = next(k for k in session.downloads if k.endswith("r1-history.csv"))
    rows = list(csv.reader(io.StringIO(session.downloads[name].decode())))
    assert rows[0][:2] == ["t [s]", "X [in]"]
    assert "cg roll [rad]" in rows[0]
    assert "F1.lateral_force [lbf]" in rows[0]
    rp = ride.replay
    assert len(rows) == rows_after(len(rp.history.t), rp.prepared.spec.history.every) + 1  # min–max decimated
    ens = rp.result.ensemble
    for kind in ("vertical", "lateral", "resultant"):
        column = rows[0].index(f"A2_{kind} [lbf]")
        top = max(abs(float(r[column])) for r in rows[1:])
        assert top == ens.peak_force(kind)[0, ens.slipper_names.index("A2")]  # the table's peak, bit for bit


# ---- the Deformation panel


def test_the_3d_load_cases_have_the_archived_strain_energy(session, ride):
    panel = session.panels["Deformation"]
    rp = ride.replay
    assert panel.replay is rp
    arrays = ride.data.cases[0].arrays
    for s, name in enumerate(ride.data.slippers):
        case = panel.cases[name]
        assert case.strain_energy == pytest.approx(arrays["strain_energy"][1, s], rel=1e-9)
        total = sum(float(np.sum(e)) for _, e in case.element_energy.values())
        assert total == pytest.approx(case.strain_energy, rel=1e-9)
        assert case.loads.shape == (len(rp.system.grids), 6)
        assert np.abs(case.displacements[:, 1]).max() > 0  # it moves sideways too
    # The case with the largest net side load: its F_y is stated.
    name = max(panel.cases, key=lambda n: abs(panel.cases[n].loads[:, 1].sum()))
    panel.choices.refill(panel.case, panel.case.options, keep=next(o for o in panel.case.options if name in o))
    panel._draw(user=True)
    assert session.layer_name == "Deformed shape"
    handle(session, "/deformation/shape/panels")
    case = panel.cases[name]
    assert f"{case.strain_energy:.6g}" in panel.energy.content
    assert "eq. 41 in every direction" in panel.energy.content
    fy = case.loads[:, 1].sum()
    assert abs(fy) > 100
    assert f"F_y = {fy:,.0f}" in panel.energy.content
    assert "resultant peak" in panel.status.content


# ---- the Study panel


def test_the_study_panel_offers_the_lateral_peaks(session, archive_dir):
    _, ids = archive_dir
    panel = session.panels["Study"]
    pick(panel, ids["complete"])
    data = panel.data
    options = list(panel.quantity.options)
    for q in ("peak lateral force |F_y|", "peak vertical force |F_z|", "time of the lateral peak",
              "lateral force at its peak F_y (+ toward +y)", "η̈ F1.y at the resultant peak"):  # fmt: skip
        assert q in options
    panel.choices.refill(panel.quantity, options, keep="peak lateral force |F_y|")
    panel._draw_table()
    panel._draw_sweep()
    panel._draw_distribution()
    lateral = data.cases[0].arrays["peak_lateral_force"]
    s = data.slippers.index("A1")
    assert f"{lateral[:, s].mean():,.0f}" in panel.table.content
    hist = panel.histogram.handle
    assert sum(hist.data[1][1::2]) == 3  # three realizations (of F1, the first slipper drawn)
    assert hist.title.startswith("Histogram of peak lateral force")
    panel._export()
    rows = list(csv.reader(io.StringIO(session.downloads[f"study{data.id}-results.csv"].decode())))
    col = rows[0].index("A1 peak lateral force |F_y| [lbf]")
    assert [float(r[col]) for r in rows[1:]] == lateral[:, s].tolist()


# ---- a planar study afterwards


def test_a_planar_study_shows_what_it_always_showed(session, archive_dir):
    _, ids = archive_dir
    panel = session.panels["Ride"]
    pick(panel, ids["thesis"])
    rp = panel.replay
    assert not rp.spatial
    assert "Peaks match the archive." in panel.status.content
    assert panel.forces.handle.title.startswith("Slipper forces F = spring − damper")
    assert not panel.lateral.visible
    assert not panel.rotations.visible
    assert not panel.contact_lateral.visible
    assert not panel.animation.folder.visible
    assert panel.forces.cursor is None  # no time cursor: nothing plays in 3-D
    assert session.scene.get_handle_by_name("/ride/shape") is None
    deformation = session.panels["Deformation"]
    assert deformation.replay is rp
    assert "(Table 3)" in deformation.energy.content
    pick(panel, ids["complete"])  # and back
    assert panel.replay.spatial
    assert panel.animation.folder.visible


# ---- in a browser


@pytest.mark.browser
def test_the_3d_ride_renders_in_a_browser(archive_dir, tmp_path):
    if not Path(headless.CHROMIUM).exists():
        pytest.skip(f"no Chromium at {headless.CHROMIUM} (.ci/run installs Debian's chromium)")
    from web.app import Viewer

    skip_client_build()
    data, _ = archive_dir
    viewer = Viewer(LocalBackend(data), port=0, verbose=False)
    shots = {}
    try:
        with headless.chromium() as browser:
            page = headless.open_viewer(browser, viewer.url, viewport={"width": 1400, "height": 900})
            headless.wait_for_node(page, "/model/structure")
            headless.dismiss_webgl_notice(page)
            headless.open_tab(page, "Ride")
            page.get_by_text("Peaks match the archive.").first.wait_for(timeout=120_000)
            headless.choose(page, "3-D view", LAYER)
            headless.wait_for_node(page, "/ride/shape/f000/surface", timeout_s=120)
            headless.dismiss_webgl_notice(page, wait_s=2)
            page.wait_for_timeout(1500)
            assert headless.node_visible(page, "/ride")
            canvas = page.locator("canvas").first.bounding_box()
            shots["ride3d-view.png"] = page.screenshot(clip={k: canvas[k] for k in ("x", "y", "width", "height")})
            assert headless.blank_fraction(shots["ride3d-view.png"]) < 0.95, "the 3-D view is blank"
            shots["ride3d-page.png"] = page.screenshot()
            for title, name in (("Vertical slipper forces", "ride3d-forces.png"), ("cg rotation", "ride3d-cg.png")):
                chart = page.locator(".uplot", has_text=title).first
                chart.scroll_into_view_if_needed()
                shots[name] = chart.screenshot()
            cursors = page.evaluate(
                """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({chart}) => ({
                    title: (chart.root.querySelector('.u-title') || {}).textContent || '',
                    spike: Array.from(chart.data[chart.data.length - 1]).filter(v => v === 1).length,
                    label: chart.series[chart.series.length - 1].label }))"""
            )
            forces = next(c for c in cursors if c["title"].startswith("Vertical slipper forces"))
            assert forces["spike"] == 1
            assert forces["label"].startswith("▏")
    finally:
        viewer.stop()
    out = [tmp_path]
    if os.environ.get("SLEDYNE_SCREENSHOTS"):
        out.append(Path(os.environ["SLEDYNE_SCREENSHOTS"]))
    for folder in out:
        folder.mkdir(parents=True, exist_ok=True)
        for name, png in shots.items():
            (folder / name).write_bytes(png)
