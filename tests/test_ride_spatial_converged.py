"""The converged 3-D ride (``solver.ride.spatial.converged``, docs/ride-3d.md *Converged mode*).

- Its frozen-state right-hand side is the NumPy equations' at every history row of a ride (every
  contact state, friction, a speed table, aero tables): 10⁻¹¹ of the row's largest η̈.
- Closed forms with located contact changes, on rigid bodies written here (lateral and vertical
  contacts, a pad's edge): an impact at v0 on a side face, at the centre and at a lever, and on one
  edge of a pad peaks at v0·√(k·m_eff); the converged peak is within its own error estimate of it
  and within 0.5 %. A body dropped across its half gap lands at t_c = √(2(ε/2)/g) — exact in free
  fall (the interpolant is exact for a parabola): 10⁻¹² s — and leaves after
  τ = 2(π − atan(v₁ω/g))/ω, v₁ = g t_c: 10⁻⁹ s (the in-contact steps' error, measured 1.1·10⁻¹⁰ s).
- Against SLEDYNE mode on the test sled (the bundled deck, 8 modes, gapped slippers both ways,
  rough rails with alignment, 0.02 s): SLEDYNE converges to the converged peaks at about first
  order, irregularly (its contact changes fall inside steps), so its error at h is bounded by
  Richardson's 4·|P(h) − P(h/2)| (an order p ≥ 0.42); the peaks agree within that plus the
  converged ride's estimate at 10 and 20 steps a station, and the converged levels' change falls
  level by level (to < 10⁻⁶).
- Without gaps (no state changes, only the rail's corners) the peaks converge like h⁴.
- A realization alone and in an ensemble (threads, and a study's chunks): the same bits.
- The spec takes ``integrator: {method: converged}`` in the complete formulation and refuses bad
  options naming the field; ``sledyne ride`` prints the levels and the error estimate.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from test_ride_spatial_planar import frame, one_spec
from test_ride_spatial_ride import DECK, GRIDS, SPACING, V, _profile
from test_study_spatial import CASE, ENTROPY

from cli.main import main as cli_main
from solver.fe.io import load_model
from solver.rail.profile import RailProfile
from solver.ride.equations import QuasiSteadyLoads, Velocity
from solver.ride.integrators.converged import ConvergedOptions
from solver.ride.kernel import W_STATE
from solver.ride.spatial import integrator
from solver.ride.spatial.equations import accelerations, aero_wrench, external_load
from solver.ride.spatial.ride import contact_tracks, ride, simulate, spatial_arrays
from solver.ride.spatial.system import (
    LATERAL,
    LEFT_RAIL,
    RIGHT_RAIL,
    VERTICAL,
    Contact,
    SlipperLaw,
    SpatialSystem,
    build_spatial_system,
)
from solver.ride.spec import RideSpec
from solver.study.ensemble import run_chunk
from solver.study.spec import Chunk
from solver.units import unit_system

M, K = 2.0, 8.0e5  # lbf·s²/in, lbf/in
G = unit_system("in-lbf-s").gravity
FLAT = RailProfile("measured", 10.0, np.zeros((1, 1, 400)), ("right",))  # 10 in stations, straight
SPEED = 10_000.0  # in/s: h0 = Δ/(10 v) = 10⁻⁴ s, h0·ω ≤ 0.07 for these bodies
DEFAULT = ConvergedOptions()  # tolerance 0.5 %, 1 to 5 halvings


def rigid_body(mass, contacts, gravity_force=None) -> SpatialSystem:
    """A rigid body on contacts of slipper S (coordinates S.y or S.z, then S.rx): no modes, so the
    Schur complement is M⁻¹ itself."""
    M_ = np.atleast_2d(np.asarray(mass, float))
    n = M_.shape[0]
    names = ("S.z" if contacts[0].direction == VERTICAL else "S.y", "S.rx")[:n]
    return SpatialSystem(
        units="in-lbf-s",
        coordinates=names,
        mass=M_,
        damping=np.zeros((n, n)),
        stiffness=np.zeros((n, n)),
        contacts=tuple(contacts),
        slippers=(SlipperLaw("S", 1, 0.0, 0.0),),
        gravity_force=np.zeros(n) if gravity_force is None else np.asarray(gravity_force, float),
        downtrack_inertia=np.zeros(n),
        basis=np.zeros((0, n)),
        grids=(),
        rigid_coordinates=np.zeros((n, 6)),
        elastic_frequencies_hz=np.zeros(0),
    )


def converged_ride(system, duration, y0, options=DEFAULT, gravity=False, history_every=1, profile=FLAT):
    return ride(system, profile, velocity=SPEED, duration=duration, gravity=gravity, initial=np.asarray(y0, float),
                integrator=options, history_every=history_every)  # fmt: skip


@pytest.fixture(scope="module")
def sled():
    """The test sled of ``test_ride_spatial_ride`` (8 modes, gapped both ways)."""
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 80.0, 4.8e5, 0.125, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in GRIDS.items()
    ]
    return build_spatial_system(load_model(DECK), laws, n_modes=8)


def rough(realizations=1, seed=3, stations=120) -> RailProfile:
    rng = np.random.default_rng(seed)
    rows = np.cumsum(0.01 * rng.standard_normal((realizations, 4, stations)), axis=-1)
    tracks = ("right", "left", "right.alignment", "left.alignment")
    return RailProfile("measured", SPACING, rows, tracks)


# ---------------------------------------------------------------- the right-hand side


def test_the_frozen_state_evaluation_is_the_numpy_equations_along_a_ride():
    """Every history row's η̈ against ``equations.accelerations`` at its η, η̇, rails and f(t): a
    random start (contacts on both faces and in the gap), friction μ = 0.3, an accelerating speed
    table and aero tables with corners inside the ride. Left out: rows at a station (the piece's
    segment and the next one's are both right there) and the two rows of a located change (r is at
    the edge: the state is the one before, then after, not what r's rounding says)."""
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.125, 80.0, 4.8e5, 0.125, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL,
                   friction=0.3)
        for n, g in GRIDS.items()
    ]  # fmt: skip
    system = build_spatial_system(load_model(DECK), laws, n_modes=8)
    rng = np.random.default_rng(7)
    prof = _profile(*(0.05 * rng.standard_normal((2, 40))), alignment=0.05 * rng.standard_normal((2, 40)))
    n = system.n_dof
    y0 = np.concatenate([0.2 * rng.standard_normal(n), 5.0 * rng.standard_normal(n)])
    speed = Velocity(np.array([0.0, 0.01]), np.array([V, 1.1 * V]))
    aero = QuasiSteadyLoads(np.array([0.0, 0.001, 0.002]), np.array([6e4, 6e4, 0.0]), np.array([5e3, 2e4, 2.5e4]),
                            np.array([0.0, 3e3, 4e3]), np.full(3, 150.0), 30.0, 25.0, 18.0)  # fmt: skip
    ens, hist = ride(system, prof, velocity=speed, duration=0.003, aero=aero, initial=y0, history_every=1,
                     integrator=DEFAULT)  # fmt: skip
    heights, tracks, _ = contact_tracks(system, prof)
    offsets = spatial_arrays(system, tracks).contacts[:, 8]
    pos = (hist.X[:, None] + offsets) / SPACING
    located = np.diff(hist.t, prepend=-1.0) == 0  # a located change's second row …
    located[:-1] |= located[1:]  # … and its first: both at the edge, in the state before and after it
    inside = np.all(np.abs(pos - np.round(pos)) > 1e-9, axis=1) & ~located
    i = np.floor(pos).astype(int)
    y_a, y_b = heights[0, tracks, i], heights[0, tracks, i + 1]
    rail, v = y_a + (y_b - y_a) * (pos - i), np.interp(hist.t, speed.times, speed.values)
    wrench = aero_wrench(system, aero)
    load = np.array([external_load(system, gravity=G, downtrack_acceleration=0.1 * V / 0.01, aero=wrench, time=t)
                     for t in hist.t])  # fmt: skip
    expected, forces = accelerations(system, hist.eta, hist.eta_dot, rail, v[:, None] * (y_b - y_a) / SPACING, load)
    assert set(forces.state[0]) == {-1.0, 0.0, 1.0} and ens.integration.levels[-1]["events"] > 0
    scale = np.abs(expected).max(axis=1, keepdims=True)
    worst = float(np.max(np.abs(hist.eta_ddot - expected)[inside] / scale[inside]))
    print(f"{int(inside.sum())} of {len(inside)} rows; worst {worst:.2e}")
    assert inside.sum() > 100 and worst <= 1e-11  # measured 1.4e-14 over 146 of 243 rows


