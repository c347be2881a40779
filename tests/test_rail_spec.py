"""ProfileSpec (the validated input) and build_profile's seeds, coverage and units."""

import json

import numpy as np
import pytest
from pydantic import ValidationError

from solver.rail.profile import HeightsBuffer, SeedRecord
from solver.rail.spec import (
    KINDS,
    MonteCarloProfileSpec,
    PsdProfileSpec,
    SledyneProfileSpec,
    build_profile,
    parse_profile_spec,
    profile_spec_schema,
)

RUN = dict(velocity=24000.0, duration=2.001, units="in-lbf-s")


def test_discriminated_union_parses_each_kind():
    assert isinstance(parse_profile_spec({"kind": "sledyne", "vmax": 0.1}), SledyneProfileSpec)
    assert parse_profile_spec({"kind": "montecarlo", "vmax": 0.1, "correlation": "rail"}).correlation == "rail"
    assert parse_profile_spec({"kind": "psd", "fra_class": 3}).fra_class == 3
    assert parse_profile_spec({"kind": "measured", "path": "x.csv"}).path == "x.csv"


def test_json_schema_documents_every_field():
    schema = profile_spec_schema()
    text = json.dumps(schema)
    assert set(schema["discriminator"]["mapping"]) == set(KINDS)
    for name, model in schema["$defs"].items():
        for field, prop in model.get("properties", {}).items():
            assert prop.get("description"), f"{name}.{field} has no description"
    assert "ASSUME" in text  # the V_max assumption is stated where vmax is documented


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"kind": "sledyne"}, "vmax"),
        ({"kind": "sledyne", "vmax": -1}, "vmax"),
        ({"kind": "sledyne", "vmax": float("nan")}, "vmax"),
        ({"kind": "montecarlo", "vmax": 0.1, "seed": -3}, "seed"),
        ({"kind": "montecarlo", "vmax": 0.1, "correlation": "axle"}, "correlation"),
        ({"kind": "montecarlo", "vmax": 0.1, "colour": "red"}, "colour"),
        ({"kind": "sledyne", "vmax": 0.1, "segments": [[0.0, 1.5]]}, "segments"),
        ({"kind": "psd", "fra_class": 2, "wavelength_min": 0}, "wavelength_min"),
        ({"kind": "rough"}, "kind"),
    ],
)
def test_validation_errors_name_the_field(data, field):
    with pytest.raises(ValidationError) as exc:
        parse_profile_spec(data)
    assert field in str(exc.value)


def test_seed_is_drawn_and_recorded_when_absent():
    spec = MonteCarloProfileSpec(vmax=0.1)
    a = build_profile(spec, stations=500, units="in-lbf-s")
    b = build_profile(spec, stations=500, units="in-lbf-s")
    assert a.seeds[0].entropy != b.seeds[0].entropy
    again = build_profile(spec, stations=500, units="in-lbf-s", seed=a.seeds[0])
    assert np.array_equal(again.heights, a.heights)
    assert any(str(a.seeds[0].entropy) in n for n in a.notes)


def test_seed_argument_overrides_the_spec():
    spec = SledyneProfileSpec(vmax=0.1, seed=1)
    a = build_profile(spec, **RUN, seed=2)
    b = build_profile(SledyneProfileSpec(vmax=0.1, seed=2), **RUN)
    assert np.array_equal(a.heights, b.heights)
    assert a.seeds == (SeedRecord(2),)


@pytest.mark.parametrize(
    "spec",
    [
        SledyneProfileSpec(vmax=0.1, seed=5),
        MonteCarloProfileSpec(vmax=0.1, seed=5),
        PsdProfileSpec(fra_class=3, seed=5),
    ],
)
def test_every_random_kind_rebuilds_realization_i_alone(spec):
    ens = build_profile(spec, **RUN, n_realizations=6)
    assert ens.seeds == tuple(SeedRecord(5, (i,)) for i in range(6))
    for i in (0, 5):
        assert np.array_equal(build_profile(spec, **RUN, seed=SeedRecord(5, (i,))).heights[0], ens.heights[i])
    # Nested: children of a child seed are children of that record.
    sub = build_profile(spec, **RUN, seed=SeedRecord(5, (2,)), n_realizations=2)
    assert sub.seeds == (SeedRecord(5, (2, 0)), SeedRecord(5, (2, 1)))


