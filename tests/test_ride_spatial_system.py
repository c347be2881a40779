"""The 3-D ride's equations, linearized, against rigid-body closed forms.

A nearly rigid sled — a CONM2 with its inertia on very stiff bars to four slipper grids below it,
each with a small point mass — on vertical and lateral slipper springs. Its bounce, pitch, yaw and
coupled sway–roll frequencies must be the eigenvalues of the 5×5 rigid-body problem written here
from the masses and spring positions alone, in (y, z, roll, pitch, yaw) about the centre of mass
(fore-aft is the prescribed downtrack motion of the centre of mass).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from solver.fe.model import Bar, BarProperty, ConcentratedMass, Grid, Material, StructuralModel
from solver.ride.spatial.linearized import linearize
from solver.ride.spatial.system import LEFT_RAIL, RIGHT_RAIL, SlipperLaw, build_spatial_system

BODY_MASS, SLIPPER_MASS = 20.0, 0.05  # lbf·s²/in
BODY_INERTIA = (4.0e4, 9.0e4, 1.1e5)  # I_xx, I_yy, I_zz about the body's own point, lbf·s²·in
DEPTH, HALF_GAUGE = 14.0, 20.0  # slippers below and beside the body point, in
ASYMMETRIC = {"x": (60.0, -45.0), "k_v": (9.6e5, 6.0e5), "k_l": (3.0e5, 4.5e5)}  # (forward, aft)
SYMMETRIC = {"x": (60.0, -60.0), "k_v": (9.6e5, 9.6e5), "k_l": (3.0e5, 3.0e5)}
NAMES = ("F1", "F2", "A1", "A2")  # F1, A1 on the right rail (y < 0)
BAR_MODULUS = 1.0e13  # psi; much stiffer and the modal solver's dense path loses the bars' own modes


def rigid_limit(layout, lateral: bool = True):
    """The linearized ride of the sled with bars of modulus E and 2E, Richardson-extrapolated to
    rigid bars: f∞ = 2 f(2E) − f(E), frequency by frequency (the kinds are those at 2E)."""
    coarse, fine = (
        linearize(build_spatial_system(rigid_sled(layout, e), slippers(layout, lateral), n_modes=3))
        for e in (BAR_MODULUS, 2 * BAR_MODULUS)
    )
    return 2 * fine.frequencies_hz - coarse.frequencies_hz, fine


def _points(layout) -> dict[str, np.ndarray]:
    return {n: np.array([layout["x"][n[0] == "A"], HALF_GAUGE * (1 if n[1] == "2" else -1), -DEPTH]) for n in NAMES}


def rigid_sled(layout, stiffness: float = BAR_MODULUS) -> StructuralModel:
    """Bars ~10⁴ times stiffer than the slipper springs: their compliance lowers the sprung
    frequencies by ~4·10⁻⁵, to first order in 1/E (``rigid_limit`` extrapolates it away)."""
    points = _points(layout)
    grids = [Grid(id=1, xyz=(0.0, 0.0, 0.0))] + [Grid(id=10 + i, xyz=tuple(points[n])) for i, n in enumerate(NAMES)]
    Ixx, Iyy, Izz = BODY_INERTIA
    return StructuralModel(
        units="in-lbf-s",
        grids=grids,
        materials=[Material(id=1, E=stiffness, G=0.4 * stiffness, rho=0.0)],
        bar_properties=[BarProperty(id=1, mid=1, A=10.0, I1=100.0, I2=100.0, J=100.0)],
        bars=[Bar(id=i + 1, pid=1, grids=(1, 10 + i), v=(0.3, 0.1, 1.0)) for i in range(4)],
        masses=[ConcentratedMass(id=1, grid=1, mass=BODY_MASS, inertia=(Ixx, 0.0, Iyy, 0.0, 0.0, Izz))]
        + [ConcentratedMass(id=10 + i, grid=10 + i, mass=SLIPPER_MASS) for i in range(4)],
    )


def slippers(layout, lateral: bool = True) -> list[SlipperLaw]:
    out = []
    for i, n in enumerate(NAMES):
        aft = n[0] == "A"
        k_l = layout["k_l"][aft] if lateral else 0.0
        rail = RIGHT_RAIL if n.endswith("1") else LEFT_RAIL
        out.append(
            SlipperLaw(n, 10 + i, layout["k_v"][aft], 0.125, lateral_stiffness=k_l, lateral_gap=0.125, rail=rail)
        )
    return out


def _rows(r: np.ndarray, d: np.ndarray) -> np.ndarray:
    """A point's motion along d per unit rigid (y, z, roll, pitch, yaw) about the cg: [d, r × d]."""
    return np.concatenate([d, np.cross(r, d)])[1:]


def rigid_body_hz(layout) -> np.ndarray:
    """K = Σ_springs k JᵀJ, M = Σ_masses m Σ_d J_dᵀJ_d + the body's rotary inertia, about the cg."""
    points = _points(layout)
    masses = [(BODY_MASS, np.zeros(3))] + [(SLIPPER_MASS, p) for p in points.values()]
    cg = sum(m * p for m, p in masses) / sum(m for m, _ in masses)
    axes = np.eye(3)
    M = np.diag([0.0, 0.0, *BODY_INERTIA])
    for m, p in masses:
        M += m * sum(np.outer(_rows(p - cg, d), _rows(p - cg, d)) for d in axes)
    K = np.zeros((5, 5))
    for n, p in points.items():
        aft = n[0] == "A"
        K += layout["k_v"][aft] * np.outer(_rows(p - cg, axes[2]), _rows(p - cg, axes[2]))
        K += layout["k_l"][aft] * np.outer(_rows(p - cg, axes[1]), _rows(p - cg, axes[1]))
    return np.sqrt(sla.eigh(K, M, eigvals_only=True)) / (2 * np.pi)


