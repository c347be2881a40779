"""The linearized 3-D ride (``sledyne system``): every contact engaged, every gap closed.

Then the equations are linear, M η̈ + (C + Σ c_c B_cᵀB_c) η̇ + (K + Σ k_c B_cᵀB_c) η = f, and their
complex eigenvalues λ give each mode's natural frequency |λ|/2π and damping ratio −Re λ/|λ|. A mode
is named by what it moves: its kinetic energy's share in each rigid motion about the cg (bounce z,
sway y, roll, pitch, yaw) when rigid motion carries most of it; otherwise ``twist`` when most of its
strain energy is in the constraint modes (the sled warped by its own slippers) and ``elastic`` when it
is in the fixed-interface modes (a single free coordinate that is a pure rotation is named by it:
a pad-less monorail sled rocking on its rail is ``roll``). A rail fixture every ``spacing`` excites
the sled at v/spacing, so each mode has a critical speed v = f·spacing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass

import numpy as np
import scipy.linalg as sla

from solver.ride.spatial.system import SpatialSystem

DEFAULT_FIXTURE_SPACING = 52.0  # in: rail fixtures (tie-downs) every 52 in at Holloman-type tracks
RIGID_KINDS = {"x": "surge", "y": "sway", "z": "bounce", "rx": "roll", "ry": "pitch", "rz": "yaw"}
RIGID_NAMES = tuple(RIGID_KINDS)
UNTOUCHED = 1e-9  # rigid motions (mass-normalized) moving the contacts less than this × the most: not held
FREE = 1e-8  # … and whose ω² is below this × the largest root (round-off of TᵀKT: 2·10⁻¹¹ measured) are free


@dataclass(frozen=True)
class LinearizedMode:
    frequency_hz: float
    damping_ratio: float | None  # None for a non-oscillatory (overdamped or free) root
    kind: str
    rigid_share: dict[str, float]  # kinetic-energy share in each rigid motion
    critical_speed: float  # v = f·spacing, model length/s


@dataclass(frozen=True)
class LinearizedRide:
    units: str
    fixture_spacing: float
    modes: tuple[LinearizedMode, ...]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    def as_dict(self) -> dict:
        return {
            "units": self.units,
            "fixture_spacing": self.fixture_spacing,
            "frequencies_hz": self.frequencies_hz.tolist(),
            "modes": [asdict(m) for m in self.modes],
        }


def engaged_matrices(system: SpatialSystem) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) with every contact's damper and spring added: Σ c B_cᵀB_c, Σ k B_cᵀB_c."""
    B = system.contact_matrix()
    k = np.array([c.stiffness for c in system.contacts])
    c = np.array([c.damping for c in system.contacts])
    return system.damping + (B.T * c) @ B, system.stiffness + (B.T * k) @ B


def linearize(system: SpatialSystem, fixture_spacing: float = DEFAULT_FIXTURE_SPACING) -> LinearizedRide:
    """The linearized ride's modes, lowest first: free rigid coordinates (no slipper holds them, e.g.
    sway without lateral slippers) at 0 Hz, then every oscillatory or overdamped root."""
    C, K = engaged_matrices(system)
    M = system.mass
    n = system.n_dof
    free = _free_shapes(system, K, M)
    modes = [_mode(system, 0.0, None, shape, fixture_spacing) for shape in free.T]
    if len(modes) == 1 and (axis := _rotation_kind(system, free[:, 0])):
        modes[0] = dataclasses.replace(modes[0], kind=axis)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam, vec = np.linalg.eig(A)
    order = np.argsort(np.abs(lam))[2 * free.shape[1] :]  # a free coordinate is a double root at 0
    tiny = 1e-12 * np.abs(lam).max()
    for i in order:
        root = lam[i]
        if root.imag < -tiny:
            continue  # the conjugate of a root already taken
        omega = abs(root)
        ratio = float(-root.real / omega) if root.imag > tiny else None
        modes.append(_mode(system, omega / (2 * np.pi), ratio, _real_shape(vec[:n, i]), fixture_spacing))
    return LinearizedRide(system.units, fixture_spacing, tuple(modes))


def _rotation_kind(system: SpatialSystem, shape: np.ndarray) -> str | None:
    """A single free coordinate that is a pure rotation — about an axis through the supports, like a
    pad-less monorail sled rocking on its railhead — is named by that rotation (roll, pitch, yaw),
    though its kinetic energy about the cg may be mostly translation."""
    R, M = system.rigid_coordinates, system.mass
    alpha = np.linalg.lstsq(R.T @ M @ R, R.T @ (M @ shape), rcond=None)[0]
    t, r = alpha[:3], alpha[3:]
    if np.linalg.norm(r) == 0 or abs(t @ r) > 1e-6 * np.linalg.norm(t) * np.linalg.norm(r):
        return None
    return RIGID_KINDS[RIGID_NAMES[3 + int(np.argmax(np.abs(r)))]]


