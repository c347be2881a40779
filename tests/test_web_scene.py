"""The viewer's scene and GUI, at the handle level (no browser): what each panel builds for the
bundled sled and a small archive, checked against the solver and the archive it reads."""

from __future__ import annotations

import csv
import io
import time

import numpy as np
import pytest
from study_support import EXAMPLES
from web_support import SLIPPERS, build_archive, session_on_server

from solver.fe.assembly import assemble
from solver.fe.io import load_model
from solver.rail.table1 import THESIS_VMAX_INCHES, THESIS_VMAX_SOURCE
from solver.ride.decimate import rows_after
from web.animation import phase_levels
from web.backend.local import LocalBackend
from web.history_charts import CHART_ROWS
from web.mass_properties import mass_properties
from web.structure import build_geometry, element_volumes

DECK = EXAMPLES / "mx_forebody_a.bdf"


@pytest.fixture(scope="module")
def archive_dir(tmp_path_factory):
    data = tmp_path_factory.mktemp("viewer-archive")
    ids = build_archive(data)
    return data, ids


@pytest.fixture(scope="module")
def session(archive_dir):
    data, _ = archive_dir
    backend = LocalBackend(data)
    with session_on_server(backend) as s:
        yield s
    backend.close()


def handle(session, name):
    h = session.scene.get_handle_by_name(name)
    assert h is not None, f"no scene node {name}"
    return h


# ---- geometry and mass properties (pure functions)


def test_geometry_draws_every_element_of_the_bundled_sled():
    model = load_model(DECK)
    g = build_geometry(model, SLIPPERS)
    quads = sum(len(s.grids) == 4 for s in model.shells)
    trias = len(model.shells) - quads
    assert len(g.all_triangles()) == 2 * quads + trias
    lines = {line.family: line for line in g.lines}
    assert len(lines["rod"].segments) == len(model.rods)
    assert len(lines["shear panel"].segments) == 4 * len(model.shear_panels)  # outlines, not surfaces
    assert [s.name for s in g.slippers] == list(SLIPPERS)
    rails = dict(g.rails())
    assert len(rails) == 2
    for label, ends in rails.items():
        riders = [s for s in g.slippers if s.name in label]
        assert len(riders) == 2
        assert all(abs(ends[0, 1] - s.position[1]) < 1e-9 for s in riders)
        assert ends[0, 2] < min(s.position[2] for s in riders)  # under the slippers
        assert ends[0, 0] < g.xyz[:, 0].min()
        assert ends[1, 0] > g.xyz[:, 0].max()


def test_element_volumes_are_area_times_thickness_and_area_times_length():
    model = load_model(DECK)
    volumes = element_volumes(model)
    shell = model.shells[0]
    t = next(p.t for p in model.shell_properties if p.id == shell.pid)
    p = model.xyz[[model.grid_index[i] for i in shell.grids]]
    if len(p) == 4:
        area = 0.5 * np.linalg.norm(np.cross(p[2] - p[0], p[3] - p[1]))
        assert volumes[shell.id] == pytest.approx(area * t, rel=1e-12)
    rod = model.rods[0]
    a = next(q.A for q in model.rod_properties if q.id == rod.pid)
    length = np.linalg.norm(np.subtract(*model.xyz[[model.grid_index[i] for i in rod.grids]]))
    assert volumes[rod.id] == pytest.approx(a * length, rel=1e-12)


def test_mass_properties_match_the_lumped_masses_and_a_point_mass():
    model = load_model(DECK)
    system = assemble(model, lumped_mass=True)
    m = system.mass_diagonal_basic.reshape(-1, 6)[:, 2]
    mp = mass_properties(system)
    assert mp.mass == pytest.approx(m.sum(), rel=1e-12)
    assert np.allclose(mp.cg, (m[:, None] * model.xyz).sum(axis=0) / m.sum(), rtol=1e-10, atol=1e-9)
    # Pitch inertia of lumped translational masses: Σ m ((x − x_cg)² + (z − z_cg)²).
    d = model.xyz - mp.cg
    assert mp.inertia[1, 1] == pytest.approx((m * (d[:, 0] ** 2 + d[:, 2] ** 2)).sum(), rel=1e-9)
    assert np.allclose(mp.inertia, mp.inertia.T)


# ---- the session built for the bundled model and the archive


