"""Study expansion: dotted paths, tied and zipped axes, deterministic order, errors naming the axis."""

import pytest
from pydantic import BaseModel, ConfigDict, Field

from solver.study.expand import Axis, StudyAxisError, content_hash, expand, set_path


class Slipper(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    stiffness: float = Field(gt=0)


class Ride(BaseModel):
    model_config = ConfigDict(extra="forbid")
    velocity: float = Field(gt=0)
    slippers: list[Slipper]
    profile: dict


BASE = Ride(
    velocity=24000.0,
    slippers=[Slipper(name=n, stiffness=9.6e5) for n in ("F1", "F2", "A1", "A2")],
    profile={"kind": "montecarlo", "vmax": 0.1},
).model_dump()


def test_tied_paths_and_cartesian_grid_in_a_stable_order():
    k = Axis("k", ("slippers.*.stiffness",), (4.8e5, 9.6e5, 1.92e6))
    prof = Axis("profile", ("profile",), ({"kind": "sledyne", "vmax": 0.1}, {"kind": "montecarlo", "vmax": 0.1}))
    cases = expand(BASE, [k, prof], [], Ride.model_validate)
    assert [c.parameters["k"] for c in cases] == [4.8e5, 4.8e5, 9.6e5, 9.6e5, 1.92e6, 1.92e6]
    assert [c.parameters["profile"]["kind"] for c in cases] == ["sledyne", "montecarlo"] * 3
    assert all({s["stiffness"] for s in c.document["slippers"]} == {c.parameters["k"]} for c in cases)
    assert len({c.hash for c in cases}) == 6
    assert [c.hash for c in expand(BASE, [k, prof], [])] == [c.hash for c in cases]  # deterministic


def test_zipped_axes_advance_together():
    v = Axis("velocity", ("velocity",), (12000.0, 24000.0))
    kf = Axis("kF", ("slippers.0.stiffness", "slippers.1.stiffness"), (1e6, 2e6))
    cases = expand(BASE, [], [[v, kf]], Ride.model_validate)
    assert [(c.parameters["velocity"], c.parameters["kF"]) for c in cases] == [(12000.0, 1e6), (24000.0, 2e6)]
    assert cases[1].document["slippers"][2]["stiffness"] == 9.6e5  # aft untouched


@pytest.mark.parametrize(
    "axes,message",
    [
        ([Axis("k", ("slippers.*.stifness",), (1.0,))], r"axis 'k': unknown path .*stifness.*fields: name, stiffness"),
        ([Axis("k", ("slippers.7.stiffness",), (1.0,))], r"axis 'k': unknown path .*not an index of a list of 4"),
        ([Axis("v", ("velocity",), ())], r"axis 'v': its list of values is empty"),
        ([Axis("v", ("velocity",), ("fast",))], r"axis 'v' \(velocity\): value \"fast\" is not valid"),
        ([Axis("k", ("slippers.*.stiffness",), (1e6, -1.0))], r"axis 'k' .*value -1.0 is not valid"),
    ],
)
def test_invalid_axes_are_named(axes, message):
    with pytest.raises(StudyAxisError, match=message):
        expand(BASE, axes, [], Ride.model_validate)


def test_zipped_axes_of_unequal_length():
    with pytest.raises(StudyAxisError, match="equally many values: a \\(2\\), b \\(3\\)"):
        expand(BASE, [], [[Axis("a", ("velocity",), (1.0, 2.0)), Axis("b", ("velocity",), (1.0, 2.0, 3.0))]])


def test_set_path_into_mappings_and_identity_of_content():
    doc = {"a": {"x": 1, "y": 2}}
    set_path(doc, "a.*", 5)
    assert doc == {"a": {"x": 5, "y": 5}}
    assert content_hash({"b": 1, "a": [1, 2]}) == content_hash({"a": [1, 2], "b": 1})


def test_a_grid_of_a_hundred_cases_validates_each_distinct_case_once():
    """10⁵ rides = 100 cases × 1000 realizations: only the 100 case documents (and the 20 axis
    values alone) are validated; realizations differ by seed only. Speed: bench/study.py."""
    calls = []
    axes = [
        Axis("k", ("slippers.*.stiffness",), tuple(1e5 * (1 + i) for i in range(10))),
        Axis("v", ("velocity",), tuple(1e4 + i for i in range(10))),
    ]
    cases = expand(BASE, axes, [], lambda d: calls.append(Ride.model_validate(d)))
    assert len(cases) == 100
    assert len(calls) == 100 + 20