def _free_shapes(system: SpatialSystem, K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """M-orthonormal shapes with no stiffness at all, every contact engaged (columns).

    A free coordinate is a rigid motion of the sled that no contact displaces, and that is decided
    on geometry — the rigid motions (``rigid_coordinates``) against the contact rows B — not on the
    size of ω². A rigid motion's ω² in K_r = TᵀKT is round-off of the full model's stiffness, which
    the reduced model need not contain: on a ladder frame whose in-plane stiffness no retained mode
    carries, free sway and yaw came out at 2·10⁻¹² to 2·10⁻¹¹ of the largest root (0.06 to 0.8 Hz for
    E = 10¹² to 10¹⁴), beating the old test ω² ≤ 10⁻¹² × the largest, while a stiff sled's lowest
    sprung root sinks to 7·10⁻¹¹ of it (roll of the near-rigid sled of ``test_ride_spatial_system``
    at E = 10¹⁶): no fraction of the largest root separates the two on every sled. ω² is checked
    only loosely (``FREE``), so that a sled held to the ground elsewhere is not called free.
    Named motions (sway, bounce, roll, pitch, yaw about the cg) that are free are taken as they are,
    M-orthogonalized in that order; free combinations of them (roll about a monorail's railhead) follow."""
    R = system.rigid_coordinates[:, 1:]  # fore-aft is prescribed: not a coordinate
    mass = np.einsum("ia,ij,ja->a", R, M, R)
    named = np.flatnonzero(mass > 1e-9 * max(mass.max(initial=0.0), 1e-300))
    if named.size == 0:
        return np.zeros((system.n_dof, 0))
    W = R[:, named] / np.sqrt(mass[named])  # mass-normalized: B W is each motion's contact displacements
    BW = system.contact_matrix() @ W
    moved = np.linalg.norm(BW, axis=0)
    untouched = UNTOUCHED * max(moved.max(initial=0.0), 1e-300)
    _, sv, vt = np.linalg.svd(BW)
    null = vt[int(np.sum(sv > untouched)) :].T  # the combinations of W that no contact moves
    if null.shape[1] == 0:
        return np.zeros((system.n_dof, 0))
    span = W @ null
    span = span @ _inverse_sqrt(span.T @ M @ span)  # M-orthonormal
    chosen = []
    for a in np.flatnonzero(moved <= untouched):  # free named motions first
        shape = span @ (span.T @ (M @ W[:, a]))
        for c in chosen:
            shape = shape - c * float(c @ (M @ shape))
        size = float(shape @ (M @ shape))
        if size > 1e-6:
            chosen.append(shape / np.sqrt(size))
    rest = span
    for c in chosen:
        rest = rest - np.outer(c, c @ (M @ rest))
    lam, vec = np.linalg.eigh(rest.T @ M @ rest)
    chosen += [rest @ vec[:, k] / np.sqrt(lam[k]) for k in np.flatnonzero(lam > 1e-6)]
    free = np.column_stack(chosen)
    top = float(np.abs(sla.eigh(K, M, eigvals_only=True)).max())
    stiff = np.einsum("ia,ij,ja->a", free, K, free)
    return free[:, np.abs(stiff) <= FREE * top]


def _inverse_sqrt(G: np.ndarray) -> np.ndarray:
    lam, vec = np.linalg.eigh(G)
    return vec / np.sqrt(lam)


def _mode(system, frequency_hz, ratio, shape, spacing) -> LinearizedMode:
    return LinearizedMode(
        frequency_hz=float(frequency_hz),
        damping_ratio=ratio,
        kind=_kind(system, shape),
        rigid_share=_rigid_shares(system, shape),
        critical_speed=float(frequency_hz * spacing),
    )


def _real_shape(v: np.ndarray) -> np.ndarray:
    """The mode's displacement, its phase turned so the largest component is real."""
    j = int(np.argmax(np.abs(v)))
    return np.real(v * np.exp(-1j * np.angle(v[j])))


def _rigid_shares(system: SpatialSystem, shape: np.ndarray) -> dict[str, float]:
    R, M = system.rigid_coordinates, system.mass
    G = R.T @ M @ R
    alpha = np.linalg.lstsq(G, R.T @ (M @ shape), rcond=None)[0]
    total = float(shape @ M @ shape)
    return {name: float(alpha[a] ** 2 * G[a, a] / total) for a, name in enumerate(RIGID_NAMES)}


def _kind(system: SpatialSystem, shape: np.ndarray) -> str:
    shares = _rigid_shares(system, shape)
    if sum(shares.values()) > 0.5:
        return RIGID_KINDS[max(shares, key=shares.get)]
    nb = system.n_boundary
    K = system.stiffness
    boundary = float(shape[:nb] @ K[:nb, :nb] @ shape[:nb])
    modal = float(shape[nb:] @ K[nb:, nb:] @ shape[nb:])
    return "twist" if boundary > modal else "elastic"
