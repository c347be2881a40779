"""What a ride produces (thesis §V, docs/design.md §8): histories, Table 2's peaks, counts, node accelerations.

``EnsembleResult`` holds a batch of realizations as arrays (realization axis first), which is what
Monte Carlo studies consume; ``RideResult`` is one realization with its histories, which is what
an engineer reads. Units are the model's; ``table2_scale`` gives Table 2's presentation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.ride.equations import RideSystem
from solver.ride.kernel import DIV_MODE, DIV_NONFINITE, DIV_SLIPPER

STATE_NAMES = {-1: "on top of the railhead", 0: "free in the gap", 1: "lip under the railhead"}


def dof_names(system: RideSystem) -> list[str]:
    return ["z", "theta"] + [f"q{j}" for j in system.mode_numbers]


def dof_units(system: RideSystem) -> list[str]:
    """Length for z and q_j (unit-max-vertical modes), rad for θ."""
    u = system.units.length
    return [u, "rad"] + [u] * system.n_modes


def table2_scale(system: RideSystem) -> tuple[float, str]:
    """Table 2 prints accelerations in in/s²/10⁵; other systems: their acceleration unit / 10⁵."""
    unit = system.units.acceleration
    note = (
        "" if system.units.name == "in-lbf-s" else " (Table 2 used in/s^2/1e5; this model is " + system.units.name + ")"
    )
    return 1e-5, f"{unit}/1e5{note}"


@dataclass(frozen=True)
class SlipperPeak:
    """One row of Table 2: the slipper's peak dynamic force, its time and η̈ then."""

    slipper: str
    force: float  # max_t |F_s(t)|, F_s = spring − damper (eqs. 16-19)
    total: float  # signed F_s at the peak (positive up on the sled)
    spring: float
    damper: float
    time: float
    state: int  # contact state at the peak (contact.ON_TOP / UNDER)
    accelerations: np.ndarray  # η̈ = (z̈, θ̈, q̈_1…q̈_k) at the peak

    def as_dict(self, names: list[str]) -> dict:
        return {
            "slipper": self.slipper,
            "peak_force": self.force,
            "force_at_peak": self.total,
            "spring_force": self.spring,
            "damper_force": self.damper,
            "time": self.time,
            "contact_state": STATE_NAMES.get(self.state, str(self.state)),
            "accelerations": dict(zip(names, map(float, self.accelerations), strict=True)),
        }


@dataclass
class RideHistory:
    """Time histories as recorded (rows = steps; every step where asked for: ``formulation.run``)."""

    t: np.ndarray
    X: np.ndarray  # X̄(t), aft slipper's track position
    eta: np.ndarray  # (samples, n)
    eta_dot: np.ndarray
    eta_ddot: np.ndarray
    spring: np.ndarray  # (samples, S)
    damper: np.ndarray
    total: np.ndarray
    state: np.ndarray
    rail: np.ndarray  # Y_s under each slipper

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class IntegrationReport:
    method: str
    step: float  # h (the largest step for converged)
    n_steps: int  # steps of the finest accepted run
    steps_per_station: float | None = None
    events: int | None = None  # located contact changes (converged)
    error_estimate: float | None = None  # relative change of the peak forces under the last refinement
    levels: list[dict] = field(default_factory=list)  # converged: per refinement level (h, peaks, change)
    integrated_time: float = 0.0  # time actually covered (n_steps·h ≥ the duration asked)
    compile_seconds: float | None = None


@dataclass
class EnsembleResult:
    """A batch of rides of the same sled over different rail realizations (R of them, S slippers,
    n = k+2 DOFs), as arrays with the realization axis first."""

    system: RideSystem
    slipper_names: list[str]
    peak_force: np.ndarray  # (R, S) max_t |F_s(t)|
    force_at_peak: np.ndarray  # (R, S) signed F_s then (positive up on the sled)
    spring_at_peak: np.ndarray  # (R, S)
    damper_at_peak: np.ndarray  # (R, S)
    peak_time: np.ndarray  # (R, S)
    state_at_peak: np.ndarray  # (R, S) int: contact state then (contact.ON_TOP / UNDER)
    peak_acc: np.ndarray  # (R, S, n) η̈ at each slipper's peak
    impacts: np.ndarray  # (R, S)
    contact_fraction: np.ndarray  # (R, S)
    node_max_value: np.ndarray  # (R,) max over time and mass points of |a|
    node_max_signed: np.ndarray  # (R,) that a, signed
    node_max_index: np.ndarray  # (R,) int: its mass point
    node_max_time: np.ndarray  # (R,) its time
    status: np.ndarray  # (R,) 0 ok, 1 diverged
    divergence: list[str | None]
    divergence_time: np.ndarray  # (R,) time of divergence (0 where none)
    integration: IntegrationReport
    duration: float
    seeds: list[dict] | None = None

    @property
    def n_realizations(self) -> int:
        return self.peak_force.shape[0]

    def slipper_peaks(self, r: int) -> dict[str, SlipperPeak]:
        return {
            name: SlipperPeak(
                name,
                float(self.peak_force[r, s]),
                float(self.force_at_peak[r, s]),
                float(self.spring_at_peak[r, s]),
                float(self.damper_at_peak[r, s]),
                float(self.peak_time[r, s]),
                int(self.state_at_peak[r, s]),
                self.peak_acc[r, s].copy(),
            )
            for s, name in enumerate(self.slipper_names)
        }