def test_model_panel_draws_the_sled_its_slippers_and_rails(session):
    panel = session.panels["Model"]
    assert panel.loaded is not None
    assert panel.loaded.slipper_grids == SLIPPERS
    g = panel.loaded.geometry
    for p in g.panels:
        mesh = handle(session, f"/model/structure/property_{p.property_id}")
        assert np.asarray(mesh.faces).shape == p.triangles.shape
        assert np.allclose(mesh.vertices, g.xyz, atol=1e-4)  # float32 on the wire
    for name in SLIPPERS:
        box = handle(session, f"/supports/slipper_{name}")
        assert np.allclose(box.position[:2], g.xyz[g.slippers[list(SLIPPERS).index(name)].index][:2])
        assert handle(session, f"/supports/labels/{name}").text.startswith(name)
    handle(session, "/supports/rail_0")
    handle(session, "/supports/rail_1")
    summary = panel.summary.content
    assert "in-lbf-s" in summary
    assert "I_yy (pitch)" in summary
    assert "53 grids" in summary
    mp = mass_properties(assemble(panel.loaded.model))
    assert f"{mp.mass:.5g}" in summary


def test_grid_labels_on_request_and_layers(session):
    panel = session.panels["Model"]
    panel.show_grid_labels.value = True
    assert session.scene.get_handle_by_name(f"/model/grid_labels/g{panel.loaded.model.grids[0].id}") is not None
    panel.show_grid_labels.value = False
    assert session.scene.get_handle_by_name("/model/grid_labels") is None
    session.show_layer("Model")
    assert handle(session, "/model").visible
    assert not handle(session, "/modes").visible
    assert session.layer.value == "Model"


def test_modes_panel_lists_the_modes_the_ride_uses(session):
    panel = session.panels["Modes"]
    modes = panel.modes
    assert modes.n_modes == 10
    # examples/mx_forebody_a.md: 103.5 Hz first, modes 1, 2, 6 vertical bending, 4, 5 in-plane.
    assert modes.frequencies_hz[0] == pytest.approx(103.5, abs=0.1)
    assert modes.kinds[0] == "vertical bending"
    assert modes.kinds[3] == modes.kinds[4] == "lateral (in-plane)"
    assert "restrained in translation at the slippers" in panel.status.content
    assert panel.choice.options[0].startswith("1: 103.5 Hz, vertical bending")
    assert "| ▶ 1 | 103.50 | vertical bending |" in panel.table.content


def test_selecting_a_mode_builds_its_frames_and_the_player_toggles_them(session):
    panel = session.panels["Modes"]
    panel.choices.refill(panel.choice, panel.choice.options, keep=panel.choice.options[1])
    panel._select(user=True)
    assert session.layer_name == "Mode shape"
    assert handle(session, "/modes").visible
    levels, sequence = phase_levels()
    assert len(levels) == 13
    assert len(sequence) == 24  # sin(2πk/24) takes 13 values
    g = session.panels["Model"].loaded.geometry
    amplitude = panel.amplitude.value / 100 * g.size
    phi = panel.modes.translations[1]
    top = int(np.argmax(levels))
    surface = handle(session, f"/modes/shape/f{top:02d}/surface")
    assert surface is not None
    # The frames are the mode shape at the cycle's levels: frame "top" is u = a·φ.
    frames = panel._frames
    assert len(frames) == 13
    seen = set()
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline and len(seen) < 5:
        seen.add(tuple(i for i, f in enumerate(frames) if f.visible))
        time.sleep(0.02)
    assert len(seen) >= 5
    assert all(len(v) == 1 for v in seen)  # always exactly one frame on screen
    assert np.isclose(np.linalg.norm(amplitude * phi, axis=1).max(), amplitude)
    panel._toggle_play()  # pause
    shown = [i for i, f in enumerate(frames) if f.visible]
    time.sleep(0.3)
    assert [i for i, f in enumerate(frames) if f.visible] == shown
    assert panel.play.label == "Play"
    panel._toggle_play()
    session.show_layer("Model")
    assert not panel.player.playing  # off the mode layer the animation stops