# ---------------------------------------------------------------- closed forms


@pytest.mark.parametrize("lever", [0.0, 12.0])
def test_a_side_face_impact_peaks_at_v0_sqrt_k_m_eff(lever):
    """A body (m, roll inertia I) crossing its side clearance at v0 strikes the face at a lever ℓ:
    u = y + ℓφ is an undamped SDOF with 1/m_eff = 1/m + ℓ²/I, peak v0·√(k·m_eff)."""
    inertia, v0, half = 50.0, 30.0, 0.0625
    system = rigid_body(np.diag([M, inertia]), [Contact("S", LATERAL, 0, 1, lever, K, 0.0, half, RIGHT_RAIL)])
    m_eff = 1.0 / (1.0 / M + lever**2 / inertia)
    stay = math.pi * math.sqrt(m_eff / K)
    ens, _ = converged_ride(system, half / v0 + 0.9 * stay, [0.0, 0.0, v0, 0.0])
    expected = v0 * math.sqrt(K * m_eff)
    peak, report = ens.peak_force("lateral")[0, 0], ens.integration
    print(f"lever {lever}: peak {peak:.9g} vs {expected:.9g} ({peak / expected - 1:.2e}), estimate "
          f"{report.error_estimate:.2e}, levels {len(report.levels)}")  # fmt: skip
    assert report.converged
    assert abs(peak - expected) <= report.error_estimate * peak
    assert peak == pytest.approx(expected, rel=5e-3)
    assert ens.peak_force("resultant")[0, 0] == peak and ens.peak_force("vertical")[0, 0] == 0.0


