"""solver.ride.fma: a·b + c with one rounding, checked against exact rational arithmetic."""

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