@dataclass
class RideResult:
    """One ride: Table 2's rows, counts, the largest node acceleration, histories."""

    system: RideSystem
    peaks: dict[str, SlipperPeak]
    impacts: dict[str, int]
    contact_fraction: dict[str, float]
    node_max: dict  # value, signed, node (index), station, grid, time, in_g
    integration: IntegrationReport
    duration: float
    history: RideHistory | None = None
    seed: dict | None = None

    @classmethod
    def from_ensemble(cls, ens: EnsembleResult, r: int, history: RideHistory | None = None) -> RideResult:
        sys = ens.system
        node = int(ens.node_max_index[r])
        return cls(
            system=sys,
            peaks=ens.slipper_peaks(r),
            impacts={n: int(ens.impacts[r, s]) for s, n in enumerate(ens.slipper_names)},
            contact_fraction={n: float(ens.contact_fraction[r, s]) for s, n in enumerate(ens.slipper_names)},
            node_max={
                "value": float(ens.node_max_value[r]),
                "signed": float(ens.node_max_signed[r]),
                "node": node,
                "station": float(sys.stations[node]),
                "time": float(ens.node_max_time[r]),
                "in_g": float(ens.node_max_value[r] / sys.units.gravity),
            },
            integration=ens.integration,
            duration=ens.duration,
            history=history,
            seed=ens.seeds[r] if ens.seeds else None,
        )

    def table2(self) -> list[dict]:
        """Table 2's rows in its units (acceleration/1e5), slippers in the thesis's order."""
        scale, unit = table2_scale(self.system)
        names = dof_names(self.system)
        order = [n for n in ("F1", "F2", "A1", "A2") if n in self.peaks] + [
            n for n in self.peaks if n not in ("F1", "F2", "A1", "A2")
        ]
        return [
            {"slipper": n, "peak_time": self.peaks[n].time, "unit": unit}
            | {k: float(a) * scale for k, a in zip(names, self.peaks[n].accelerations, strict=True)}
            for n in order
        ]

    def summary(self) -> dict:
        names = dof_names(self.system)
        u = self.system.units
        return {
            "units": u.name,
            "duration": self.duration,
            "integrator": {k: v for k, v in vars(self.integration).items() if v is not None and v != []},
            "slippers": [p.as_dict(names) for p in self.peaks.values()],
            "table2": self.table2(),
            "impacts": self.impacts,
            "contact_fraction": self.contact_fraction,
            "max_node_acceleration": self.node_max | {"unit": u.acceleration},
            "seed": self.seed,
        }


def divergence_message(system: RideSystem, names: list[str], div_row: np.ndarray, bound: float) -> str:
    """'diverged at t = … in slipper F1 / mode 3 …' from the kernel's (t, kind, where, value)."""
    t, kind, where, value = float(div_row[0]), int(div_row[1]), int(div_row[2]), float(div_row[3])
    u = system.units.length
    if kind == DIV_SLIPPER:
        what = f"slipper {names[where]} (deflection {value:.4g} {u} exceeds the {bound:g} {u} bound)"
    elif kind == DIV_MODE:
        what = f"mode {system.mode_numbers[where]} (|q|·max|φ| = {value:.4g} {u} exceeds the {bound:g} {u} bound)"
    elif kind == DIV_NONFINITE:
        what = "the accelerations (not finite: NaN or overflow)"
    else:
        what = "an unknown place"
    return f"diverged at t = {t:.6g} s in {what}"
