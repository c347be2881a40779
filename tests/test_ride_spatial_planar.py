"""The complete (3-D) ride against the planar thesis ride: equal where they must be, and apart by
exactly the eq. (10) term the complete one adds (docs/design.md §5, §12; docs/ride-3d.md).

The sled is a flat ladder frame in the slipper plane z = 0 — two longitudinals and eleven
cross-members, tapering CONM2 point masses (heavier aft, so bounce and pitch couple), stiff in
its own plane — on four vertical slippers at two stations, left and right alike.

- **In the slipper plane** the formulations are the same equations. The planar modes are held in
  T1–T3 at the slippers and the complete one's fixed-interface modes in T3 only, but a flat frame's
  out-of-plane modes have no T1/T2 there, so the retained vertical modes are the same (checked);
  its in-plane modes have no vertical motion and couple to nothing. With lumped translational mass
  the full mass matrix TᵀMT on bounce, pitch and those modes *is* eq. (10). The symmetric (z, θ)
  block of the complete system is therefore the planar system in other coordinates
  (u_b = z + ℓθ at the slippers, twist and roll apart), whatever the truncation: every planar
  coupled root (frequency and damping ratio) is a complete root to 10⁻¹⁰, with 8 modes that are
  themselves up to several % off the full model; rides over rough rails with the gap give the
  same peaks, times and impacts. What the complete one adds here is antisymmetric — roll and the
  four-slipper twist, which the planar model keeps as uncoupled pinned modes.
- **Against the full FE model** on grounded CELAS springs (the FE modal solver, no reduction): with
  every fixed-interface mode of the out-of-plane motion retained (18) the reduction is exact, and
  the complete formulation gives every sprung frequency, the planar one exactly the symmetric ones.
- **One spec** in both formulations (``prepare_ride``): the same Appendix A dashpots and roots; with
  the masses raised, each formulation's dashpots are eqs. (20)-(23) with its own pitch inertia (below),
  the cg the mass matrix's (CONM2 offsets included).
- **Mass above the slipper plane** (the same masses as CONM2s offset upward, a near-rigid frame):
  a rigid pitch moves a point at height z fore-aft by (z − z_cg)θ about the cg, which eq. (10)
  leaves out. The downtrack motion is prescribed and the slippers have no fore-aft stiffness, so the
  complete formulation pitches about the cg (its constraint modes are M-orthogonal to the fore-aft
  rigid motion), with I = Σm[(x − x_cg)² + (z − z_cg)²], the planar one with Σm(x − x_cg)². The 2×2
  rigid (bounce, pitch) eigenproblem written here with each inertia predicts each formulation to
  10⁻⁸ (Richardson-extrapolated in the frame's 1/E, as in ``test_ride_spatial_system``); the pitch
  inertia about the slipper line, Σm[(x − x_cg)² + z²], predicts neither. Masses all at one height
  leave Σm(z − z_cg)² = 0: then the rigid formulations agree although the mass is above the plane.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from solver.fe.modal import solve_modes
from solver.fe.modal_model import build_modal_model
from solver.fe.model import Bar, BarProperty, ConcentratedMass, Grid, Material, Spring, StructuralModel
from solver.rail.profile import RailProfile
from solver.ride.damping import appendix_a
from solver.ride.driver import ride as planar_ride
from solver.ride.equations import build_system
from solver.ride.formulation import prepare_ride
from solver.ride.kernel import W_STATE, W_TOTAL
from solver.ride.spatial.linearized import linearize
from solver.ride.spatial.ride import ride as complete_ride
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system

STATIONS = np.linspace(0.0, 200.0, 11)  # in, the frame's grid stations
HALF_GAUGE = 20.0  # in
MASSES = 0.3 * np.linspace(1.0, 0.4, 11)  # lbf·s²/in at each station, each side (heavier aft)
SLIPPERS = {"F1": 9, "F2": 20, "A1": 2, "A2": 13}  # stations 160 (forward) and 20 (aft); F1, A1 right (y < 0)
K_SLIPPER = 9.6e5  # lbf/in, the thesis baseline
MODULUS = 1.0e7  # psi: the first elastic mode near 43 Hz, the sled's bounce and pitch near 100-130 Hz
OUT_OF_PLANE_MODES = 18  # 22 grids' vertical masses less the 4 held: every fixed-interface mode of z


def frame(modulus: float = MODULUS, heights=None) -> StructuralModel:
    """The ladder frame; ``heights``: each station's CONM2 offset above the slipper plane."""
    n = len(STATIONS)
    gid = lambda i, side: 1 + i + n * side  # noqa: E731  side 0 right (y < 0), 1 left
    offsets = np.zeros(n) if heights is None else np.asarray(heights, float)
    grids, masses, bars = [], [], []
    for side, y in ((0, -HALF_GAUGE), (1, HALF_GAUGE)):
        for i, x in enumerate(STATIONS):
            grids.append(Grid(id=gid(i, side), xyz=(float(x), y, 0.0)))
            masses.append(ConcentratedMass(id=gid(i, side), grid=gid(i, side), mass=float(MASSES[i]),
                                           offset=(0.0, 0.0, float(offsets[i]))))  # fmt: skip
        bars += [(gid(i, side), gid(i + 1, side)) for i in range(n - 1)]
    bars += [(gid(i, 0), gid(i, 1)) for i in range(n)]
    return StructuralModel(
        units="in-lbf-s",
        grids=grids,
        materials=[Material(id=1, E=modulus, G=0.38 * modulus, rho=0.0)],
        # I1 bends out of the plane (v = z), I2 in it: in-plane modes stay above 800 Hz
        bar_properties=[BarProperty(id=1, mid=1, A=2000.0, I1=400.0, I2=1.0e6, J=300.0)],
        bars=[Bar(id=j + 1, pid=1, grids=g, v=(0.0, 0.0, 1.0)) for j, g in enumerate(bars)],
        masses=masses,
    )