def test_an_impact_on_one_edge_of_a_pad_peaks_at_v0_sqrt_k_m_eff():
    """A tilted body falls at v0 onto a pad of width b (two vertical points at ±b/2, k/2 each): the
    low edge strikes alone, u = z + (b/2)φ, 1/m_eff = 1/m + (b/2)²/I, peak v0·√(k/2·m_eff); the
    high edge stays clear throughout."""
    inertia, v0, half, b, tilt = 50.0, 30.0, 0.15, 4.0, -0.05
    edges = [Contact("S", VERTICAL, 0, 1, side * b, 0.5 * K, 0.0, half, RIGHT_RAIL) for side in (-0.5, 0.5)]
    system = rigid_body(np.diag([M, inertia]), edges)
    m_eff = 1.0 / (1.0 / M + (b / 2) ** 2 / inertia)
    arrive, stay = (half + 0.5 * b * tilt) / v0, math.pi * math.sqrt(m_eff / (0.5 * K))  # edges at z ± (b/2)·tilt
    ens, hist = converged_ride(system, arrive + stay + 1e-4, [0.0, tilt, -v0, 0.0])
    expected = v0 * math.sqrt(0.5 * K * m_eff)
    peak, report = ens.peak_force("vertical")[0, 0], ens.integration
    print(f"pad: peak {peak:.9g} vs {expected:.9g} ({peak / expected - 1:.2e}), estimate {report.error_estimate:.2e}")
    assert np.all(hist.contacts[:, 0, W_STATE] == 0.0)  # the high edge (−b/2) never touches
    assert ens.impacts[0].tolist() == [0, 1]
    assert abs(peak - expected) <= report.error_estimate * peak
    assert peak == pytest.approx(expected, rel=5e-3)