def test_ride_panel_re_rides_the_archived_realization(session, archive_dir):
    _, ids = archive_dir
    panel = session.panels["Ride"]
    study = panel.studies.dropdown
    panel.choices.refill(study, study.options, keep=next(o for o in study.options if o.startswith(f"{ids['thesis']}:")))
    panel.studies.pick()
    rp = panel.replay
    assert rp is not None
    assert rp.inputs.study_id == ids["thesis"]
    assert "Peaks match the archive." in panel.status.content
    case = panel.data.cases[rp.inputs.case]
    for s, name in enumerate(panel.data.slippers):
        assert rp.result.peaks[name].force == case.arrays["peak_force"][0, s]  # bit for bit
    chart = panel.forces.handle
    assert len(chart.data) == 5
    assert len(rp.history) == rp.result.integration.n_steps + 1  # every step
    assert len(chart.data[0]) <= min(CHART_ROWS, len(rp.history))  # drawn: every step, or each bucket's extremes
    assert chart.title.startswith("Slipper forces")
    # Peak markers: each slipper's series draws one point, on its line at its peak: time and force exact.
    for series, column, name in zip(chart.series[1:], chart.data[1:], ["F1", "F2", "A1", "A2"], strict=True):
        (i,) = series["points"]["filter"]
        assert chart.data[0][i] == rp.result.peaks[name].time
        assert abs(column[i]) == np.abs(column).max() == rp.result.peaks[name].force
    # Node accelerations in g: eq. (4) at the mass points, the largest one chosen first.
    node = panel.node_chart.handle
    i = int(rp.result.node_max["node"])
    assert panel.node.value == panel.node.options[i]
    assert f"{rp.result.node_max['in_g']:.4g} g" in node.series[1]["label"]
    # Drawn from every step: the chart's largest |a| is the ride's (its observer's sum, to round-off).
    drawn = np.max(np.abs(node.data[1]))
    assert abs(drawn - rp.result.node_max["in_g"]) <= 1e-12 * rp.result.node_max["in_g"]
    contact = panel.contact.handle
    assert set(np.unique(contact.data[-1])) <= {-1.0, 0.0, 1.0}
    assert contact.scales["x"]["range"][0] <= rp.result.peaks["F1"].time <= contact.scales["x"]["range"][1]


def test_ride_histories_download_as_csv_with_units(session):
    panel = session.panels["Ride"]
    panel._export()
    content = next(v for k, v in session.downloads.items() if k.endswith("history.csv"))
    rows = list(csv.reader(io.StringIO(content.decode())))
    assert rows[0][0] == "t [s]"
    assert any(h.startswith("F1_force [lbf]") for h in rows[0])
    rp = panel.replay
    every = rp.prepared.spec.history.every
    assert len(rows) == rows_after(len(rp.history), every) + 1  # the spec's min–max decimation
    f1 = [h.split(" [")[0] for h in rows[0]].index("F1_force")
    assert max(abs(float(r[f1])) for r in rows[1:]) == rp.result.peaks["F1"].force  # every extreme kept


def test_deformation_panel_strain_energy_is_table_3(session):
    ride = session.panels["Ride"]
    panel = session.panels["Deformation"]
    rp = ride.replay
    assert panel.replay is rp
    case = ride.data.cases[rp.inputs.case]
    for s, name in enumerate(ride.data.slippers):
        # ½PᵀGP (archived) and the static solve the panel draws agree to round-off.
        assert panel.cases[name].strain_energy == pytest.approx(case.arrays["strain_energy"][0, s], rel=1e-9)
    panel.choices.refill(panel.case, panel.case.options, keep=next(o for o in panel.case.options if "A1" in o))
    panel._draw(user=True)
    assert session.layer_name == "Deformed shape"
    assert f"{panel.cases['A1'].strain_energy:.6g}" in panel.energy.content
    assert "Table 3" in panel.energy.content
    handle(session, "/deformation/shape/panels")
    handle(session, "/deformation/undeformed")
    assert "strain-energy density" in panel.legend.content


def test_study_panel_tables_sweep_and_distribution(session, archive_dir):
    _, ids = archive_dir
    panel = session.panels["Study"]
    study = panel.studies.dropdown
    panel.choices.refill(
        study, study.options, keep=next(o for o in study.options if o.startswith(f"{ids['ensemble']}:"))
    )
    panel.studies.pick()
    data = panel.data
    assert data.axis_names == ["k"]
    assert all(c.realizations == 6 for c in data.cases)
    assert "STRAIN ENERGY" in panel.tables.content  # the CLI's distribution tables
    panel.choices.refill(panel.quantity, panel.quantity.options, keep="strain energy (Table 3)")
    panel._draw_table()
    panel._draw_sweep()
    panel._draw_distribution()
    sweep = panel.sweep.handle
    assert list(sweep.data[0]) == [4.8e5, 1.92e6]
    e = np.sort(data.cases[0].arrays["strain_energy"][:, data.slippers.index("F1")])
    f1 = next(i for i, s in enumerate(sweep.series) if s["label"] == "F1 (median)")
    assert sweep.data[f1][0] == pytest.approx(np.median(e))
    assert sweep.bands
    assert len(sweep.bands) == 4  # one p10–p90 band per slipper
    hist = panel.histogram.handle
    assert np.all(np.diff(hist.data[0]) > 0)
    assert sum(hist.data[1][1::2]) == 6  # staircase over 6 rides
    exceed = panel.exceedance.handle
    assert exceed.scales["x"]["distr"] == 3  # log return period
    assert np.allclose(exceed.data[0], 7 / (7 - np.arange(1, 7)))  # T = (n+1)/(n+1−i), n = 6
    assert "mean (p99)" in panel.table.content
    panel._export()
    rows = list(csv.reader(io.StringIO(session.downloads[f"study{data.id}-results.csv"].decode())))
    assert len(rows) == 1 + 12
    assert "F1 strain energy (Table 3) [in·lbf]" in rows[0]


