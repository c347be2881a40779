"""What a ride calibration observes (docs/calibration.md): each observation's quantity, checked against
the prepared ride, and its values over an ensemble.

Per slipper, from the ensemble's peaks (no histories):

* ``peak_force``: max_t |F_s|;
* ``zdd``, ``thetadd``: |z̈| and |θ̈| at that slipper's peak force (Table 2's z̈ and θ̈);
* ``strain_energy``: Table 3's total strain energy of the FE model under eq. (41)'s inertial load
  case at that slipper's peak, U = ½ Pᵀ G P (``solver.study.ensemble.strain_energies``, the study's own
  number, equal to a static solve's: tests/test_study_ensemble.py).

At a grid (a mass point of the planar model, vertical), from each ride's full-rate history of the
grid's dynamic acceleration z̈ + (x − x_cg)θ̈ + Σφq̈ in g (``solver.ride.environments.recovery_matrix``;
gravity's static 1 g is not in it):

* ``grms``: the rms in the band ``band_hz`` of the Welch PSD (``solver.environment.psd``), √(Σ w_k G_k Δf);
* ``srs``: the shock response spectrum's maximax at ``frequency_hz`` (Smallwood, Q of the settings,
  with the residual response).

An environment observation's value is given, or computed from a test record (a CSV channel,
``solver.environment.records``) by the same functions and settings as the ride's records.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.ride.errors import RideInputError

SLIPPER_QUANTITIES = {
    "peak_force": "max_t |F_s|, the slipper's peak dynamic force",
    "zdd": "|z̈| at the slipper's peak force (Table 2's z̈)",
    "thetadd": "|θ̈| at the slipper's peak force (Table 2's θ̈)",
    "strain_energy": "total strain energy of eq. (41)'s inertial load case at the slipper's peak (Table 3)",
}
GRID_QUANTITIES = {
    "grms": "g rms of the grid's vertical acceleration in band_hz (Welch PSD)",
    "srs": "maximax SRS of the grid's vertical acceleration at frequency_hz, g",
}
QUANTITIES = SLIPPER_QUANTITIES | GRID_QUANTITIES
HISTORY_CHUNK = 8  # rides whose full-rate histories are held at once (environments.CHUNK's planar value)


@dataclass(frozen=True)
class EnvironmentProcessing:
    """How each acceleration record (ride or test) is processed: Welch settings and the SRS's Q."""

    resolution_hz: float = 5.0
    overlap: float = 0.5
    window: str = "hann"
    q: float = 10.0

    def welch(self):
        from solver.environment.psd import WelchSettings

        return WelchSettings(self.resolution_hz, None, self.overlap, self.window)

    def statement(self) -> dict:
        return {"psd": f"Welch, {self.window} window, Δf = {self.resolution_hz:g} Hz, overlap {self.overlap:g}",
                "srs": f"Smallwood ramp-invariant filter, Q = {self.q:g}, residual response included, maximax",
                "acceleration": "the grid's dynamic vertical acceleration in g (gravity's 1 g not in it)"}  # fmt: skip


def record_levels(values_g: np.ndarray, sample_rate: float, obs, processing: EnvironmentProcessing) -> np.ndarray:
    """The observation's quantity of each record of a stack (R, n) in g: (R,)."""
    from solver.environment.psd import acceleration_psd
    from solver.environment.srs import shock_response_spectrum

    if obs.quantity == "grms":
        psd = acceleration_psd(values_g, sample_rate, processing.welch())
        return psd.band_rms([tuple(obs.band_hz)])[..., 0]
    srs = shock_response_spectrum(values_g, sample_rate, [obs.frequency_hz], q=processing.q)
    return np.maximum(srs.positive, srs.negative)[..., 0]


def check_observation(i: int, obs, prepared, case_names: list[str] | None) -> None:
    """Refuse, naming the field, what this ride cannot observe."""
    where = f"observations[{i}]"
    if case_names is None and obs.case is not None:
        raise RideInputError(f"{where}.case", f"{obs.case!r}: the calibration has no cases (give cases: or drop it)")
    if case_names is not None and obs.case not in case_names:
        raise RideInputError(f"{where}.case", f"{obs.case!r} is not a case (the cases are {case_names})")
    if obs.quantity in SLIPPER_QUANTITIES:
        _check_slipper(where, obs, prepared)
    else:
        _check_grid(where, obs, prepared)


def _check_slipper(where: str, obs, prepared) -> None:
    for name in ("grid", "frequency_hz", "band_hz", "record"):
        if getattr(obs, name) is not None:
            raise RideInputError(f"{where}.{name}", f"quantity {obs.quantity} is a slipper's: it takes no {name}")
    if obs.slipper is None:
        raise RideInputError(f"{where}.slipper", f"quantity {obs.quantity} needs the slipper whose peak it is")
    names = [s.name for s in prepared.system.slippers]
    if obs.slipper not in names:
        raise RideInputError(f"{where}.slipper", f"no slipper {obs.slipper!r} (the ride has {names})")
    if obs.value is None:
        raise RideInputError(f"{where}.value", f"quantity {obs.quantity} needs the observed value")
    if obs.quantity == "strain_energy" and (prepared.structural_model is None or prepared.modal.grids is None):
        raise RideInputError(f"{where}.quantity", "strain_energy needs the FE model (ride.model: a deck), not a "
                             "modal model alone: the inertial load case is solved on the structure")  # fmt: skip