def complete(model, n_modes, gap=0.0, damping=0.0, modal_damping=0.0):
    laws = [
        SlipperLaw(name, grid, K_SLIPPER, gap, damping, rail=RIGHT_RAIL if name.endswith("1") else LEFT_RAIL)
        for name, grid in SLIPPERS.items()
    ]
    return build_spatial_system(model, laws, n_modes=n_modes, modal_damping=modal_damping)


def planar(model, n_modes, gap=0.0, damping=0.0, modal_damping=0.0, gravity=False):
    modal, _ = build_modal_model(model, SLIPPERS, n_modes)
    return build_system(
        modal,
        slipper_stiffness=dict.fromkeys(SLIPPERS, K_SLIPPER),
        slipper_gap=dict.fromkeys(SLIPPERS, gap),
        slipper_damping=dict.fromkeys(SLIPPERS, damping),
        modal_damping=modal_damping,
        gravity=gravity,
        gravity_on_modes=gravity,  # the complete formulation's weight is the FE gravity vector on every mode
    )


def complete_roots(system) -> tuple[np.ndarray, list[str]]:
    """(frequency_hz, damping ratio) of every oscillatory root of the linearized ride, and its kind."""
    modes = [m for m in linearize(system).modes if m.frequency_hz > 0]
    return np.array([(m.frequency_hz, m.damping_ratio or 0.0) for m in modes]), [m.kind for m in modes]


def planar_roots(system, modes=None) -> np.ndarray:
    """(frequency_hz, damping ratio) of the planar all-contact roots, lowest first: of the whole
    system, or of (z, θ) and the modes ``modes`` (0-based) alone."""
    keep = np.arange(system.n_dof) if modes is None else np.concatenate([[0, 1], 2 + np.asarray(modes, int)])
    K, C = system.contact_stiffness()
    M = system.mass_matrix
    sub = np.ix_(keep, keep)
    n = len(keep)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M[sub], K[sub]), -np.linalg.solve(M[sub], C[sub])]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return np.column_stack([np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)])


def coupled_modes(system) -> np.ndarray:
    """The planar modes eq. (10) couples to bounce and pitch (the others are antisymmetric: Σmφ = Σmℓφ = 0)."""
    B = np.abs(system.coupling)
    return np.flatnonzero(B.max(axis=0) > 1e-9 * B.max())


def nearest(values: np.ndarray, targets: np.ndarray) -> np.ndarray:
    return np.array([values[np.argmin(np.abs(values - t))] for t in targets])


# ---------------------------------------------------------------- in the slipper plane


