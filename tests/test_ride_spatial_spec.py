"""The 3-D ride from a spec (``formulation: complete``): what it builds, and what it refuses.

- The spec's slipper laws reach the contacts: vertical and lateral stiffness, half gaps, overrides,
  Appendix A dashpots from the reduced sled's rigid mass and pitch inertia about a cg that must be
  the FE model's mass centre (computed here from the assembled lumped masses, independently).
- Bad input is refused with the field named: a grid the model lacks, a negative clearance, lateral
  data in the planar formulation, a planar modal model in 3-D, slippers that do not sit on the
  profile's rails.
- Defaults: an FE model rides the complete formulation unless the spec names one; a planar modal
  model rides the thesis formulation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from solver.ride.errors import RideInputError
from solver.ride.formulation import prepare_ride, run
from solver.ride.spec import RideSpec

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}


def _doc(**over) -> dict:
    doc = {
        "model": "mx_forebody_a.bdf",
        "formulation": "complete",
        "modes": 8,
        "slippers": {"grids": dict(GRIDS), "stiffness": 9.6e5, "gap": 0.125,
                     "lateral": {"stiffness": 4.8e5, "gap": 0.25, "damping": 30.0}},
        "velocity": 24000.0,
        "duration": 0.01,
        "profile": {"kind": "montecarlo", "vmax": 0.1, "correlation": "rail", "seed": 3},
    }  # fmt: skip
    for key, value in over.items():
        doc[key] = value
    return doc


@pytest.fixture(scope="module")
def prepared():
    return prepare_ride(
        _doc(slippers=_doc()["slippers"] | {"overrides": {"A2": {"lateral_stiffness": 2.4e5}}}), EXAMPLES
    )


def test_the_spec_laws_reach_the_contacts(prepared):
    by = {(c.slipper, c.direction): c for c in prepared.system.contacts}
    assert len(by) == 8
    assert by[("F1", "vertical")].stiffness == 9.6e5
    assert by[("F1", "vertical")].half_gap == 0.0625
    assert by[("F1", "lateral")].stiffness == 4.8e5
    assert by[("F1", "lateral")].half_gap == 0.125
    assert by[("F1", "lateral")].damping == 30.0
    assert by[("A2", "lateral")].stiffness == 2.4e5
    rails = {s.name: s.rail for s in prepared.system.slippers}
    assert rails == {"F1": "right", "F2": "left", "A1": "right", "A2": "left"}


def test_appendix_a_uses_the_fe_models_mass_centre(prepared):
    from solver.fe.assembly import assemble
    from solver.ride.spatial.prepare import _boundary, _reduction, _x_cg

    model = prepared.structural_model
    m = assemble(model).mass_diagonal_basic.reshape(-1, 6)[:, 0]
    x_cg = float((m * model.xyz[:, 0]).sum() / m.sum())
    deck = EXAMPLES / "mx_forebody_a.bdf"
    cb = _reduction(str(deck.resolve()), _boundary(list(prepared.system.slippers)), 8)
    stations = {s.name: float(model.xyz[model.grid_index[s.grid], 0]) for s in prepared.system.slippers}
    assert _x_cg(cb, stations) == pytest.approx(x_cg, rel=1e-9)
    c = {s.name: s.vertical_damping for s in prepared.system.slippers}
    assert c["F1"] == c["F2"]
    assert c["A1"] == c["A2"]
    assert c["F1"] > 0


def test_a_single_ride_reports_every_direction():
    prep, (ens, hist) = run(_doc(), EXAMPLES)
    assert ens.peak_force("vertical").shape == (1, 4)
    assert np.all(ens.peak_force("resultant") >= ens.peak_force("vertical"))
    assert np.all(ens.peak_force("resultant") >= ens.peak_force("lateral"))
    assert hist is not None and hist.eta.shape[1] == prep.system.n_dof


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda d: d["slippers"]["grids"].update(F1=99999), "slippers.grids.F1"),
        (lambda d: d["slippers"].update(rails={"F1": "right", "F2": "right", "A1": "right", "A2": "right"}),
         "slippers.rails"),
        (lambda d: d["slippers"].update(rails={"F1": "rail"}), "slippers.rails.F1"),
    ],
)  # fmt: skip
def test_bad_sleds_name_the_field(change, field):
    doc = _doc()
    change(doc)
    with pytest.raises(RideInputError) as err:
        prepare_ride(doc, EXAMPLES)
    assert err.value.field == field


@pytest.mark.parametrize(
    "change, text",
    [
        (lambda d: d["slippers"]["lateral"].update(gap=-0.1), "greater than or equal to 0"),
        (lambda d: d.update(formulation="thesis"), "slippers.lateral: the thesis formulation is planar"),
        (lambda d: d.update(model=None, modal_model="m.json"), "formulation: the complete formulation reduces"),
        (lambda d: d.update(modes=[1, 2]), "modes: the complete formulation keeps the first k"),
        (lambda d: d["slippers"].update(rails={"F9": "left"}), "slippers.rails.F9: no such slipper"),
        (lambda d: d["slippers"].update(rails={"F1": "middle"}), "slippers.rails.F1: 'middle' is not a rail"),
    ],
)
def test_bad_specs_are_refused_at_validation(change, text):
    doc = _doc()
    change(doc)
    with pytest.raises(ValidationError) as err:
        RideSpec.model_validate(doc)
    assert text in str(err.value)


def test_the_negative_clearance_error_points_at_the_field():
    doc = _doc()
    doc["slippers"]["lateral"]["gap"] = -0.1
    with pytest.raises(ValidationError) as err:
        RideSpec.model_validate(doc)
    assert err.value.errors()[0]["loc"] == ("slippers", "lateral", "gap")


def test_which_formulation_rides_by_default():
    doc = _doc()
    del doc["formulation"], doc["slippers"]["lateral"]
    assert RideSpec.model_validate(doc).resolved_formulation == "complete"
    planar = dict(doc, model=None, modal_model="modal.json", slippers={"stiffness": 1.0, "gap": 0.1})
    assert RideSpec.model_validate(planar).resolved_formulation == "thesis"


def test_a_reduction_punched_as_dmig_rides_as_the_fe_model_does(tmp_path):
    """Our own reduction of the bundled deck written as large-field DMIG and ridden from the punch:
    the same ride as from the deck (the matrices carry 15-16 digits), to 1e-7 of the peaks."""
    from solver.fe.reduced_model import reduced_from_craig_bampton, write_dmig_reduction
    from solver.ride.spatial.prepare import _boundary, _reduction

    doc = _doc()
    fe = prepare_ride(doc, EXAMPLES)
    deck = EXAMPLES / "mx_forebody_a.bdf"
    cb = _reduction(str(deck.resolve()), _boundary(list(fe.system.slippers)), 8)
    punch = tmp_path / "sled.pch"
    write_dmig_reduction(reduced_from_craig_bampton(cb, fe.structural_model), punch)
    outside = dict(doc, model=None, reduced_model=str(punch), modes=None)
    _, (ens_fe, _) = run(doc, EXAMPLES)
    prep, (ens_dmig, _) = run(outside, EXAMPLES)
    assert prep.structural_model is None
    for kind in ("vertical", "lateral"):
        np.testing.assert_allclose(ens_dmig.peak_force(kind), ens_fe.peak_force(kind), rtol=1e-7, err_msg=kind)
    with pytest.raises(RideInputError) as err:
        prepare_ride(dict(outside, modes=4), EXAMPLES)
    assert err.value.field == "modes"


def test_lateral_data_on_a_sled_that_cannot_move_sideways_there_names_the_field(tmp_path):
    """A deck whose F1 grid is held sideways (GRID PS 2) cannot carry a lateral slipper there."""
    deck = (EXAMPLES / "mx_forebody_a.bdf").read_text().splitlines()
    held = [line[:56] + "26" if line.startswith("GRID    61 ") else line for line in deck]
    (tmp_path / "held.bdf").write_text("\n".join(held) + "\n")
    with pytest.raises(RideInputError) as err:
        prepare_ride(_doc(model=str(tmp_path / "held.bdf")), EXAMPLES)
    assert err.value.field == "slippers.lateral"
    assert "grid 61 component 2" in err.value.reason
