"""The New-study form builds 3-D studies (issue 14): the formulation, the slippers' side faces, pads
and rails, the rails' alignment — checked against the product's own spec models (``StudySpec``,
and ``RideSpec`` for every case of the study's plan), through the GUI handles of a session on a
``ViserServer`` (no browser); and the 3-D ride's opening camera, computed from a bounding box."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from study_support import EXAMPLES
from web_support import session_on_server

from solver.study.spec import StudySpec, plan
from web import camera
from web.backend.local import LocalBackend
from web.panels import submit
from web.panels.submit_spatial import ALIGNMENTS, FORMULATIONS, RAIL_LAYOUTS, SpatialChoice

GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
COMPLETE = next(label for label, f in FORMULATIONS.items() if f == "complete")
THESIS = next(label for label, f in FORMULATIONS.items() if f == "thesis")
MONORAIL = next(label for label, r in RAIL_LAYOUTS.items() if r == "monorail")
LATERAL_KEYS = ("lateral", "pad_width", "rails")


def _planar_fields(**changes) -> dict:
    fields = dict(
        name="3-D", slipper_grids=dict(GRIDS), stiffness=[9.6e5], gap=[0.125], speed=[24000.0], duration=0.05,
        profile="PSD synthesis, FRA class 6", vmax=0.1, realizations=2, seed=7, modes=8,
    )  # fmt: skip
    return fields | changes


def _validated(spec: dict) -> StudySpec:
    spec["base"]["model"] = str(EXAMPLES / "mx_forebody_a.bdf")
    return StudySpec.model_validate(spec)


# ---- the spec the 3-D fields build


def test_the_3d_fields_build_a_complete_study_whose_every_case_validates():
    choice = SpatialChoice(
        lateral_stiffness=[4.8e5], lateral_gap=[0.0625, 0.125], lateral_damping=None, pad_width=2.0,
        slipper_rails={"F1": "right", "A1": "right", "F2": "left", "A2": "left"}, alignment=6, alignment_coherence=0.5,
    )  # fmt: skip
    spec = submit.build_spec(**_planar_fields(), spatial_choice=choice)
    parsed = _validated(spec)
    base = parsed.base
    assert base.formulation == "complete"
    assert base.slippers.lateral.stiffness == 4.8e5 and base.slippers.lateral.gap == 0.0625
    assert base.slippers.lateral.damping is None  # blank: c_y = c_s, which the run notes as ASSUMED
    assert base.slippers.pad_width == 2.0 and base.slippers.rails["F2"] == "left"
    assert base.profile.alignment.fra_class == 6 and base.profile.alignment.coherence == 0.5
    cases = plan(parsed).cases  # each case is validated by RideSpec as it is expanded
    assert [c.parameters["gap_y"] for c in cases] == [0.0625, 0.125]
    rides = [c.document["slippers"]["lateral"]["gap"] for c in cases]
    assert rides == [0.0625, 0.125]


def test_a_monorail_profile_and_a_monte_carlo_profile_on_it():
    choice = SpatialChoice(lateral_stiffness=[4.8e5], lateral_gap=[0.0625], rails="monorail", alignment=6,
                           alignment_coherence=0.5, slipper_rails={"F1": "right"})  # fmt: skip
    psd = submit.build_spec(**_planar_fields(), spatial_choice=choice)
    profile = psd["base"]["profile"]
    assert profile["rails"] == "monorail" and profile["alignment"] == {"fra_class": 6, "coherence": 0.0}
    assert "rails" not in psd["base"]["slippers"]  # every slipper rides the one rail: no per-slipper rails
    mc = submit.build_spec(**_planar_fields(profile="Monte Carlo, per slipper (thesis Table 1)"), spatial_choice=choice)
    assert mc["base"]["profile"] == {"kind": "montecarlo", "correlation": "rail", "vmax": 0.1, "rails": "monorail"}
    assert "alignment" not in mc["base"]["profile"]  # alignment tracks are the PSD kind's


def test_without_side_faces_the_complete_study_has_vertical_slippers_only():
    spec = submit.build_spec(**_planar_fields(), spatial_choice=SpatialChoice(lateral_stiffness=None, lateral_gap=[]))
    assert _validated(spec).base.formulation == "complete"
    assert not any(k in spec["base"]["slippers"] for k in LATERAL_KEYS)


def test_the_clone_of_the_dual_rail_example_comes_back_into_the_3d_fields():
    doc = yaml.safe_load((EXAMPLES / "mx_dual_rail_study.yaml").read_text())
    values, left = submit.form_values(doc)
    assert left == []
    assert values["formulation"] == COMPLETE and values["side_faces"] is True
    assert values["lateral_stiffness"] == "960000" and values["lateral_gap"] == "0.0625, 0.125, 0.25"
    assert values["lateral_damping"] == ""  # c_y = c_s
    assert values["profile"] == "PSD synthesis, FRA class 6" and values["alignment"] == "FRA class 6"
    assert values["alignment_coherence"] == 0.5
    thesis, left = submit.form_values(yaml.safe_load((EXAMPLES / "thesis_study.yaml").read_text()))
    assert thesis["formulation"] == THESIS and left == []
    assert not any(k in thesis for k in ("side_faces", "lateral_stiffness", "lateral_gap", "pad_width"))


# ---- the form in a session


@pytest.fixture(scope="module")
def backend(tmp_path_factory):
    b = LocalBackend(tmp_path_factory.mktemp("form-3d-archive"))
    b._run_in_background = lambda study_id: None  # the form's job here is the stored spec, not the rides
    yield b
    b.close()


@pytest.fixture(scope="module")
def panel(backend):
    with session_on_server(backend) as s:
        panel = s.panels["New study"]
        panel._follow = lambda job_id: None  # the queued jobs are not followed: nothing rewrites the status
        yield panel


@pytest.fixture
def form(panel):
    """The form as it opens, with one short ride per case."""
    panel.formulation.value = COMPLETE
    panel.spatial.side_faces.value = True
    panel.stiffness.value, panel.duration.value, panel.realizations.value = "960000", 0.05, 1
    panel.spatial.lateral_stiffness.value, panel.spatial.lateral_gap.value = "480000", "0.05"
    panel.spatial.lateral_damping.value = ""
    panel.spatial.rails.value = next(iter(RAIL_LAYOUTS))
    panel.status.content = ""
    panel.submit.disabled = False
    return panel


def _stored(backend, status: str) -> dict:
    study_id = int(status.split("(study ")[1].split(")")[0])
    return yaml.safe_load(backend.archive.get_study(study_id).spec)


def test_the_form_opens_on_the_complete_formulation_with_units_on_the_3d_fields(panel):
    assert panel.formulation.value == COMPLETE  # the default for an FE model
    assert panel.spatial.folder.visible
    assert panel.spatial.lateral_stiffness.label == "Side stiffness k_y [lbf/in]"
    assert panel.spatial.lateral_gap.label == "Side clearance ε_y [in]"
    assert panel.spatial.lateral_damping.label == "Side damping c_y [lbf·s/in]"
    assert panel.spatial.pad_width.label == "Pad width b_s [in]"
    assert panel.spatial.alignment.disabled  # the opening profile is Monte Carlo: no alignment tracks


def test_submitted_the_3d_form_stores_a_complete_study_with_the_lateral_values(form, backend):
    form.spatial.lateral_damping.value = "40"
    form.spatial.pad_width.value = 1.5
    form.spatial.slipper_rails.value = "F1=right A1=right F2=left A2=left"
    form._submit()
    assert "Job **local-" in form.status.content, form.status.content
    base = _stored(backend, form.status.content)["base"]
    assert base["formulation"] == "complete"
    assert base["slippers"]["lateral"] == {"stiffness": 480000.0, "gap": 0.05, "damping": 40.0}
    assert base["slippers"]["pad_width"] == 1.5 and base["slippers"]["rails"]["A2"] == "left"
    assert base["integrator"] == {"method": "sledyne", "steps_per_station": 10.0}
    form.spatial.pad_width.value = 0.0
    form.spatial.slipper_rails.value = ""


def test_a_blank_side_damping_is_said_to_be_the_vertical_dashpot(form, backend):
    form._show_fields()
    assert "vertical dashpot c_s" in form.spatial.damping_note.content
    assert "ASSUMED" in form.spatial.damping_note.content
    form.spatial.lateral_gap.value = "0.03, 0.06"
    form._submit()
    stored = _stored(backend, form.status.content)
    assert "damping" not in stored["base"]["slippers"]["lateral"]
    assert stored["grid"] == [{"name": "gap_y", "path": "slippers.lateral.gap", "values": [0.03, 0.06]}]
    form.spatial.lateral_damping.value = "40"
    assert form.spatial.damping_note.content == ""


def test_the_alignment_applies_to_a_psd_profile(form):
    form.profile.value = "PSD synthesis, FRA class 4"
    assert not form.spatial.alignment.disabled
    form.spatial.alignment.value = "FRA class 4"
    assert form.form_spec()["base"]["profile"]["alignment"] == {"fra_class": 4, "coherence": 0.5}
    form.spatial.rails.value = MONORAIL
    assert not form.spatial.slipper_rails.visible and not form.spatial.alignment_coherence.visible
    form.profile.value = "Monte Carlo, per slipper (thesis Table 1)"
    assert form.spatial.alignment.disabled
    assert "alignment" not in form.form_spec()["base"]["profile"]
    form.spatial.alignment.value = next(iter(ALIGNMENTS))


def test_a_thesis_choice_carries_no_lateral_field_and_builds_what_it_always_did(form):
    form.formulation.value = THESIS
    assert not form.spatial.folder.visible
    spec = form.form_spec()
    assert spec["base"]["formulation"] == "thesis"
    assert not any(k in spec["base"]["slippers"] for k in LATERAL_KEYS)
    assert "rails" not in spec["base"]["profile"] and "alignment" not in spec["base"]["profile"]
    old = submit.build_spec(
        name="viewer study", slipper_grids=dict(GRIDS), stiffness=[9.6e5], gap=[0.125], speed=[24000.0],
        duration=0.05, profile=form.profile.value, vmax=form.vmax.value, realizations=1, seed=None, modes=6,
        damping={"kind": "appendix_a", "bounce_ratio": 0.03, "pitch_ratio": 0.03}, modal_damping=0.02, gravity=True,
        integrator={"method": "sledyne", "steps_per_station": 10.0}, vmax_source=form.vmax_source.value,
    )  # fmt: skip
    assert spec == old  # the planar form's document, key for key
    form.formulation.value = COMPLETE


def test_a_negative_side_clearance_is_refused_naming_the_field(form, backend):
    before = len(backend.list_studies())
    form.spatial.lateral_gap.value = "-0.05"
    form._submit()
    assert "base.slippers.lateral.gap" in form.status.content, form.status.content
    assert "greater than or equal to 0" in form.status.content
    form.spatial.lateral_gap.value = "0.05, -0.05"  # swept: refused as the case is validated
    form._submit()
    assert "slippers.lateral.gap" in form.status.content and "Traceback" not in form.status.content
    form.spatial.lateral_gap.value = "0.05 in"
    form._submit()
    assert "side clearance ε_y: '0.05 in' is not a list of numbers" in form.status.content
    assert len(backend.list_studies()) == before
    assert not form.submit.disabled


# ---- the 3-D ride's opening camera


@pytest.fixture(scope="module")
def sled():
    """The bundled sled's drawing: its box with the rails, its panels, its four slippers."""
    from solver.fe.io import load_model
    from web.structure import build_geometry

    return build_geometry(load_model(EXAMPLES / "mx_forebody_a.bdf"), GRIDS)