def test_in_the_slipper_plane_the_planar_system_is_the_complete_ones_symmetric_part():
    model = frame()
    cs = complete(model, 8, damping=100.0, modal_damping=0.02)
    ps = planar(model, 8, damping=100.0, modal_damping=0.02)
    # the same retained modes: held T1-T3 (planar) or T3 (complete), a flat frame's vertical modes agree
    np.testing.assert_allclose(cs.elastic_frequencies_hz, ps.omega / (2 * np.pi), rtol=1e-10)
    sym = coupled_modes(ps)
    anti = np.setdiff1d(np.arange(ps.n_modes), sym)
    assert len(sym) == 4 and len(anti) == 4
    full_c, kinds = complete_roots(cs)
    expected = planar_roots(ps, sym)  # bounce, pitch and the symmetric modes: eq. (33) coupled
    assert len(full_c) == 4 + 8  # the four slipper coordinates (bounce, pitch, roll, twist) and the modes
    matched = np.array([np.argmin(np.abs(full_c[:, 0] - f)) for f in expected[:, 0]])
    np.testing.assert_allclose(full_c[matched, 0], expected[:, 0], rtol=1e-10)
    np.testing.assert_allclose(full_c[matched, 1], expected[:, 1], rtol=1e-10)
    assert sorted(kinds[i] for i in matched) == ["bounce"] + ["elastic"] * 4 + ["pitch"]
    # the planar model's other roots are its antisymmetric pinned modes, uncoupled, exactly
    everything = planar_roots(ps)
    pinned = np.column_stack([ps.omega[anti] / (2 * np.pi), ps.modal_damping[anti]])
    both = np.concatenate([expected, pinned])
    np.testing.assert_allclose(everything, both[np.argsort(both[:, 0])], rtol=1e-9)
    # the complete ride puts roll and twist in their place: none of its other roots is planar
    others = np.setdiff1d(np.arange(len(full_c)), matched)
    assert "roll" in {kinds[i] for i in others}
    assert np.min(np.abs(nearest(everything[:, 0], full_c[others, 0]) / full_c[others, 0] - 1)) > 1e-3


def sprung_full_model(model) -> tuple[np.ndarray, np.ndarray]:
    """The full frame on grounded CELAS2 springs at the slippers' T3 (no reduction): the out-of-plane
    sprung frequencies, and which are symmetric left/right (z alike on both longitudinals)."""
    springs = [Spring(id=900 + i, k=K_SLIPPER, g1=g, c1=3) for i, g in enumerate(SLIPPERS.values())]
    full = solve_modes(model.model_copy(update={"springs": springs}), 2 * len(STATIONS) + 3)
    z = full.shapes.reshape(-1, 6, full.n_modes)[:, 2, :]
    scale = np.abs(full.shapes).max(axis=0)
    vertical = np.abs(z).max(axis=0) > 1e-8 * scale  # the three in-plane rigid motions have none
    right, left = z[: len(STATIONS)], z[len(STATIONS) :]
    symmetric = np.abs(right - left).max(axis=0) < 1e-8 * scale
    return full.frequencies_hz[vertical], symmetric[vertical]


def test_with_every_vertical_mode_both_are_the_full_fe_model_and_with_fewer_equally_off():
    model = frame()
    full, symmetric = sprung_full_model(model)
    assert len(full) == 22 and symmetric.sum() == 11
    cs, ps = complete(model, OUT_OF_PLANE_MODES), planar(model, OUT_OF_PLANE_MODES)
    f_complete = complete_roots(cs)[0][:, 0]
    np.testing.assert_allclose(f_complete, full, rtol=1e-10)  # every out-of-plane sprung mode
    f_planar = planar_roots(ps, coupled_modes(ps))[:, 0]
    np.testing.assert_allclose(f_planar, full[symmetric], rtol=1e-10)  # the symmetric ones
    # the antisymmetric ones (roll, twist) are not in the planar spectrum at all
    everything = planar_roots(ps)[:, 0]
    assert np.min(np.abs(nearest(everything, full[~symmetric]) / full[~symmetric] - 1)) > 1e-3
    # with 8 modes each reduction is several % off the full model on its symmetric sprung roots
    # below 500 Hz, where the first test finds the two equal to 10⁻¹⁰: that is not convergence
    low = full[symmetric][:6]
    few = planar(model, 8)
    coarse = planar_roots(few, coupled_modes(few))[:, 0]
    assert np.abs(coarse / low - 1).max() > 2e-2


