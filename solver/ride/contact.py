"""The slipper in its gap: eqs. (16)-(19) with docs/design.md §5's resolution of δ̄.

A slipper at lever ℓ_s moves vertically by u_s = z + ℓ_s θ. With Y_s the rail height under
it, r = u_s − Y_s is its position relative to the railhead and g = ε/2 the half-gap:

    δ̄ = r − g   if r ≥ g    (state +1: the slipper lip bears on the underside of the railhead)
    δ̄ = r + g   if r < −g   (state −1: the slipper shoe bears on top of the railhead)
    δ̄ = 0       otherwise   (state  0: free flight inside the gap)

Spring force F_spring = −k δ̄ (upward, positive, when on top of the rail). The damper acts only
in contact (eqs. 18-19): D = c (u̇_s − v Y'_s), with Y'_s the local rail slope; the slipper force
is F_s = F_spring − D. With zero gap the slipper is always in contact (state ±1) and δ̄ = r.
(Which side gets the equality only matters on the set r = ±g, where δ̄ = 0 either way; the
choice keeps a zero-gap slipper in contact at r = 0.)

These are scalar, branch-free numba functions, inlined (``inline="always"``) into the kernel's
lane loops so LLVM can vectorize those; a call would stop it. States are floats (−1.0, 0.0,
1.0) so they multiply without conversions.
"""

from __future__ import annotations

from numba import njit

from solver.ride.fma import fma

ON_TOP = -1  # shoe on top of the railhead: spring compressed, force up
FREE = 0  # inside the gap
UNDER = 1  # lip under the railhead: force down


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def contact_state(r, half_gap):
    """+1.0, 0.0 or −1.0 as above (never 0 with zero gap)."""
    return (r >= half_gap) * 1.0 - (r < -half_gap) * 1.0


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def gap_deflection(r, half_gap, state):
    """δ̄ of eqs. (16)-(17) in a given contact state: (r − state·g)·|state| (0 in free flight)."""
    return (r - state * half_gap) * abs(state)


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def slipper_force(r, rate, stiffness, damping, half_gap, state):
    """(spring, damper, total) of one slipper, eqs. (16)-(19).

    ``rate`` is u̇_s − v Y'_s, the slipper's velocity relative to the rail surface under it.
    """
    spring = -stiffness * gap_deflection(r, half_gap, state)
    damper = damping * rate * abs(state)
    return spring, damper, spring - damper


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def natural_slipper_force(r, rate, stiffness, damping, half_gap):
    """(spring, damper, total, state) of ``slipper_force`` in the state r decides, by a shorter chain
    of operations (the kernel's evaluation waits on it). δ̄ = r − clamp(r, −g, g), which is r − g,
    r + g or r − r = 0; the damper acts where r ≥ g or r < −g; the state is ``contact_state``'s,
    from the same comparisons, by selects (an unused one costs nothing). Spring, damper and state equal
    ``slipper_force``'s but for the sign of a zero; the total is spring − c·rate with one rounding
    (``fma``), so it can differ from spring − damper in the last bit."""
    above, below = r >= half_gap, r < -half_gap
    edge = half_gap if above else r  # clamp(r, −g, g) by selects (min/max builtins do not vectorize)
    edge = -half_gap if below else edge
    spring = -stiffness * (r - edge)
    c = damping if above | below else 0.0  # the damper acts in contact only
    state = 1.0 if above else 0.0  # contact_state's, by selects: a product of a comparison
    state = -1.0 if below else state  # costs five conversion instructions a lane in vector code
    return spring, c * rate, fma(-c, rate, spring), state


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def without_sign_change(spring, total):
    """docs/design.md §5's option (off for thesis fidelity): the damper may not turn the contact force
    round, as a real slipper cannot pull on the rail. Returns the limited total (branch-free)."""
    up = (spring > 0.0) * 1.0
    down = (spring < 0.0) * 1.0
    return up * max(total, 0.0) + down * min(total, 0.0) + (1.0 - up - down) * total