def _slipper_points(g) -> np.ndarray:
    return camera.marker_points([s.position for s in g.slippers], g.size)  # as the session gives them


def _ride_pose(g, aspect=camera.ASPECT):
    lo, hi = g.bounds()
    return camera.pose(lo, hi, camera.RIDE_VIEW, size=g.size, aspect=aspect, triangles=g.xyz[g.all_triangles()],
                       slippers=_slipper_points(g))  # fmt: skip


@pytest.mark.parametrize("aspect", [0.6, 0.8, 1.6])
def test_the_ride_view_frames_the_sled_and_both_rails_from_aft_left_above(sled, aspect):
    lo, hi = sled.bounds()
    position, target = _ride_pose(sled, aspect)
    assert position[0] < lo[0]  # aft of the sled and of its rails' ends
    assert position[1] > 0.5 * (lo[1] + hi[1]) + 0.1 * sled.size  # on the left (+y) of the track
    rail_plane = max(ends[:, 2].max() for _, ends in sled.rails())
    assert position[2] > rail_plane + 0.05 * sled.size  # above the rail plane
    forward, right, up = camera.camera_axes(position - target)
    assert forward[0] > abs(forward[1])  # looking downtrack more than across
    assert 5 < np.degrees(np.arcsin(-forward[2])) < 45  # and down, slightly
    tan_y = np.tan(0.5 * camera.FOV)  # viser's default field of view

    def in_view(point) -> bool:
        q = np.asarray(point) - position
        depth = q @ forward
        return depth > 0 and abs(q @ right) <= tan_y * aspect * depth and abs(q @ up) <= tan_y * depth

    corners = camera.box_corners(lo, hi)
    assert all(in_view(corner) for corner in corners)  # the whole box of the sled and its rails
    depth = (corners - position) @ forward
    for axis in (right, up):  # centred: the box reaches as far either way
        across = ((corners - position) @ axis) / depth
        assert abs(across.max() + across.min()) < 1e-9 * np.abs(across).max()
    rails = dict(sled.rails())
    assert len(rails) == 2
    for label, ends in rails.items():  # each rail, end to end
        assert all(in_view(end) for end in ends), label