def rough_rails(length: float, spacing: float = 2.0, rms: float = 0.03) -> RailProfile:
    """The same rough height on both rails (a seeded random sequence), straight sideways."""
    heights = rms * np.random.default_rng(14).standard_normal(round(length / spacing) + 1)
    return RailProfile("measured", spacing, np.array([[heights, heights]]), ("right", "left"))


def test_rides_on_rough_rails_with_the_gap_have_the_same_forces(monkeypatch):
    """The thesis's gap (1/8 in), dashpots, the weight (on the modes too: ``gravity_on_modes``, as
    the complete formulation's FE gravity vector always is), a static start, 0.12 s at 2000 in/s over
    rough rails: the same contact states at every step, impacts, peaks and times, and the same slipper
    forces throughout. The two integrate the same equations in other coordinates, so they differ by
    round-off (10⁻¹⁰ lbf at the start), which contact switching amplifies about tenfold every 30 ms
    here (docs/ride.md: the ride is chaotic): 3·10⁻¹² of the largest peak at 0.12 s, 4·10⁻⁹ at 0.2 s.
    Hence a short ride and 10⁻¹⁰."""
    monkeypatch.setattr("solver.ride.spatial.integrator.KERNEL", "generic")  # compiled once, cached for any sled
    model = frame()
    v, duration = 2000.0, 0.12
    profile = rough_rails(v * duration + 200.0)
    run = dict(velocity=v, duration=duration, initial="static", history_every=1)
    flat = planar_ride(planar(model, 8, 0.125, 150.0, 0.02, gravity=True), profile, **run)
    ens, hist = complete_ride(complete(model, 8, 0.125, 150.0, 0.02), profile, gravity=True, **run)
    names = list(SLIPPERS)
    assert ens.slipper_names == names
    peak = np.array([flat.peaks[n].force for n in names])
    np.testing.assert_allclose(ens.peak_force("vertical")[0], peak, rtol=1e-10)
    np.testing.assert_array_equal(ens.peak_time("vertical")[0], [flat.peaks[n].time for n in names])
    np.testing.assert_array_equal(ens.impacts[0], [flat.impacts[n] for n in names])
    assert min(flat.impacts.values()) >= 5  # the rails do knock the slippers about
    np.testing.assert_array_equal(hist.contacts[:, :, W_STATE], flat.history.state)
    total = hist.contacts[:, :, W_TOTAL]  # positive up on the sled in both
    assert total.shape == flat.history.total.shape
    assert np.abs(total - flat.history.total).max() < 1e-10 * peak.max()


# ---------------------------------------------------------------- mass above the slipper plane

HEIGHTS = {"rising": np.linspace(0.0, 30.0, len(STATIONS)), "level": np.full(len(STATIONS), 25.0)}  # in
STIFF = 1.0e11  # psi: the frame's compliance lowers bounce and pitch by ~10⁻⁴ (extrapolated away)


def rigid_limit(heights) -> tuple[np.ndarray, np.ndarray]:
    """(complete, planar) bounce and pitch frequencies of the frame of modulus E, 2E and 4E,
    Richardson-extrapolated to rigid (f∞ = (8 f(4E) − 6 f(2E) + f(E)) / 3, in powers of 1/E)."""
    complete_hz, planar_hz = [], []
    for e in (STIFF, 2 * STIFF, 4 * STIFF):
        model = frame(e, heights)
        rigid = [m for m in linearize(complete(model, 3)).modes if m.kind in ("bounce", "pitch")]
        assert [m.kind for m in rigid] == ["bounce", "pitch"]
        complete_hz.append([m.frequency_hz for m in rigid])
        ps = planar(model, 6)
        planar_hz.append(planar_roots(ps, coupled_modes(ps))[:2, 0])
    richardson = lambda f: (8 * f[2] - 6 * f[1] + f[0]) / 3  # noqa: E731
    return richardson(np.array(complete_hz)), richardson(np.array(planar_hz))