@pytest.mark.parametrize("layout", [ASYMMETRIC, SYMMETRIC], ids=["asymmetric", "symmetric"])
def test_rigid_sled_frequencies_match_the_rigid_body_problem(layout):
    frequencies, lin = rigid_limit(layout)
    expected = rigid_body_hz(layout)
    np.testing.assert_allclose(frequencies[:5], expected, rtol=1e-8)
    assert lin.frequencies_hz[5] > 20 * expected[-1]  # the bars' own modes are far above


def test_symmetric_sled_modes_are_the_closed_forms_and_named_so():
    """Fore-aft symmetric: bounce ω² = Σk_v/m, pitch Σk_v x²/I_yy, yaw Σk_l x²/I_zz about the cg;
    sway and roll stay coupled through the slippers' depth below the cg (a 2×2 problem)."""
    m = BODY_MASS + 4 * SLIPPER_MASS
    cg_z = -4 * SLIPPER_MASS * DEPTH / m
    h = DEPTH + cg_z  # slipper plane below the cg
    x = SYMMETRIC["x"][0]
    I_xx = BODY_INERTIA[0] + BODY_MASS * cg_z**2 + 4 * SLIPPER_MASS * (HALF_GAUGE**2 + h**2)
    I_yy = BODY_INERTIA[1] + BODY_MASS * cg_z**2 + 4 * SLIPPER_MASS * (x**2 + h**2)
    I_zz = BODY_INERTIA[2] + 4 * SLIPPER_MASS * (x**2 + HALF_GAUGE**2)
    kv, kl = 4 * SYMMETRIC["k_v"][0], 4 * SYMMETRIC["k_l"][0]
    hz = lambda k, inertia: np.sqrt(k / inertia) / (2 * np.pi)  # noqa: E731
    frequencies, lin = rigid_limit(SYMMETRIC)
    by_kind = {mode.kind: f for mode, f in zip(lin.modes[:5], frequencies, strict=False)}
    assert sorted(by_kind) == ["bounce", "pitch", "roll", "sway", "yaw"]
    np.testing.assert_allclose(by_kind["bounce"], hz(kv, m), rtol=1e-8)
    np.testing.assert_allclose(by_kind["pitch"], hz(kv * x**2, I_yy), rtol=1e-8)
    np.testing.assert_allclose(by_kind["yaw"], hz(kl * x**2, I_zz), rtol=1e-8)
    # sway y and roll φ: lateral spring stretch y + hφ, vertical ±wφ; the 2×2 coupling needs the
    # slipper masses' x-y-z inertia only through I_xx (they lie in the y-z plane of the roll axis)
    K = np.array([[kl, kl * h], [kl * h, kl * h * h + kv * HALF_GAUGE**2]])
    Mp = np.array([[m, 0.0], [0.0, I_xx]])
    pair = np.sqrt(sla.eigh(K, Mp, eigvals_only=True)) / (2 * np.pi)
    np.testing.assert_allclose(sorted([by_kind["sway"], by_kind["roll"]]), pair, rtol=1e-8)


def test_without_lateral_slippers_sway_and_yaw_are_free_coordinates():
    system = build_spatial_system(rigid_sled(ASYMMETRIC), slippers(ASYMMETRIC, lateral=False), n_modes=3)
    assert "rigid y" in system.coordinates
    assert "rigid rz" in system.coordinates
    assert "rigid x" not in system.coordinates  # fore-aft is prescribed
    free = [m for m in linearize(system).modes if m.frequency_hz == 0.0]
    assert sorted(m.kind for m in free) == ["sway", "yaw"]


@pytest.mark.parametrize("noise", [0.0, 1e-10, 1e-6])
def test_free_coordinates_are_told_by_geometry_not_by_the_size_of_their_stiffness(noise):
    """A free coordinate is a rigid motion no contact moves. Its ω² in TᵀKT is round-off of the full
    model's stiffness, which can exceed any fixed fraction of the largest root (2·10⁻¹¹ on the ladder
    frame of ``test_ride_spatial_planar``): here sway and yaw are given ω² = 10⁻¹⁰ of it and stay free
    at 0 Hz, the sprung roots unchanged. 10⁻⁶ of it is no round-off (a sled held sideways by the
    ground): then they are roots at that frequency, named sway and yaw."""
    system = build_spatial_system(rigid_sled(ASYMMETRIC), slippers(ASYMMETRIC, lateral=False), n_modes=3)
    base = linearize(system)
    top = float(np.abs(sla.eigh(system.stiffness, system.mass, eigvals_only=True)).max())
    stiffness = system.stiffness.copy()
    for name in ("rigid y", "rigid rz"):
        i = system.coordinates.index(name)
        stiffness[i, i] += noise * top * system.mass[i, i]
    lin = linearize(dataclasses.replace(system, stiffness=stiffness))
    sprung = [m.frequency_hz for m in base.modes if m.frequency_hz > 0]
    if noise <= 1e-10:
        assert [(m.kind, m.frequency_hz) for m in lin.modes[:2]] == [("sway", 0.0), ("yaw", 0.0)]
        np.testing.assert_allclose([m.frequency_hz for m in lin.modes[2:]], sprung, rtol=1e-9)
    else:
        assert not [m for m in lin.modes if m.frequency_hz == 0.0]
        held = [m for m in lin.modes if m.kind in ("sway", "yaw")]
        assert sorted(m.kind for m in held) == ["sway", "yaw"]
        np.testing.assert_allclose([m.frequency_hz for m in held], np.sqrt(noise * top) / (2 * np.pi), rtol=1e-6)
