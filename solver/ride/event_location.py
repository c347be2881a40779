"""Locating a contact event inside a step, for both converged integrators (planar and 3-D;
docs/design.md §7): the cubic Hermite interpolant of a contact's motion over the step, and one
Illinois step on the bracket of the time where it crosses a face.

Illinois (modified regula falsi) rather than bisection: the interpolant is smooth, so the secant
point converges superlinearly, and halving the value at an end kept twice in a row stops the
bracket from closing from one side only, as plain regula falsi does on a convex stretch.
"""

from __future__ import annotations

from numba import njit

_jit = njit(cache=True, nogil=True, _nrt=False)


@_jit
def hermite(u0, du0, u1, du1, h, s):
    """Cubic Hermite interpolant at fraction s of a step h, from (u, u̇) at both ends."""
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * u0 + (s3 - 2 * s2 + s) * h * du0 + (-2 * s3 + 3 * s2) * u1 + (s3 - s2) * h * du1


@_jit
def illinois_step(a, fa, b, fb, x, fx, side):
    """The bracket (a, fa, b, fb, side) after f(x) = fx ≠ 0 at its regula-falsi point x: x replaces
    the end whose value has fx's sign; the end kept, if it was also kept the step before (``side``
    says which end moved last: −1 b, 1 a, 0 none yet), has its value halved."""
    if fx * fb > 0.0:
        if side == -1:
            fa *= 0.5
        return a, fa, x, fx, -1
    if side == 1:
        fb *= 0.5
    return x, fx, b, fb, 1
