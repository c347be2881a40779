"""Beams and rods against Euler-Bernoulli and bar-wave closed forms (tolerance 0.5 %, issue #2)."""

import numpy as np
import pytest
from fe_models import E_AL, RHO_AL, beam_line, euler_bernoulli_hz, rod_line

from solver.fe.assembly import assemble
from solver.fe.modal import solve_modes
from solver.fe.model import ConcentratedMass

CANTILEVER_BETA_L = [1.875104, 4.694091, 7.854757, 10.995541]
FREE_FREE_BETA_L = [4.730041, 7.853205, 10.995608, 14.137165]


@pytest.mark.parametrize("lumped", [True, False])
def test_cantilever_first_four_modes(lumped):
    model = beam_line(60, 20.0, ps="1246", clamp_first=True)  # bending in x-z only
    result = solve_modes(model, 4, system=assemble(model, lumped_mass=lumped))
    expected = euler_bernoulli_hz(CANTILEVER_BETA_L, 20.0)
    np.testing.assert_allclose(result.frequencies_hz, expected, rtol=5e-3)
    assert result.orthogonality_error < 1e-8
    assert result.residuals.max() < 1e-6


def test_cantilever_converges_from_both_sides():
    """Consistent mass bounds the frequencies from above (Rayleigh-Ritz), lumped mass from below."""
    model = beam_line(20, 20.0, ps="1246", clamp_first=True)
    expected = euler_bernoulli_hz(CANTILEVER_BETA_L, 20.0)
    consistent = solve_modes(model, 4, system=assemble(model, lumped_mass=False)).frequencies_hz
    lumped = solve_modes(model, 4, system=assemble(model, lumped_mass=True)).frequencies_hz
    assert np.all(consistent > expected)
    assert np.all(lumped < expected)


def test_free_free_beam():
    """d12011a's setting (GRDSET 1246: bending in x-z): 2 rigid modes, then the free-free closed form."""
    model = beam_line(80, 20.0, ps="1246")
    result = solve_modes(model, 6)
    assert result.rigid.sum() == 2
    np.testing.assert_allclose(result.frequencies_hz[2:], euler_bernoulli_hz(FREE_FREE_BETA_L, 20.0), rtol=5e-3)


def test_skew_free_free_beam_in_three_dimensions_with_consistent_mass():
    """Unconstrained 3-D beam on a skew line: 6 rigid modes, then each bending frequency twice."""
    model = beam_line(80, 20.0, direction=(1.0, 2.0, -0.5))
    # With translational-only mass the spin about the bar axis has neither mass nor stiffness;
    # give the ends rotary inertia so the rigid spin is a proper (zero-frequency) mode.
    model = model.model_copy(
        update={
            "masses": [
                ConcentratedMass(id=1000 + g, grid=g, mass=0.0, inertia=(1e-6, 0, 1e-6, 0, 0, 1e-6)) for g in (1, 81)
            ]
        }
    )
    result = solve_modes(model, 14)
    assert result.rigid.sum() == 6
    elastic = result.frequencies_hz[~result.rigid]
    expected = euler_bernoulli_hz(FREE_FREE_BETA_L, 20.0)
    np.testing.assert_allclose(elastic[0:8:2], expected, rtol=5e-3)
    np.testing.assert_allclose(elastic[1:8:2], expected, rtol=5e-3)


def test_spin_without_mass_or_stiffness_does_not_pollute_the_modes():
    """Translational-only mass: the spin about the bar axis has neither mass nor stiffness.

    It is not a mode (it has no inertia); the five true rigid modes and the bending pairs must
    still come out accurately (the residual check would reject polluted modes).
    """
    model = beam_line(80, 20.0, direction=(1.0, 2.0, -0.5))
    result = solve_modes(model, 9)
    assert result.rigid.sum() == 5
    elastic = result.frequencies_hz[~result.rigid]
    np.testing.assert_allclose(elastic[[0, 2]], euler_bernoulli_hz(FREE_FREE_BETA_L[:2], 20.0), rtol=5e-3)
    np.testing.assert_allclose(elastic[[1, 3]], euler_bernoulli_hz(FREE_FREE_BETA_L[:2], 20.0), rtol=5e-3)
    assert result.residuals.max() < 1e-7


def test_axial_rod_fixed_free():
    """f_n = (2n − 1)/(4L) · √(E/ρ) for a fixed-free bar."""
    L = 50.0
    result = solve_modes(rod_line(200, L), 3, system=assemble(rod_line(200, L), lumped_mass=False))
    n = np.arange(1, 4)
    np.testing.assert_allclose(result.frequencies_hz, (2 * n - 1) / (4 * L) * np.sqrt(E_AL / RHO_AL), rtol=1e-3)
