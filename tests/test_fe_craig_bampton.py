"""The Craig–Bampton reduction at the slippers against the full FE model it came from.

The reference is the full bundled deck with grounded CELAS springs at the slipper DOFs, solved by
the FE modal solver: the reduced model with the same springs on its boundary coordinates must give
every sprung frequency below 250 Hz within 0.1 % with 20 fixed-interface modes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from solver.fe.assembly import assemble
from solver.fe.craig_bampton import BoundaryDof, mass_centre, reduce_at_slippers, slipper_boundary
from solver.fe.errors import ModelError
from solver.fe.io import load_model
from solver.fe.modal import solve_modes
from solver.fe.model import Bar, BarProperty, ConcentratedMass, CoordSystem, Grid, Material, Spring, StructuralModel

DECK = Path(__file__).resolve().parents[1] / "examples" / "mx_forebody_a.bdf"
SLIPPERS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}
K_SLIPPER = 9.6e5  # lbf/in, the thesis baseline


@pytest.fixture(scope="module")
def sled():
    return load_model(DECK)


def _sprung_frequencies(cb, k: float) -> np.ndarray:
    K = cb.stiffness.copy()
    K[np.arange(cb.n_boundary), np.arange(cb.n_boundary)] += k
    lam = sla.eigh(K, cb.mass, eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)


def _full_sprung_frequencies(sled, boundary, k: float, count: int) -> np.ndarray:
    """The full deck, slipper holds of its SPC removed, on grounded springs (CELAS2)."""
    springs = [Spring(id=90000 + i, k=k, g1=b.grid, c1=b.component) for i, b in enumerate(boundary)]
    spcs = {sid: [e for e in entries if e.grid not in SLIPPERS.values()] for sid, entries in sled.spc_sets.items()}
    sprung = sled.model_copy(update={"springs": [*sled.springs, *springs], "spc_sets": spcs})
    return solve_modes(sprung, count).frequencies_hz


def test_sprung_frequencies_match_the_full_model_within_a_tenth_of_a_percent(sled):
    boundary = slipper_boundary(SLIPPERS, "32")  # vertical and lateral at every slipper
    full = _full_sprung_frequencies(sled, boundary, K_SLIPPER, 16)
    elastic = np.flatnonzero((full > 1.0) & (full < 250.0))  # the fore-aft rigid motion is free in both
    assert elastic.size >= 8
    reduced = _sprung_frequencies(reduce_at_slippers(sled, boundary, 20), K_SLIPPER)
    error = np.abs(reduced[elastic] / full[elastic] - 1.0)
    assert error.max() < 1e-3, dict(zip(full[elastic].round(2), error.round(6), strict=True))
    # The check has teeth: with 6 fixed-interface modes the same model is far off.
    coarse = _sprung_frequencies(reduce_at_slippers(sled, boundary, 6), K_SLIPPER)
    assert np.abs(coarse[elastic] / full[elastic] - 1.0).max() > 1e-2


def test_the_basis_is_stiffness_orthogonal_and_the_modes_mass_normalized(sled):
    cb = reduce_at_slippers(sled, slipper_boundary(SLIPPERS, "32"), 12)
    nb = cb.n_boundary
    K, M = cb.stiffness, cb.mass
    scale = np.abs(K).max()
    assert np.abs(K[:nb, nb:]).max() < 1e-9 * scale  # Ψᵀ K Φ = 0: Ψ is in static equilibrium inside
    omega2 = (2 * np.pi * cb.frequencies_hz) ** 2
    np.testing.assert_allclose(np.diag(K)[nb:], omega2, rtol=1e-8, atol=1e-6 * scale)
    np.testing.assert_allclose(M[nb:, nb:], np.eye(cb.n_modes), atol=1e-9)
    assert cb.rigid_motions == ("x",)  # fore-aft: slippers do not restrain x
    x_motion = cb.basis.reshape(-1, 6, cb.basis.shape[1])[:, 0, nb]
    np.testing.assert_allclose(x_motion, x_motion[0], rtol=1e-8)


def test_a_statically_determinate_boundary_gives_rigid_constraint_modes(sled):
    """z at three slippers: the three constraint modes are rigid motions (heave, pitch, roll), with
    no strain energy; z at all four is redundant and one combination (the twist) is elastic."""
    three = (BoundaryDof("F1", 61, 3), BoundaryDof("F2", 63, 3), BoundaryDof("A1", 11, 3))
    cb3 = reduce_at_slippers(sled, three, 6, use_case_spc=False)  # the deck's SPC holds all four slippers
    K4 = reduce_at_slippers(sled, slipper_boundary(SLIPPERS, "3"), 6).stiffness[:4, :4]
    assert cb3.rigid_motions == ("x", "y", "rz")  # fore-aft, sway and yaw are free, named apart
    R = cb3.basis[:, 3:6].reshape(-1, 6, 3)
    np.testing.assert_allclose(R[:, 1, 1], R[0, 1, 1], rtol=1e-9)  # every grid moves alike in y
    assert np.abs(R[:, [0, 2], 1]).max() < 1e-9 * np.abs(R[:, 1, 1]).max()  # sway is pure y translation
    stiff = np.abs(cb3.stiffness).max()
    assert np.abs(cb3.stiffness[:3, :3]).max() < 1e-9 * stiff
    eig4 = np.linalg.eigvalsh(K4)
    assert np.all(np.abs(eig4[:3]) < 1e-9 * eig4[3])
    assert eig4[3] > 0
    twist = np.linalg.eigh(K4)[1][:, 3]
    np.testing.assert_allclose(np.abs(twist), 0.5, rtol=1e-6)  # F1, F2, A1, A2 up and down alternately


def test_bad_boundaries_are_named(sled):
    with pytest.raises(ModelError, match="grid 999 is not in the model"):
        reduce_at_slippers(sled, (BoundaryDof("F1", 999, 3),), 4)
    with pytest.raises(ModelError, match="twice"):
        reduce_at_slippers(sled, (BoundaryDof("F1", 61, 3), BoundaryDof("F2", 61, 3)), 4)


# ---------------------------------------------------------------- the centre of mass

OFFSET_CORD = CoordSystem(id=7, origin=(5.0, -3.0, 2.0), axes=((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)))


def offset_ladder() -> StructuralModel:
    """A ladder (x 0-120 in, y ±15 in) whose CONM2s sit off their grids: offsets in basic, in a
    rotated system (cid 7) and as absolute positions (cid −1); one grid displaces in system 7; the
    bars carry mass of their own (ρA)."""
    stations, half = (0.0, 60.0, 120.0), 15.0
    grids = [Grid(id=1 + i + 3 * s, xyz=(x, (2 * s - 1) * half, 0.0), cd=7 if i + 3 * s == 4 else 0)
             for s in (0, 1) for i, x in enumerate(stations)]  # fmt: skip
    bars = [(1, 2), (2, 3), (4, 5), (6, 5), (1, 4), (2, 5), (3, 6)]  # grid 5 (CD 7) never end A: v is basic
    masses = [
        ConcentratedMass(id=1, grid=1, mass=0.8, offset=(4.0, 1.0, 18.0)),
        ConcentratedMass(id=2, grid=2, mass=1.5, offset=(-6.0, 2.0, 25.0), inertia=(40.0, 0.0, 55.0, 0.0, 0.0, 30.0)),
        ConcentratedMass(id=3, grid=3, mass=0.3, cid=7, offset=(3.0, 12.0, -2.0)),  # basic (−2, 3, 12)
        ConcentratedMass(id=4, grid=4, mass=0.9, offset=(0.0, -4.0, 9.0)),
        ConcentratedMass(id=5, grid=5, mass=1.1, cid=-1, offset=(70.0, 10.0, 30.0)),  # the cg itself, in basic
        ConcentratedMass(id=6, grid=6, mass=0.4),
    ]
    return StructuralModel(
        units="in-lbf-s",
        grids=grids,
        coords=[OFFSET_CORD],
        materials=[Material(id=1, E=1.0e7, G=3.8e6, rho=2.5e-4)],
        bar_properties=[BarProperty(id=1, mid=1, A=4.0, I1=30.0, I2=30.0, J=20.0)],
        bars=[Bar(id=j + 1, pid=1, grids=g, v=(0.0, 0.0, 1.0)) for j, g in enumerate(bars)],
        masses=masses,
    )


def closed_form_centre(model: StructuralModel) -> tuple[float, np.ndarray]:
    """Σ m p / Σ m: each CONM2 at its grid plus its offset (in basic), each bar's ρAL at its middle."""
    points = []
    for c in model.masses:
        grid = model.xyz[model.grid_index[c.grid]]
        if c.cid == -1:
            p = np.asarray(c.offset)
        else:
            axes = np.asarray(OFFSET_CORD.axes) if c.cid == 7 else np.eye(3)
            p = grid + np.asarray(c.offset) @ axes
        points.append((c.mass, p))
    rho_a = model.materials[0].rho * model.bar_properties[0].A
    for b in model.bars:
        a, z = (model.xyz[model.grid_index[g]] for g in b.grids)
        points.append((rho_a * np.linalg.norm(z - a), 0.5 * (a + z)))
    m = sum(w for w, _ in points)
    return m, sum(w * p for w, p in points) / m