def test_new_study_form_submits_and_follows_the_job(session):
    panel = session.panels["New study"]
    panel.name.value = "from the form"
    panel.stiffness.value = "480000, 960000"
    panel.duration.value = 0.05
    panel.realizations.value = 2
    spec = panel.form_spec()
    assert spec["grid"] == [{"name": "k", "path": "slippers.stiffness", "values": [480000.0, 960000.0]}]
    assert spec["base"]["profile"] == {  # the form's default: the thesis examples' inferred V_max, labelled
        "kind": "montecarlo", "correlation": "slipper", "vmax": THESIS_VMAX_INCHES, "vmax_source": THESIS_VMAX_SOURCE,
    }  # fmt: skip
    panel._submit()
    assert panel.submit.disabled
    assert panel.progress.visible
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and "succeeded" not in panel.status.content:
        time.sleep(0.2)
    assert "**succeeded**, 4 of 4 rides done" in panel.status.content, panel.status.content
    assert panel.progress.value == 100.0
    study = session.panels["Study"].studies.dropdown
    deadline = time.monotonic() + 30  # the follower publishes the new study right after showing it
    while time.monotonic() < deadline and not any("from the form" in o for o in study.options):
        time.sleep(0.1)
    assert any("from the form" in o for o in study.options)


def test_new_study_form_shows_why_it_was_refused(session):
    panel = session.panels["New study"]
    panel.stiffness.value = "stiff"
    panel._submit()
    assert panel.status.content == "⚠ slipper stiffness: 'stiff' is not a list of numbers"
    panel.stiffness.value = "-5"
    panel._submit()  # the spec's own validation, word for word
    assert panel.status.content.startswith("⚠ base.slippers.stiffness: Input should be greater than 0")


def test_the_deformation_tab_rides_a_case_of_its_own(session):
    ride = session.panels["Ride"]
    panel = session.panels["Deformation"]
    shown = ride.replay.inputs.case
    assert panel.ride_case.value.startswith(f"case {shown}:")  # it follows the Ride tab …
    other = next(o for o in panel.ride_case.options if not o.startswith(f"case {shown}:"))
    panel.ride_case.value = other
    panel._ride_here()  # … and loads another case's ride without the Ride tab
    index = int(other.split(":")[0].split()[1])
    assert panel.replay.inputs.case == index and ride.replay.inputs.case == shown
    arrays = panel.studies.data.cases[index].arrays
    for s, name in enumerate(panel.studies.data.slippers):
        assert panel.cases[name].strain_energy == pytest.approx(arrays["strain_energy"][0, s], rel=1e-9)


def test_the_ride_tab_overlays_another_cases_ride(session, archive_dir):
    _, ids = archive_dir
    panel = session.panels["Ride"]
    study = panel.studies.dropdown  # the planar thesis study, whatever the tests before this one showed
    panel.choices.refill(study, study.options, keep=next(o for o in study.options if o.startswith(f"{ids['thesis']}:")))
    panel.studies.pick()
    shown = panel.replay.inputs.case
    other = next(o for o in panel.compare.options[1:] if not o.startswith(f"case {shown}:"))
    panel.compare.value = other  # on_update: ride again, both drawn
    try:
        label, o = panel.compared()
        chart = panel.forces.handle
        assert [s["label"] for s in chart.series[5:9]] == [f"{n} ({label})" for n in ("F1", "F2", "A1", "A2")]
        at = np.searchsorted(o.history.t, chart.data[0])  # the other ride has the same steps (same h)
        names = [s.name for s in o.system.slippers]
        for j, n in enumerate(("F1", "F2", "A1", "A2")):
            np.testing.assert_array_equal(chart.data[5 + j], o.history.total[at, names.index(n)])
    finally:
        panel.compare.value = panel.compare.options[0]
