"""Quasi-steady aero loads in the 3-D ride (docs/ride-3d.md, *Aerodynamic loads*).

The resultant about the cg, F_z = L and M_y = (h_T − h_cg)T − (h_D − h_cg)D − (x_L − x_cg)L, is
applied to the rigid body mass-proportionally: g = M R (Rᵀ M R)⁻¹ w, w = (0, L, 0, M_y, 0) on
(y, z, rx, ry, rz). Checked here:

- a free sled (every contact in its gap) so loaded accelerates as a rigid body, η̈ = R α, and the
  load does the wrench's virtual work on each rigid motion (Rᵀ g = w); on the level frame α is
  (L/m, M_y/I) in closed form, and the ride reports the pitch with M_y's sign;
- the schedule's L and M_y are the planar ride's F_S + W and −M_S (nose-down pitch positive);
- the static start on stiff slippers at two stations (statically determinate station sums): the
  slipper force sum changes by −L, and a pitch moment moves M_y/d from the aft station to the fore;
- without aero the shared load is formed exactly as before, and a zero aero table rides the same
  bits as none; the compiled ride's first η̈ with aero is the NumPy equations';
- the spec: aero is accepted in the complete formulation and a bad table is refused, field named.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from spatial_support import first_step
from test_ride_spatial_planar import MASSES, STATIONS, complete, frame, one_spec
from test_ride_spatial_ride import DECK, GRIDS, SPACING, V, _profile

from solver.fe.io import load_model
from solver.rail.profile import RailProfile
from solver.ride.equations import QuasiSteadyLoads, Velocity
from solver.ride.formulation import prepare_ride
from solver.ride.kernel import W_TOTAL
from solver.ride.spatial import integrator
from solver.ride.spatial.equations import (
    AERO_NOTE,
    accelerations,
    aero_wrench,
    cg_station,
    external_load,
    rigid_basis,
)
from solver.ride.spatial.ride import (
    contact_tracks,
    load_at,
    ride,
    rigid_summary,
    schedule,
    spatial_arrays,
)
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system
from solver.ride.spec import RideSpec

G = 386.08858267716535  # in/s²
FORE, AFT = 160.0, 20.0  # in: the frame's slipper stations (``SLIPPERS``)


def loads(times=(0.0,), thrust=None, drag=None, lift=None, station=None, h_T=0.0, h_D=0.0, h_cg=0.0):
    """The planar ride's tables (``AeroSpec.loads``): a table not given is zero at every time."""
    tables = [np.zeros(len(times)) if a is None else np.asarray(a, float) for a in (thrust, drag, lift, station)]
    return QuasiSteadyLoads(np.asarray(times, float), *tables, h_T, h_D, h_cg)


@pytest.fixture(scope="module")
def deck():
    """The bundled deck on four slippers held both ways, as ``test_ride_spatial_ride`` reduces it (8
    modes: the same generated kernel serves both files)."""
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 80.0, 4.8e5, 0.125, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in GRIDS.items()
    ]
    return build_spatial_system(load_model(DECK), laws, n_modes=8)


def _free_acceleration(system, g):
    """η̈ of the sled at rest at η = 0 on flat rails: every contact inside its gap, no force."""
    n, C = system.n_dof, len(system.contacts)
    acc, forces = accelerations(system, np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, C)), np.zeros((1, C)), g)
    assert not forces.state.any()
    return acc[0]


# ---------------------------------------------------------------- the wrench on the rigid body