@pytest.mark.parametrize("lumped", [True, False], ids=["lumped", "coupled"])
def test_the_centre_of_mass_comes_from_the_mass_matrix_with_its_offsets(lumped):
    model = offset_ladder()
    system = assemble(model, lumped_mass=lumped)
    _, expected = closed_form_centre(model)
    assert expected[2] > 10.0  # the masses are well above the grids' plane z = 0
    np.testing.assert_allclose(mass_centre(model, system), expected, rtol=1e-12, atol=1e-12 * 120.0)
    # the lumped translational masses at the grids (the former centre) miss the offsets entirely
    m = system.mass_diagonal_basic.reshape(-1, 6)[:, 0]
    grids_only = (m[:, None] * model.xyz).sum(axis=0) / m.sum()
    assert grids_only[2] == 0.0 and np.abs(grids_only[:2] - expected[:2]).min() > 0.5


def test_without_offsets_the_centre_is_that_of_the_lumped_masses(sled):
    """The bundled deck (element mass only): the mass matrix's centre is the lumped masses' one."""
    system = assemble(sled)
    m = system.mass_diagonal_basic.reshape(-1, 6)[:, 0]
    lumped = (m[:, None] * sled.xyz).sum(axis=0) / m.sum()
    np.testing.assert_allclose(mass_centre(sled, system), lumped, rtol=1e-14, atol=1e-14 * 200.0)


def test_rotations_about_the_cg_carry_no_momentum_in_the_reduced_model():
    """Reduced at z of the four corner grids: the rigid coordinates' rotations about the centre are
    mass-orthogonal to the translations (the cg's definition), and their masses are the closed form's."""
    model = offset_ladder()
    cb = reduce_at_slippers(model, slipper_boundary({"F1": 3, "F2": 6, "A1": 1, "A2": 4}, "3"), 6)
    R = cb.rigid_coordinates
    G = R.T @ cb.mass @ R
    m, _ = closed_form_centre(model)
    np.testing.assert_allclose(np.diag(G)[:3], m, rtol=1e-12)
    assert np.abs(G[:3, 3:]).max() < 1e-12 * m * 120.0