def test_no_panel_hides_a_slipper_from_the_ride_view(sled):
    triangles, points = sled.xyz[sled.all_triangles()], _slipper_points(sled)
    lo, hi = sled.bounds()
    position, target = _ride_pose(sled)
    assert _names(sled, camera.hidden(position, points, triangles)) == []
    elevation = np.degrees(np.arcsin((position - target)[2] / np.linalg.norm(position - target)))
    # the old opening view, from the right, looks at the left rail's slippers through the sled's side
    old, _ = camera.pose(lo, hi, "3/4", size=sled.size)
    assert _names(sled, camera.hidden(old, points, triangles)) == ["F2", "A2"]
    # and from 30° up the deck hides the far rail's forward slipper: why the view is lowered (to 15°)
    high = camera.pose(lo, hi, camera.RIDE_VIEW, size=sled.size)[0]  # no panels given: the first elevation
    assert _names(sled, camera.hidden(high, points, triangles)) == ["F1"]
    assert 5 < elevation < camera.AFT_ELEVATIONS[0]


def _names(sled, hidden) -> list[str]:
    """The slippers of which a point (of ``_slipper_points``'s two each) is hidden."""
    per_slipper = np.asarray(hidden).reshape(len(sled.slippers), -1).any(axis=1)
    return [s.name for s, h in zip(sled.slippers, per_slipper, strict=True) if h]


def test_the_older_views_stand_where_they_stood(sled):
    lo, hi = sled.bounds()
    for view in ("3/4", "Front", "Side", "Top"):
        position, target = camera.pose(lo, hi, view, size=sled.size, aspect=1.0)
        direction = np.asarray(camera.VIEWS[view]) / np.linalg.norm(camera.VIEWS[view])
        assert np.allclose(target, 0.5 * (lo + hi)) and np.allclose(target[:2], sled.center[:2])
        assert np.allclose(position, target + camera.VIEW_DISTANCE * sled.size * direction), view