@pytest.mark.parametrize("sled", ["deck", "level frame", "rising frame"])
def test_a_free_sled_accelerates_as_a_rigid_body(sled, deck):
    system = {
        "deck": lambda: deck,
        "level frame": lambda: complete(frame(), 8, gap=0.125),
        "rising frame": lambda: complete(frame(heights=np.linspace(0.0, 30.0, len(STATIONS))), 8, gap=0.125),
    }[sled]()
    aero = loads(thrust=[2.0e3], drag=[5.0e2], lift=[7.0e2], station=[120.0], h_T=30.0, h_D=10.0, h_cg=12.0)
    wrench = aero_wrench(system, aero)
    L, M_y = wrench.amplitudes(np.zeros(1))[:, 0]
    assert L == 700.0
    assert M_y == pytest.approx(18.0 * 2.0e3 + 2.0 * 5.0e2 - (120.0 - wrench.x_cg) * 700.0, rel=1e-14)
    w = np.array([0.0, L, 0.0, M_y, 0.0])
    g = external_load(system, gravity=0.0, aero=wrench)
    R = rigid_basis(system)
    alpha = np.linalg.solve(R.T @ system.mass @ R, w)
    acc = _free_acceleration(system, g)
    # η̈ = R α: a solve of M η̈ = M R α, round-off (measured ≤ 4·10⁻¹⁵)
    np.testing.assert_allclose(acc, R @ alpha, rtol=0, atol=1e-10 * np.abs(R @ alpha).max())
    # the load's virtual work on each rigid motion is the wrench: forces to 10⁻¹⁰ of L, moments of M_y
    work = R.T @ g
    np.testing.assert_allclose(work[:2], w[:2], rtol=0, atol=1e-10 * L)
    np.testing.assert_allclose(work[2:], w[2:], rtol=0, atol=1e-10 * abs(M_y))
    if sled == "deck":  # held both ways at four slippers: the ride's rigid summary finds α, pitch with M_y's sign
        summary = rigid_summary(system, acc[None])[0]
        np.testing.assert_allclose(summary, alpha, rtol=0, atol=1e-10 * np.abs(alpha).max())
        assert np.sign(summary[3]) == np.sign(M_y) != 0
    if sled == "level frame":  # point masses in one plane: m and I about the cg in closed form
        m = 2 * MASSES.sum()
        x_cg = 2 * (MASSES * STATIONS).sum() / m
        inertia = 2 * (MASSES * (STATIONS - x_cg) ** 2).sum()
        assert wrench.x_cg == pytest.approx(x_cg, rel=1e-12)
        np.testing.assert_allclose(alpha[[1, 3]], [L / m, M_y / inertia], rtol=1e-10)
        np.testing.assert_allclose(alpha[[0, 2, 4]], 0.0, atol=1e-10 * abs(M_y / inertia))


def test_the_fore_aft_column_is_left_out(deck):
    """The fore-aft rigid motion is prescribed: on the coordinates integrated its column is round-off."""
    R = deck.rigid_coordinates
    heave = R[:, 2] @ deck.mass @ R[:, 2]
    assert R[:, 0] @ deck.mass @ R[:, 0] < 1e-20 * heave  # measured 6·10⁻³⁰
    np.testing.assert_array_equal(rigid_basis(deck), R[:, 1:])


def test_the_schedule_carries_lift_and_the_planar_pitch_moment_reversed(deck):
    """L(t) and M_y(t) at the half steps: the planar ride's F_S + W and −M_S (its pitch is nose up, the
    3-D ride's nose down), the tables linear between times and held at their ends; exact but for the
    planar's other order of operations (10⁻¹² of the largest term)."""
    aero = loads(times=[0.001, 0.003, 0.004], thrust=[1e4, 3e4, 2e4], drag=[2e3, 4e3, 6e3], lift=[-5e3, 8e3, 1e3],
                 station=[100.0, 140.0, 90.0], h_T=40.0, h_D=25.0, h_cg=18.0)  # fmt: skip
    wrench = aero_wrench(deck, aero)
    sched = schedule(Velocity.constant(V), 0.0, 2e-4, 30, wrench)
    plain = schedule(Velocity.constant(V), 0.0, 2e-4, 30)
    assert sched.shape == (61, 5) and plain.shape == (61, 3)
    np.testing.assert_array_equal(sched[:, :3], plain)
    t = 1e-4 * np.arange(61)
    for i in (0, 9, 10, 17, 25, 35, 40, 60):  # before, at and between table times, and after
        f_s, m_s = aero.at(t[i], weight=0.0, x_cg=wrench.x_cg)
        assert sched[i, 3] == pytest.approx(f_s, rel=1e-14)
        assert sched[i, 4] == pytest.approx(-m_s, abs=1e-12 * 1e6)


# ---------------------------------------------------------------- the static start


def flat_rails(length: float = 400.0, spacing: float = 2.0) -> RailProfile:
    return RailProfile("measured", spacing, np.zeros((1, 2, round(length / spacing) + 1)), ("right", "left"))


def static_station_sums(monkeypatch, aero):
    """(fore, aft) slipper force sums at t = 0 of a ride of the level frame on stiff slippers (no gap)
    from the static start, and the sled's weight."""
    monkeypatch.setattr(integrator, "KERNEL", "generic")  # compiled once, cached for any sled
    system = complete(frame(), 8, gap=0.0, damping=100.0, modal_damping=0.02)
    ens, hist = ride(system, flat_rails(), velocity=2000.0, duration=1e-4, gravity=True, aero=aero, history_every=1)
    assert (AERO_NOTE in ens.notes) == (aero is not None)
    total = dict(zip(ens.slipper_names, hist.contacts[0, :, W_TOTAL], strict=True))  # up on the sled
    return np.array([total["F1"] + total["F2"], total["A1"] + total["A2"]]), 2 * MASSES.sum() * G