def test_a_lent_buffer_holds_the_same_heights_profile_after_profile():
    """A worker builds chunk after chunk in one HeightsBuffer: each profile is bit for bit the one
    built in a fresh array, whatever the kind, track count or size of the profile before it."""
    kinds = [
        MonteCarloProfileSpec(vmax=0.1, seed=5),  # four tracks
        SledyneProfileSpec(vmax=0.1, seed=5),  # two: a smaller shape in the same memory
        PsdProfileSpec(fra_class=3, seed=5),
        PsdProfileSpec(fra_class=3, seed=5, alignment={"fra_class": 3}),  # vertical and alignment tracks
        MonteCarloProfileSpec(vmax=0.1, seed=6, correlation="rail"),
    ]
    buffer = HeightsBuffer()
    for spec in kinds:
        for n, first in ((5, 0), (3, 7)):
            fresh = build_profile(spec, **RUN, n_realizations=n, first_realization=first)
            lent = build_profile(spec, **RUN, n_realizations=n, first_realization=first, buffer=buffer)
            assert lent.tracks == fresh.tracks and lent.seeds == fresh.seeds
            assert np.array_equal(lent.heights, fresh.heights), (spec.kind, n)
            assert lent.heights.flags.c_contiguous
            assert np.shares_memory(lent.heights, buffer.take(lent.heights.shape))  # built in the buffer


def test_heights_buffer_grows_only_when_it_must():
    buffer = HeightsBuffer()
    big = buffer.take((3, 4, 10))
    small = buffer.take((2, 2, 5))
    assert small.shape == (2, 2, 5) and np.shares_memory(big, small)
    bigger = buffer.take((3, 4, 11))
    assert bigger.shape == (3, 4, 11) and not np.shares_memory(big, bigger)


def test_profile_covers_the_forward_slippers():
    for ell in (0.0, 600.0, 5000.0):  # inches; 100 ft = 1200 in
        p = build_profile(MonteCarloProfileSpec(vmax=0.1, seed=1), **RUN, slipper_offset_forward=ell)
        assert p.length >= 48024.0 + ell
        p.height(48024.0 + ell, track=p.track_of("F1"))  # inside the profile
    assert any("extended" in n for n in p.notes)


def test_stations_instead_of_a_run():
    p = build_profile(PsdProfileSpec(fra_class=4, seed=1), stations=3000, units="m-N-s")
    assert p.n_stations == 3000
    assert p.spacing == pytest.approx(0.3048 / 1.2)


def test_measured_ensemble_broadcasts_without_seeds():
    rows = [(0.0, 0.0, 0.0), (1e5, 1.0, -1.0)]
    p = build_profile({"kind": "measured", "rows": rows}, **RUN, n_realizations=3)
    assert p.heights.shape == (3, 2, 4923)
    assert p.seeds == ()
    assert np.array_equal(p.heights[0], p.heights[2])


def test_bad_build_arguments():
    spec = MonteCarloProfileSpec(vmax=0.1, seed=1)
    with pytest.raises(ValueError, match="n_realizations"):
        build_profile(spec, **RUN, n_realizations=0)
    with pytest.raises(ValueError, match="velocity and duration"):
        build_profile(spec, units="in-lbf-s")
    with pytest.raises(ValueError, match="unknown unit system"):
        build_profile(spec, velocity=1.0, duration=1.0, units="furlongs")


def test_vmax_source_is_carried_into_the_notes():
    """Where V_max comes from travels with it: the profile's notes say it beside the value (both kinds);
    without a source the note is the value alone."""
    for kind in ("montecarlo", "sledyne"):
        spec = {"kind": kind, "vmax": 0.02, "seed": 3, "vmax_source": "inferred from a test"}
        notes = build_profile(spec, velocity=24000.0, duration=0.01, units="in-lbf-s").notes
        assert "vmax = 0.02 (model length): inferred from a test" in notes
        bare = build_profile(spec | {"vmax_source": None}, velocity=24000.0, duration=0.01, units="in-lbf-s").notes
        assert "vmax = 0.02 (model length)" in bare