def _check_grid(where: str, obs, prepared) -> None:
    from solver.ride.environments import Channel, recovery_matrix

    if obs.slipper is not None:
        raise RideInputError(f"{where}.slipper", f"quantity {obs.quantity} is observed at a grid, not a slipper")
    if obs.grid is None:
        raise RideInputError(f"{where}.grid", f"quantity {obs.quantity} needs the grid of the accelerometer")
    try:
        recovery_matrix(prepared, [Channel(obs.grid, "z")])
    except RideInputError as exc:
        field = f"{where}.grid" if exc.field == "environment.grids" else f"ride.{exc.field}"
        raise RideInputError(field, exc.reason) from None
    if obs.quantity == "srs" and obs.frequency_hz is None:
        raise RideInputError(f"{where}.frequency_hz", "quantity srs needs the natural frequency, Hz")
    if obs.quantity == "grms" and obs.band_hz is None:
        raise RideInputError(f"{where}.band_hz", "quantity grms needs its band [low, high], Hz: an overall rms "
                             "depends on each record's sample rate")  # fmt: skip
    if obs.quantity == "srs" and obs.band_hz is not None:
        raise RideInputError(f"{where}.band_hz", "quantity srs takes frequency_hz, not a band")
    if obs.quantity == "grms" and obs.frequency_hz is not None:
        raise RideInputError(f"{where}.frequency_hz", "quantity grms takes band_hz, not a frequency")
    if (obs.value is None) == (obs.record is None):
        raise RideInputError(
            f"{where}.value", "give the observed value or a test record to compute it from, one of them"
        )
    from solver.ride.driver import step_for

    rate = 1.0 / step_for(prepared.profile, prepared.velocity, prepared.spec.integrator.steps_per_station)
    top = obs.frequency_hz if obs.quantity == "srs" else obs.band_hz[1]
    if top >= rate / 2:
        field = "frequency_hz" if obs.quantity == "srs" else "band_hz"
        raise RideInputError(f"{where}.{field}", f"{top:g} Hz is at or above the ride record's Nyquist frequency "
                             f"{rate / 2:.6g} Hz")  # fmt: skip


def observed_value(i: int, obs, base_dir: Path, processing: EnvironmentProcessing) -> tuple[float, dict | None]:
    """(the observed value, what it was computed from): the value given, or the test record's level."""
    if obs.record is None:
        return float(obs.value), None
    from solver.environment.records import read_record

    r = obs.record
    where = f"observations[{i}].record"
    try:
        rec = read_record(base_dir / r.file, r.column, r.unit, r.time_column).in_g()
        value = float(record_levels(rec.values[None, :], rec.sample_rate, obs, processing)[0])
    except ValueError as exc:
        raise RideInputError(where, str(exc)) from None
    if not value > 0:
        raise RideInputError(where, f"the record's {obs.quantity} is {value!r}: not positive")
    source = {"file": r.file, "column": r.column, "unit": r.unit, "sample_rate_hz": rec.sample_rate,
              "duration_s": rec.duration, "notes": list(rec.notes)}  # fmt: skip
    return value, source


def slipper_samples(prepared, ens, observations) -> list[np.ndarray]:
    """Each slipper observation's values over the ensemble (the rides that did not diverge)."""
    ok = ens.status == 0
    names = list(ens.slipper_names)
    energy = None
    out = []
    for o in observations:
        s = names.index(o.slipper)
        if o.quantity == "peak_force":
            x = ens.peak_force[ok, s]
        elif o.quantity == "strain_energy":
            if energy is None:
                from solver.study.ensemble import strain_energies

                energy = strain_energies(prepared, ens.peak_acc[ok])
            x = energy[:, s]
        else:
            x = np.abs(ens.peak_acc[ok, s, 0 if o.quantity == "zdd" else 1])
        out.append(np.asarray(x, dtype=float))
    return out


def environment_samples(prepared, observations, processing: EnvironmentProcessing, threads) -> list[np.ndarray]:
    """Each grid observation's values over the ensemble: every ride again, with its full-rate history
    (a few at a time), each grid's record in g processed as the test record is; diverged rides left out."""
    from solver.ride.driver import simulate
    from solver.ride.environments import Channel, recovery_matrix

    grids = sorted({o.grid for o in observations})
    A = recovery_matrix(prepared, [Channel(g, "z") for g in grids])
    g_unit = _gravity(prepared)
    R = prepared.profile.n_realizations
    kw = prepared.ride_kwargs()
    levels = [[] for _ in observations]
    for start in range(0, R, HISTORY_CHUNK):
        chunk = list(range(start, min(start + HISTORY_CHUNK, R)))
        ens, hist = simulate(prepared.system, prepared.profile, realizations=chunk, history_every=1,
                             threads=threads, lanes=1, **kw)  # fmt: skip
        kept = [h for h, status in zip(hist, ens.status, strict=True) if status == 0]
        if not kept:
            continue
        rate = 1.0 / ens.integration.step
        records = np.stack([h.eta_ddot @ A.T for h in kept]) / g_unit  # (rides, samples, grids)
        for j, o in enumerate(observations):
            levels[j].append(record_levels(records[:, :, grids.index(o.grid)], rate, o, processing))
    return [np.concatenate(v) if v else np.empty(0) for v in levels]


def _gravity(prepared) -> float:
    from solver.units import unit_system

    u = prepared.system.units
    return (unit_system(u) if isinstance(u, str) else u).gravity