@pytest.mark.parametrize(
    "case",
    [
        "lift at the cg's station",
        "lift ahead of the cg",
        "thrust and drag off the cg's height",
        "thrust, drag and lift aft: lifted off",
    ],
)
def test_the_static_start_carries_the_aero_resultant_by_the_lever_rule(monkeypatch, case):
    """Two stations d = 140 in apart: their sums are statically determinate. A lift L at x_L takes
    L (x_L − x_A)/d off the fore station and L (x_F − x_L)/d off the aft (ΣF changes by exactly −L);
    a pitch moment M_y (nose down) moves M_y/d from the aft station to the fore. Tolerance 10⁻⁹ of the
    weight: the static start balances forces to 10⁻¹⁰ of the largest load (Newton; measured ≤ 10⁻¹⁴)."""
    x_cg = 2 * (MASSES * STATIONS).sum() / (2 * MASSES.sum())
    aero = {
        "lift at the cg's station": loads(lift=[600.0], station=[x_cg]),
        "lift ahead of the cg": loads(lift=[900.0], station=[150.0]),
        "thrust and drag off the cg's height": loads(thrust=[3.0e3], drag=[1.2e3], h_T=35.0, h_D=5.0, h_cg=20.0),
        "thrust, drag and lift aft: lifted off": loads(
            thrust=[3.0e3], drag=[1.2e3], lift=[2.5e3], station=[40.0], h_T=35.0, h_D=5.0, h_cg=20.0
        ),
    }[case]
    before, weight = static_station_sums(monkeypatch, None)
    after, _ = static_station_sums(monkeypatch, aero)
    np.testing.assert_allclose(before.sum(), weight, rtol=1e-9)  # the weight alone first
    T, D, L, x_L = aero.thrust[0], aero.drag[0], aero.lift[0], aero.lift_station[0]
    d = FORE - AFT
    pitch = (aero.thrust_height - aero.cg_height) * T - (aero.drag_height - aero.cg_height) * D  # M_y of T and D
    expected = np.array([-L * (x_L - AFT) / d + pitch / d, -L * (FORE - x_L) / d - pitch / d])
    change = after - before
    assert abs(change.sum() + L) <= 1e-9 * weight
    np.testing.assert_allclose(change, expected, rtol=0, atol=1e-9 * weight)
    if weight < L:  # lifted off (2500 lbf against 1784): it hangs on the far faces, the same law without a gap
        assert after.sum() < 0


# ---------------------------------------------------------------- no aero: the bits of before


def test_without_aero_the_shared_load_is_formed_as_before(deck):
    """``_at`` with no aero vectors stores f = load_g − a·load_a, the operations of before, bit for bit;
    with them, what the static start's ``load_at`` forms (the same operations in NumPy)."""
    velocity = Velocity(np.array([0.0, 0.002]), np.array([2.0e4, 2.6e4]))  # a ≠ 0: load_a counts
    prof = _profile(np.zeros(40), np.zeros(40))
    heights, tracks, _ = contact_tracks(deck, prof)
    arrays = spatial_arrays(deck, tracks)
    n = deck.n_dof
    load_g = np.ascontiguousarray(external_load(deck, gravity=G))
    load_a = np.ascontiguousarray(deck.downtrack_inertia)
    wrench = aero_wrench(deck, loads(thrust=[3e4], drag=[1e4], lift=[2e4], station=[150.0], h_T=40.0, h_cg=18.0))
    work = integrator.Work.zeros(n, len(deck.contacts), len(deck.slippers), 1)
    prof_lanes = np.ascontiguousarray(np.moveaxis(heights, 0, -1))
    for vectors, sched in ((np.zeros((0, n)), schedule(velocity, 0.0, 1e-4, 10)),
                           (wrench.vectors, schedule(velocity, 0.0, 1e-4, 10, wrench))):  # fmt: skip
        for i in (0, 3, 20):
            integrator._at(i, sched, load_g, load_a, vectors, prof_lanes, arrays.contacts, 1.0 / SPACING, work, (0,))
            if len(vectors) == 0:
                np.testing.assert_array_equal(work.load, load_g - sched[i, 2] * load_a)
            np.testing.assert_array_equal(work.load, load_at(sched, i, load_g, load_a, vectors))
            assert (len(vectors) == 0) == np.array_equal(work.load, load_g - sched[i, 2] * load_a)