def test_a_dropped_body_lands_and_leaves_when_the_closed_form_says():
    """At rest mid-gap under gravity: free fall to the face at t_c = √(2(ε/2)/g), then undamped
    contact, x = −(g/ω²)(1 − cos ωτ) − (v₁/ω) sin ωτ, back to the face after τ = 2(π − atan(v₁ω/g))/ω."""
    half = 0.0625
    system = rigid_body([[M]], [Contact("S", VERTICAL, 0, -1, 0.0, K, 0.0, half, RIGHT_RAIL)], gravity_force=[M])
    omega = math.sqrt(K / M)
    t_c = math.sqrt(2 * half / G)
    v1 = G * t_c
    tau = 2 * (math.pi - math.atan(v1 * omega / G)) / omega
    ens, hist = converged_ride(system, t_c + tau + 2e-3, [0.0, 0.0], gravity=True)
    state = hist.contacts[:, 0, W_STATE]
    land = np.flatnonzero(state != 0.0)[0]
    leave = land + np.flatnonzero(state[land:] == 0.0)[0]
    print(f"land {hist.t[land] - t_c:.3e} s, leave {hist.t[leave] - t_c - tau:.3e} s off; "
          f"estimate {ens.integration.error_estimate:.2e}")  # fmt: skip
    assert hist.t[land] == pytest.approx(t_c, abs=1e-12)  # free fall: a parabola, exact on the interpolant
    assert hist.t[leave] == pytest.approx(t_c + tau, abs=1e-9)
    assert hist.t[land - 1] == hist.t[land] and hist.t[leave - 1] == hist.t[leave]  # both sides are read
    assert ens.impacts[0, 0] == 1
    assert ens.contact_fraction[0, 0] * ens.n_steps * ens.step == pytest.approx(tau, abs=1e-9)


# ---------------------------------------------------------------- against SLEDYNE mode


def test_converged_and_sledyne_mode_agree_within_their_errors(sled, monkeypatch):
    """SLEDYNE mode's error at h is bounded by Richardson's 4·|P(h) − P(h/2)| (1/(1 − 2^−p) for an order
    p ≥ 0.42; measured p 0.5–1.5 between successive halvings from 10 to 320 steps a station on this
    ride, always low: its contact changes fall inside steps and its peaks are read at their ends)."""
    monkeypatch.setattr(integrator, "KERNEL", "generic")  # compiled once for any sled
    prof = rough()
    every = ConvergedOptions(max_refinements=3, min_refinements=3, tolerance=1e-9)
    conv, _ = simulate(sled, prof, velocity=V, duration=0.02, integrator=every)
    C = conv.peak_force("resultant")[0]
    levels = conv.integration.levels
    changes = [lv["relative_change"] for lv in levels[1:]]
    P = {sps: simulate(sled, prof, velocity=V, duration=0.02, steps_per_station=sps)[0].peak_force("resultant")[0]
         for sps in (10, 20, 40)}  # fmt: skip
    for sps in (10, 20):
        pece_error = 4 * np.abs(P[sps] - P[2 * sps])
        print(f"{sps} steps a station: off {np.abs(P[sps] - C) / C}, bound {(changes[-1] * C + pece_error) / C}")
        assert np.all(np.abs(P[sps] - C) <= changes[-1] * C + pece_error)
    assert np.all(np.abs(P[40] - C) < np.abs(P[20] - C)) and np.all(np.abs(P[20] - C) < np.abs(P[10] - C))
    print("converged levels' change", changes)
    assert np.all(np.diff(changes) < 0), changes
    assert changes[-1] < 1e-6
    assert levels[0]["events"] > 10  # contacts do change state in this ride


