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

from solver.fe.craig_bampton import BoundaryDof, reduce_at_slippers, slipper_boundary
from solver.fe.errors import ModelError
from solver.fe.io import load_model
from solver.fe.modal import solve_modes
from solver.fe.model import Spring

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
