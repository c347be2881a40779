"""solver.ride.fma (a·b + c with one rounding, checked against exact rational arithmetic) and the
kernel's natural_slipper_force that uses it."""

from fractions import Fraction

import numpy as np
from numba import njit

from solver.ride.fma import fma


@njit(cache=False)
def _fma_all(a, b, c, out):
    for i in range(a.shape[0]):  # a loop LLVM vectorizes: the vector instruction must agree too
        out[i] = fma(a[i], b[i], c[i])


def _exact(a, b, c):
    return float(Fraction(a) * Fraction(b) + Fraction(c))  # Fraction → float rounds correctly


def test_fma_is_the_correctly_rounded_product_sum():
    rng = np.random.default_rng(20261218)
    n = 4099  # not a multiple of the vector width: the scalar remainder is checked as well
    a = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 8, n)
    b = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 8, n)
    c = -a * b * (1.0 + rng.standard_normal(n) * 1e-9)  # near cancellation, where one rounding shows
    out = np.empty(n)
    _fma_all(a, b, c, out)
    exact = np.array([_exact(x, y, z) for x, y, z in zip(a, b, c, strict=True)])
    assert np.array_equal(out, exact)
    unfused = a * b + c
    assert np.count_nonzero(unfused != exact) > n // 2  # the cases do tell fused from unfused


def test_fma_keeps_what_two_roundings_lose():
    e = 2.0**-30
    out = np.empty(1)
    _fma_all(np.array([1.0 + e]), np.array([1.0 - e]), np.array([-1.0]), out)
    assert (1.0 + e) * (1.0 - e) - 1.0 == 0.0  # the product rounds to 1
    assert out[0] == -(2.0**-60)  # exactly (1 + e)(1 − e) − 1 = −e²


def test_natural_slipper_force_is_slipper_force_in_the_state_r_decides():
    from solver.ride.contact import contact_state, natural_slipper_force, slipper_force

    k, c, g = 9.6e5, 310.0, 0.0625
    rng = np.random.default_rng(7)
    rs = np.concatenate([[g, -g, 0.0, np.nextafter(g, 0.0), np.nextafter(-g, -1.0)], rng.uniform(-3 * g, 3 * g, 400)])
    for r in rs:
        rate = float(rng.standard_normal())
        st = contact_state(r, g)
        sp, dm, tot = slipper_force(r, rate, k, c, g, st)
        sp2, dm2, tot2, st2 = natural_slipper_force(r, rate, k, c, g)
        assert (sp2, dm2, st2) == (sp, dm, st)  # == treats −0 and +0 alike, as the kernel's results do
        assert tot2 == _exact(-(c if st else 0.0), rate, sp)  # one rounding of spring − c·rate
        assert abs(tot2 - tot) <= abs(np.spacing(tot))