def rigid_sled_hz(inertia: float) -> np.ndarray:
    """Bounce and pitch of a rigid body of the frame's mass and pitch ``inertia`` about its cg on the four
    slipper springs: K = Σk (1, ℓ)ᵀ(1, ℓ), M = diag(m, I), ℓ = x_s − x_cg (the 2×2 of eqs. 10 and 13)."""
    m = 2 * MASSES.sum()
    stations = STATIONS[[(g - 1) % len(STATIONS) for g in SLIPPERS.values()]]  # the slipper grids' x
    lever = stations - 2 * (MASSES * STATIONS).sum() / m
    K = K_SLIPPER * np.array([[4.0, lever.sum()], [lever.sum(), (lever**2).sum()]])
    return np.sqrt(sla.eigh(K, np.diag([m, inertia]), eigvals_only=True)) / (2 * np.pi)


@pytest.mark.parametrize("shape", list(HEIGHTS))
def test_mass_above_the_slipper_plane_changes_pitch_by_the_fore_aft_inertia_alone(shape):
    heights = HEIGHTS[shape]
    m = 2 * MASSES.sum()
    x_cg, z_cg = 2 * (MASSES * STATIONS).sum() / m, 2 * (MASSES * heights).sum() / m
    vertical = 2 * (MASSES * (STATIONS - x_cg) ** 2).sum()  # eq. (10)'s I: points move vertically only
    fore_aft = 2 * (MASSES * (heights - z_cg) ** 2).sum()  # what rigid pitch about the cg adds
    about_slipper_line = vertical + 2 * (MASSES * heights**2).sum()
    complete_hz, planar_hz = rigid_limit(heights)
    np.testing.assert_allclose(complete_hz, rigid_sled_hz(vertical + fore_aft), rtol=1e-8)
    np.testing.assert_allclose(planar_hz, rigid_sled_hz(vertical), rtol=1e-8)
    # pitch about the slipper line (as if the slippers held the sled fore-aft) predicts neither
    assert np.abs(complete_hz / rigid_sled_hz(about_slipper_line) - 1).max() > 1e-2
    assert np.abs(planar_hz / rigid_sled_hz(about_slipper_line) - 1).max() > 1e-2
    if shape == "rising":  # the term matters: 2.2 % of the inertia, 1 % of the pitch frequency
        assert fore_aft > 0.02 * vertical
        assert np.abs(complete_hz / planar_hz - 1).max() > 5e-3
    else:  # all the mass at one height: nothing moves fore-aft about the cg, and the two agree
        assert fore_aft < 1e-12 * vertical


def one_spec(tmp_path, model) -> dict:
    """A spec of ``model`` with Appendix A dashpots (ξ = 0.03 in bounce and pitch, the defaults), 8 modes."""
    (tmp_path / "frame.json").write_text(model.model_dump_json())
    return {
        "model": "frame.json",
        "modes": 8,
        "slippers": {"grids": SLIPPERS, "stiffness": K_SLIPPER, "gap": 0.125},
        "velocity": 2000.0,
        "duration": 0.01,
        "profile": {"kind": "psd", "fra_class": 6, "seed": 14},
    }


def appendix_a_dashpot(inertia: float) -> float:
    """Eqs. (20)-(23) for the frame: every slipper's c_s (k and ℓ alike fore and aft, so one value)."""
    m = 2 * MASSES.sum()
    x_cg = 2 * (MASSES * STATIONS).sum() / m
    x = {n: STATIONS[(g - 1) % len(STATIONS)] for n, g in SLIPPERS.items()}
    coef = appendix_a(mass=m, inertia=inertia, k_forward=K_SLIPPER, k_aft=K_SLIPPER,
                      lever_forward=x["F1"] - x_cg, lever_aft=x_cg - x["A1"])  # fmt: skip
    assert coef.forward == coef.aft
    return coef.forward


def dashpots(tmp_path, model) -> tuple[dict, dict, object, object]:
    spec = one_spec(tmp_path, model)
    flat = prepare_ride({**spec, "formulation": "thesis"}, tmp_path).system
    full = prepare_ride({**spec, "formulation": "complete"}, tmp_path).system
    return {s.name: s.damping for s in flat.slippers}, {c.slipper: c.damping for c in full.contacts}, flat, full