def test_without_gaps_the_peaks_converge_at_fourth_order():
    """Zero clearance both ways: no state changes; the rail's corners restart the history, and the
    peaks — located inside steps on a cubic — converge like h⁴ (measured 4.3 and 3.4 bits a halving)."""
    laws = [
        SlipperLaw(n, g, 9.6e5, 0.0, 80.0, 4.8e5, 0.0, 40.0, rail=RIGHT_RAIL if n.endswith("1") else LEFT_RAIL)
        for n, g in GRIDS.items()
    ]
    system = build_spatial_system(load_model(DECK), laws, n_modes=8)
    every = ConvergedOptions(max_refinements=3, min_refinements=3, tolerance=1e-12)
    ens, _ = simulate(system, rough(), velocity=V, duration=0.02, integrator=every)
    changes = np.array([lv["relative_change"] for lv in ens.integration.levels[1:]])
    assert all(lv["events"] == 0 for lv in ens.integration.levels)
    assert np.all(np.diff(np.log2(changes)) < -3.0), changes


# ---------------------------------------------------------------- bits


def test_a_realization_alone_has_the_bits_it_has_in_an_ensemble(sled):
    prof = rough(realizations=3, seed=5)
    ens, _ = simulate(sled, prof, velocity=V, duration=0.01, integrator=DEFAULT, threads=2)
    alone, _ = ride(sled, prof, realization=1, velocity=V, duration=0.01, integrator=DEFAULT, history_every=1)
    for name in ("peak", "peak_acc", "impacts", "contact_fraction", "status"):
        np.testing.assert_array_equal(getattr(alone, name)[0], getattr(ens, name)[1], err_msg=name)
    assert alone.integration.realizations[0] == ens.integration.realizations[1]


def test_a_study_chunk_rides_converged_with_the_bits_of_each_realization():
    case = dict(CASE, integrator={"method": "converged"})
    chunk = run_chunk(case, Chunk(0, 0, 3, 0), ENTROPY)
    alone = run_chunk(case, Chunk(0, 1, 1, 0), ENTROPY)
    for name in ("peak_force", "peak_lateral_force", "peak_time", "peak_accelerations", "strain_energy"):
        np.testing.assert_array_equal(alone.arrays[name][0], chunk.arrays[name][1], err_msg=name)
    sledyne = run_chunk(CASE, Chunk(0, 1, 1, 0), ENTROPY)
    assert not np.array_equal(alone.arrays["peak_force"], sledyne.arrays["peak_force"])  # it is another integrator


# ---------------------------------------------------------------- the spec and the CLI


def _spec(tmp_path, **integrator) -> dict:
    return dict(one_spec(tmp_path, frame()), formulation="complete", integrator={"method": "converged", **integrator})


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": 1.5}, "tolerance"),
        ({"max_refinements": 11}, "max_refinements"),
        ({"min_refinements": -1}, "min_refinements"),
        ({"steps_per_station": 0.0}, "steps_per_station"),
        ({"halvings": 3}, "halvings"),
    ],
)
def test_the_spec_refuses_bad_converged_options_naming_the_field(tmp_path, options, field):
    with pytest.raises(ValueError, match=rf"integrator\.converged\.{field}"):
        RideSpec.model_validate(_spec(tmp_path, **options))


def test_sledyne_ride_prints_the_levels_and_the_error_estimate(tmp_path, capsys):
    spec = RideSpec.model_validate(_spec(tmp_path, tolerance=0.01, steps_per_station=25.0))  # h·|λ| ≤ 0.89
    assert spec.resolved_formulation == "complete" and spec.integrator.method == "converged"
    path = tmp_path / "ride.yaml"
    path.write_text(yaml.safe_dump(_spec(tmp_path, tolerance=0.01, steps_per_station=25.0)))
    assert cli_main(["ride", str(path)]) == 0
    text = capsys.readouterr().out
    assert "integrator converged:" in text and "error estimate" in text and "Δ resultant" in text
    assert cli_main(["ride", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["integrator"]
    assert report["method"] == "converged" and report["tolerance"] == 0.01
    assert report["converged"] and report["error_estimate"] < 0.01
    assert report["levels"][-1]["relative_change"] == report["error_estimate"]
    assert set(report["levels"][0]["peak_forces"]) == {"vertical", "lateral", "resultant"}
