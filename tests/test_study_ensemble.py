"""Study chunks: strain energies against the structural solver, reproducibility of any realization."""

import numpy as np
import pytest
from study_support import small_study

from solver.fe.modal_model import slipper_constraints
from solver.fe.static import solve_static
from solver.rail.profile import HeightsBuffer
from solver.ride.spec import RideSpec, prepare
from solver.study.ensemble import run_chunk
from solver.study.spec import Chunk, StudySpec, plan


@pytest.fixture(scope="module")
def study_plan():
    return plan(StudySpec.model_validate(small_study()))


def test_strain_energy_equals_a_static_solve_of_the_inertial_loads(study_plan):
    """Table 3 via ½ Pᵀ G P must be what solve_static gives for the same eq. (41) loads."""
    case = study_plan.cases[1]
    result = run_chunk(case.document, study_plan.chunks[2], study_plan.entropy)
    prep = prepare(RideSpec.model_validate(dict(case.document, seed=study_plan.entropy)))
    system, modal, model = prep.system, prep.modal, prep.structural_model
    for r in range(result.arrays["status"].size):
        for s, name in enumerate(result.slippers):
            P = -system.masses * (system.node_matrix @ result.arrays["peak_accelerations"][r, s])
            loads = np.zeros((len(model.grids), 6))
            for g, p in zip(modal.grids, P, strict=True):
                loads[model.grid_index[g], 2] += p
            st = solve_static(model, loads, constrained=slipper_constraints(prep.slipper_grids))
            assert result.arrays["strain_energy"][r, s] == pytest.approx(st.total_strain_energy, rel=1e-9), (r, name)


def test_any_realization_rerun_alone_gives_the_same_numbers(study_plan):
    case = study_plan.cases[0]
    together = run_chunk(case.document, Chunk(0, 0, 4, 0), study_plan.entropy)
    alone = run_chunk(case.document, Chunk(0, 2, 1, 0), study_plan.entropy)
    for name in ("peak_force", "peak_time", "peak_accelerations", "strain_energy", "max_node_acceleration"):
        np.testing.assert_array_equal(alone.arrays[name][0], together.arrays[name][2], err_msg=name)
    assert alone.seeds[0] == together.seeds[2] == {"entropy": 7, "spawn_key": [2]}


def test_chunks_ridden_in_one_lent_buffer_give_the_numbers_of_fresh_ones(study_plan):
    """A worker lends one HeightsBuffer to chunk after chunk (archive.execute): every array of every
    chunk is bit for bit what the chunk gives alone."""
    buffer = HeightsBuffer()
    for chunk in study_plan.chunks:
        case = study_plan.cases[chunk.case]
        lent = run_chunk(case.document, chunk, study_plan.entropy, heights_buffer=buffer)
        fresh = run_chunk(case.document, chunk, study_plan.entropy)
        assert lent.arrays.keys() == fresh.arrays.keys()
        for name, a in fresh.arrays.items():
            np.testing.assert_array_equal(lent.arrays[name], a, err_msg=f"{chunk}: {name}")


def test_common_seeds_ride_every_case_on_the_same_rails_and_independent_ones_do_not():
    common = plan(StudySpec.model_validate(small_study(seeds="common")))
    independent = plan(StudySpec.model_validate(small_study(seeds="independent")))
    assert {c.spawn_offset for c in common.chunks} == {0}
    assert sorted({(c.case, c.spawn_offset) for c in independent.chunks}) == [(0, 0), (1, 4)]
    assert [(c.case, c.first_realization, c.count) for c in common.chunks] == [
        (0, 0, 2),
        (0, 2, 2),
        (1, 0, 2),
        (1, 2, 2),
    ]


def test_a_study_spec_error_names_the_axis():
    doc = small_study()
    doc["grid"][0]["path"] = "slippers.stifness"
    with pytest.raises(ValueError, match="axis 'k': unknown path"):
        plan(StudySpec.model_validate(doc))