def test_the_same_spec_in_both_formulations(tmp_path):
    """One spec in the slipper plane, ``formulation: thesis`` and ``complete`` (Appendix A dashpots,
    8 modes): the same dashpots (the complete one's from the reduced sled's rigid mass and pitch
    inertia, the planar one's from eq. (10)), eqs. (20)-(23) with Σm(x − x_cg)², and the planar
    roots among the complete ones (what ``sledyne system`` prints)."""
    c_planar, c_complete, flat, full = dashpots(tmp_path, frame())
    np.testing.assert_allclose([c_complete[n] for n in SLIPPERS], [c_planar[n] for n in SLIPPERS], rtol=1e-12)
    vertical = 2 * (MASSES * (STATIONS - 2 * (MASSES * STATIONS).sum() / (2 * MASSES.sum())) ** 2).sum()
    np.testing.assert_allclose(list(c_planar.values()), appendix_a_dashpot(vertical), rtol=1e-12)
    roots = complete_roots(full)[0]
    expected = planar_roots(flat, coupled_modes(flat))
    matched = [np.argmin(np.abs(roots[:, 0] - f)) for f in expected[:, 0]]
    np.testing.assert_allclose(roots[matched], expected, rtol=1e-10)  # frequencies and damping ratios


@pytest.mark.parametrize("shape", list(HEIGHTS))
def test_appendix_a_on_raised_masses_uses_each_formulations_pitch_inertia(tmp_path, shape):
    """The same spec with the masses raised (the frame as it is, E = 10⁷ psi: a rigid pitch's
    inertia does not depend on the frame's stiffness): the thesis dashpots are eqs. (20)-(23) with
    eq. (10)'s Σm(x − x_cg)², the complete ones with the inertia of the pitch the complete ride has,
    about the cg with fore-aft prescribed, Σm[(x − x_cg)² + (z − z_cg)²]. The cg is the mass matrix's,
    CONM2 offsets included: about the slipper line (the grids' lumped-mass centre, z = 0), as before
    the fix, the rising sled's inertia was 18221.19 for 17507.54 and c 84.548 for 83.760 lbf·s/in."""
    heights = HEIGHTS[shape]
    m = 2 * MASSES.sum()
    x_cg, z_cg = 2 * (MASSES * STATIONS).sum() / m, 2 * (MASSES * heights).sum() / m
    vertical = 2 * (MASSES * (STATIONS - x_cg) ** 2).sum()
    about_cg = vertical + 2 * (MASSES * (heights - z_cg) ** 2).sum()
    about_slipper_line = vertical + 2 * (MASSES * heights**2).sum()
    c_planar, c_complete, _, _ = dashpots(tmp_path, frame(MODULUS, heights))
    np.testing.assert_allclose(list(c_planar.values()), appendix_a_dashpot(vertical), rtol=1e-12)
    np.testing.assert_allclose(list(c_complete.values()), appendix_a_dashpot(about_cg), rtol=1e-12)
    wrong = appendix_a_dashpot(about_slipper_line)
    assert abs(wrong / appendix_a_dashpot(about_cg) - 1) > 5e-3  # the test tells the two apart
    if shape == "rising":
        np.testing.assert_allclose([about_slipper_line, about_cg], [18221.185714285714, 17507.537142857143], rtol=1e-12)
        np.testing.assert_allclose([wrong, c_complete["F1"]], [84.548, 83.760], atol=5e-4)
    else:  # all at one height: the complete ride pitches as the thesis's
        np.testing.assert_allclose(list(c_complete.values()), list(c_planar.values()), rtol=1e-12)


@pytest.mark.parametrize("modulus", [MODULUS, 1e12, 1e14])
def test_free_sway_and_yaw_stay_free_on_a_stiff_frame(modulus):
    """No slipper is lateral, so sway and yaw are free: at 0 Hz, named so, whatever the frame's
    stiffness. Their ω² in TᵀKT is round-off of the in-plane stiffness (I2 = 2500 I1), which no
    retained mode carries: 2·10⁻¹² to 2·10⁻¹¹ of the largest root, which the former test
    (ω² ≤ 10⁻¹² of it) took for sway and yaw roots at 0.0003 Hz (E = 10⁷) up to 0.5-0.8 Hz (10¹⁴)."""
    model = frame(modulus, HEIGHTS["rising"])
    modes = linearize(complete(model, 3)).modes
    free = [m for m in modes if m.frequency_hz == 0.0]
    assert [m.kind for m in free] == ["sway", "yaw"]
    assert all(m.damping_ratio is None for m in free)
    assert min(m.frequency_hz for m in modes[2:]) > 30.0  # the lowest sprung root: 38.8 Hz (E = 10⁷) or bounce