def test_a_zero_aero_table_rides_the_bits_of_no_aero(deck):
    """The default kernel, 0.02 s over rough rails with contacts switching from the static start: a ride
    with every aero table zero adds 0·G to the load, so it has the bits of a ride without aero."""
    rng = np.random.default_rng(3)
    rows = np.cumsum(0.01 * rng.standard_normal((2, 300)), axis=1)
    prof = _profile(*rows, alignment=0.02 * rng.standard_normal((2, 300)))
    run = dict(velocity=V, duration=0.02, history_every=1, gravity=True)
    ens0, hist0 = ride(deck, prof, **run)
    ens1, hist1 = ride(deck, prof, aero=loads(times=[0.0, 0.01], thrust=[0, 0], lift=[0, 0], h_T=5.0), **run)
    assert ens1.impacts.sum() > 0  # the rails do knock the slippers about
    for a, b in ((hist0.eta, hist1.eta), (hist0.eta_ddot, hist1.eta_ddot), (hist0.contacts, hist1.contacts),
                 (ens0.peak, ens1.peak), (ens0.peak_acc, ens1.peak_acc), (ens0.impacts, ens1.impacts)):  # fmt: skip
        np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------- the compiled ride


def test_the_compiled_evaluation_with_aero_is_the_numpy_equations(deck):
    """As ``test_ride_spatial_ride``'s check (contacts in every state): the first recorded η̈ of the
    compiled ride with aero against ``accelerations`` with ``external_load``'s aero term, 10⁻¹¹ of the
    largest η̈; the aero term itself is far above that."""
    aero = loads(times=[0.0, 1e-3], thrust=[4e4, 5e4], drag=[1e4, 2e4], lift=[3e4, 1e4], station=[150.0, 120.0],
                 h_T=40.0, h_D=25.0, h_cg=18.0)  # fmt: skip
    load = external_load(deck, gravity=G, aero=aero_wrench(deck, aero), time=0.0)
    compiled, expected, forces, state = first_step(deck, 7, load, velocity=V, spacing=SPACING, gravity=True, aero=aero)
    assert set(forces.state[0]) >= {-1.0, 1.0}
    scale = np.abs(expected).max()
    np.testing.assert_allclose(compiled, expected, rtol=0, atol=1e-11 * scale)
    without, _ = accelerations(deck, *state, external_load(deck, gravity=G))
    assert np.abs(without - expected).max() > 1e-6 * scale


# ---------------------------------------------------------------- the spec


def test_the_spec_takes_aero_in_the_complete_formulation(tmp_path):
    doc = one_spec(tmp_path, frame()) | {"formulation": "complete"}
    aero = {"times": [0.0, 0.01], "lift": [500.0, 800.0], "thrust": [2e3, 2e3], "lift_station": [120.0, 110.0],
            "thrust_height": 30.0, "cg_height": 12.0}  # fmt: skip
    prep = prepare_ride(doc | {"aero": aero}, tmp_path)
    assert AERO_NOTE in prep.notes
    got = prep.ride_kwargs()["aero"]
    np.testing.assert_array_equal(got.lift, [500.0, 800.0])
    np.testing.assert_array_equal(got.lift_station, [120.0, 110.0])
    np.testing.assert_array_equal(got.drag, [0.0, 0.0])
    assert (got.thrust_height, got.drag_height, got.cg_height) == (30.0, 0.0, 12.0)
    plain = prepare_ride(doc, tmp_path)
    assert plain.ride_kwargs()["aero"] is None and AERO_NOTE not in plain.notes
    assert cg_station(prep.system) == pytest.approx(2 * (MASSES * STATIONS).sum() / (2 * MASSES.sum()), rel=1e-12)


@pytest.mark.parametrize(
    ("aero", "message"),
    [
        ({"times": [0.0, 1.0], "lift": [1.0, 2.0, 3.0]}, "lift has 3 entries for 2 times"),
        ({"times": [0.0, 1.0], "lift": [1.0, 2.0], "lift_station": [3.0]}, "lift_station has 1 entries for 2 times"),
        ({"times": [1.0, 0.0], "drag": [1.0, 2.0]}, "times must increase"),
    ],
)
def test_a_bad_aero_table_is_still_refused_with_the_field_named(tmp_path, aero, message):
    doc = one_spec(tmp_path, frame()) | {"formulation": "complete", "aero": aero}
    with pytest.raises(ValidationError) as err:
        RideSpec.model_validate(doc)
    (e,) = err.value.errors()
    assert e["loc"][0] == "aero" and message in e["msg"]
