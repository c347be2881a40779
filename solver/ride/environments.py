"""Payload environments of a ride spec: what an accelerometer at a chosen grid would see.

Each realization is ridden with its history at every integration step (uniform steps of h, so
the record's sample rate is f_s = 1/h); the acceleration of each channel (a grid and a basic
direction) is recovered from η̈ there — planar: a mass point's vertical z̈ + (x − x_cg)θ̈ + Σφq̈
(eq. 4); 3-D: a row of u = T η — converted to g with the model's own gravity constant, and
processed by ``solver.environment``: the PSD (Welch), overall and 1/3-octave g rms, the shock
response spectrum (Smallwood), per realization; then the ensemble's levels (P50, P95/50, maximum)
per channel. A measured record processed with the same settings is compared band by band in dB.

The accelerations are the ride's dynamic ones: gravity's static 1 g and the thrust's downtrack
acceleration are not in them (a 3-D grid's x is its elastic fore-aft motion only).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from solver.environment.levels import EnvironmentLevels, compare_db, environment_levels, tolerance_limit
from solver.environment.octaves import octave_bands, octave_frequencies
from solver.environment.psd import WelchSettings, acceleration_psd
from solver.environment.records import AccelerationRecord
from solver.environment.srs import shock_response_spectrum
from solver.ride.errors import RideInputError

DIRECTIONS = ("x", "y", "z")
# Realizations ridden at once, one lane each (the single-ride kernel a replay compiles anyway; a
# batch's history buffers would hold 16 lanes of every step): their full-rate histories are held.
CHUNK = {"thesis": 8, "complete": 4}


@dataclass(frozen=True)
class Channel:
    """An accelerometer: a grid and a basic direction."""

    grid: int
    direction: str = "z"

    @property
    def name(self) -> str:
        return f"{self.grid}.{self.direction}"


@dataclass(frozen=True)
class EnvironmentSettings:
    """How each record is processed (``solver.environment``'s settings, stated in every result).

    f_min, f_max: the SRS's natural frequencies on a 1/``octave`` grid and the rms bands' span;
    f_max defaults to f_s/10, where the ramp-invariant filter is accurate to about 1 %."""

    welch: WelchSettings = field(default_factory=WelchSettings)
    q: float = 10.0
    octave: int = 12
    f_min: float = 20.0
    f_max: float | None = None
    residual: bool = True
    band_octave: int = 3

    def upper(self, sample_rate: float) -> float:
        return self.f_max if self.f_max is not None else sample_rate / 10.0


@dataclass(frozen=True)
class Spectra:
    """One record's (or a stack's) environment: PSD, rms, band rms, SRS, peak |a|, in g."""

    psd_frequency: np.ndarray
    psd: np.ndarray  # (…, n_f) g²/Hz
    rms: np.ndarray  # (…,) g
    bands: list  # octaves.Band
    band_rms: np.ndarray  # (…, n_bands) g
    srs_frequency: np.ndarray
    srs_positive: np.ndarray  # (…, n_fn) g
    srs_negative: np.ndarray
    peak: np.ndarray  # (…,) max |a| g
    settings: dict
    notes: tuple[str, ...] = ()

    @property
    def srs_maximax(self) -> np.ndarray:
        return np.maximum(self.srs_positive, self.srs_negative)


def spectra(values_g: np.ndarray, sample_rate: float, settings: EnvironmentSettings) -> Spectra:
    """The environment of acceleration records in g (n samples, or a stack (…, n))."""
    f_hi = settings.upper(sample_rate)
    if not settings.f_min < f_hi:
        raise RideInputError("environment.f_min", f"must be below f_max = {f_hi:.4g} Hz (f_s = {sample_rate:.4g} Hz)")
    psd = acceleration_psd(values_g, sample_rate, settings.welch)
    fn = octave_frequencies(settings.f_min, f_hi, settings.octave)
    srs = shock_response_spectrum(values_g, sample_rate, fn, q=settings.q, residual=settings.residual)
    bands = octave_bands(settings.f_min, f_hi, settings.band_octave)
    return Spectra(
        psd.frequency, psd.density, psd.rms(), bands, psd.band_rms(bands), fn, srs.positive, srs.negative,
        np.abs(values_g).max(axis=-1),
        {"psd": psd.settings_summary(), "srs": srs.settings_summary(), "srs_octave": settings.octave,
         "bands": f"1/{settings.band_octave} octave"},
        tuple(dict.fromkeys(psd.notes + srs.notes)),
    )  # fmt: skip


@dataclass
class RideEnvironments:
    """The environments of an ensemble's realizations at each channel (arrays (R, C, …)) and its levels."""

    channels: list[Channel]
    realizations: list[int]  # the ones that rode to the end (diverged ones are left out, in notes)
    sample_rate: float
    spectra: Spectra
    notes: list[str] = field(default_factory=list)

    def levels(self, quantity: str) -> dict[str, EnvironmentLevels]:
        """Per channel: P50, P95/50 and maximum of "psd", "srs" (maximax) or "band_rms" over the realizations."""
        s = self.spectra
        values, freq = {"psd": (s.psd, s.psd_frequency), "srs": (s.srs_maximax, s.srs_frequency),
                        "band_rms": (s.band_rms, np.array([b.centre for b in s.bands]))}[quantity]  # fmt: skip
        out = {}
        for c, ch in enumerate(self.channels):
            v = values[:, c]
            keep = np.all(v > 0, axis=0)  # log-normal levels need positive spectra (the DC bin of a PSD may be 0)
            levels = environment_levels(freq[keep], v[:, keep]) if len(v) > 1 else None
            out[ch.name] = levels
        return out


def _stats(values: np.ndarray) -> dict:
    """P50 (median), P95/50 and the maximum of a per-realization figure (over the ensemble)."""
    out = {"median": float(np.median(values)), "max": float(values.max())}
    if len(values) > 1 and np.all(values > 0):
        out["p95_50"] = float(tolerance_limit(values[:, None])[0])
    return out


def environment_summary(env: RideEnvironments, spec_notes=()) -> dict:
    """The environments as JSON-able data: settings, and per channel its figures and levels."""
    s = env.spectra
    out = {"sample_rate_hz": env.sample_rate, "realizations": env.realizations, "unit": "g",
           "settings": s.settings, "bands": [{"lo_hz": b.lo, "centre_hz": b.centre, "hi_hz": b.hi} for b in s.bands],
           "psd_frequency_hz": s.psd_frequency, "srs_frequency_hz": s.srs_frequency, "channels": {}}  # fmt: skip
    levels = {q: env.levels(q) for q in ("psd", "srs", "band_rms")} if len(env.realizations) > 1 else None
    for c, ch in enumerate(env.channels):
        entry = {"grid": ch.grid, "direction": ch.direction, "grms": _stats(s.rms[:, c]),
                 "peak_g": _stats(s.peak[:, c])}  # fmt: skip
        if levels is None:
            entry |= {"psd": s.psd[0, c], "srs_maximax": s.srs_maximax[0, c], "srs_positive": s.srs_positive[0, c],
                      "srs_negative": s.srs_negative[0, c], "band_grms": s.band_rms[0, c]}  # fmt: skip
        else:
            for q in ("psd", "srs", "band_rms"):
                lv = levels[q][ch.name]
                entry[q] = {"frequency_hz": lv.frequency, "p50": lv.p50, "p95_50": lv.p95_50, "max": lv.maximum,
                            "k": lv.k}  # fmt: skip
        out["channels"][ch.name] = entry
    out["notes"] = list(spec_notes) + env.notes
    return out


def recover(prepared, history, channels: list[Channel]) -> np.ndarray:
    """(samples, C) each channel's acceleration in model units from a history's η̈ (one product per
    channel, so a channel's numbers do not depend on which others are asked for)."""
    return _recovered(history, recovery_matrix(prepared, channels))


def _recovered(history, A: np.ndarray) -> np.ndarray:
    return np.column_stack([history.eta_ddot @ row for row in A])


def recovery_matrix(prepared, channels: list[Channel]) -> np.ndarray:
    """(C, n): channel accelerations = A η̈. Refuses, naming the field, what the ride cannot recover."""
    from solver.ride.formulation import is_spatial

    if not channels:
        raise RideInputError("environment.grids", "name at least one grid")
    for ch in channels:
        if ch.direction not in DIRECTIONS:
            raise RideInputError("environment.directions", f"must be x, y or z, got {ch.direction!r}")
    if is_spatial(prepared):
        system = prepared.system
        grids = list(system.grids)
        for ch in channels:
            if ch.grid not in grids:
                raise RideInputError("environment.grids", f"grid {ch.grid} is not in the model")
        return system.basis[[6 * grids.index(ch.grid) + DIRECTIONS.index(ch.direction) for ch in channels]]
    if prepared.spec.integrator.method != "sledyne":
        raise RideInputError(
            "integrator.method", "environments need uniform steps: the sledyne integrator, not converged mode"
        )
    grids = list(prepared.modal.grids or [])
    for ch in channels:
        if ch.direction != "z":
            raise RideInputError(
                "environment.directions",
                f"the planar ride (formulation: thesis) has vertical accelerations only, not {ch.direction!r}",
            )
        if ch.grid not in grids:
            raise RideInputError(
                "environment.grids",
                f"grid {ch.grid} is not a mass point of the planar model (its mass points: {grids})",
            )
    return prepared.system.node_matrix[[grids.index(ch.grid) for ch in channels]]


def ride_environments(prepared, channels: list[Channel], settings: EnvironmentSettings = EnvironmentSettings(),
                      *, threads: int | None = None, number_from: int = 0) -> RideEnvironments:  # fmt: skip
    """Ride every realization of the prepared spec with full-rate histories, a few at a time, and
    process each channel's record; realizations that diverge are left out and noted. The
    realizations are numbered from ``number_from`` (a study case's chunk starts there)."""
    A = recovery_matrix(prepared, channels)  # refuses before anything is ridden
    g = _gravity(prepared)
    R = prepared.profile.n_realizations
    step = CHUNK[prepared.spec.resolved_formulation]
    records, kept, notes, rate = [], [], [], None
    for start in range(0, R, step):
        for r, history, h in _ridden(prepared, range(start, min(start + step, R)), threads):
            if history is None:
                notes.append(f"realization {number_from + r} diverged: left out")
                continue
            rate = 1.0 / h
            records.append(_recovered(history, A).T / g)  # (C, samples) in g
            kept.append(number_from + r)
    if not records:
        raise RideInputError("realizations", "every realization diverged: there is no environment")
    s = spectra(np.stack(records), rate, settings)
    return RideEnvironments(channels, kept, rate, s, notes + list(s.notes))


def combined(parts: list[RideEnvironments]) -> RideEnvironments:
    """The environments of several chunks of one case (same channels and settings) as one ensemble."""
    first = parts[0]

    def stacked(name):
        return np.concatenate([getattr(p.spectra, name) for p in parts])

    names = ("psd", "rms", "band_rms", "srs_positive", "srs_negative", "peak")
    spectra_all = replace(first.spectra, **{n: stacked(n) for n in names})
    kept = [r for p in parts for r in p.realizations]
    notes = list(dict.fromkeys(n for p in parts for n in p.notes))
    return RideEnvironments(first.channels, kept, first.sample_rate, spectra_all, notes)


def _gravity(prepared) -> float:
    from solver.units import unit_system

    u = prepared.system.units
    return (unit_system(u) if isinstance(u, str) else u).gravity


def _ridden(prepared, realizations: range, threads):
    """(r, full-rate history or None if it diverged, step h) for each realization of the range."""
    from solver.ride.formulation import is_spatial

    kw = prepared.ride_kwargs()
    if is_spatial(prepared):
        from solver.rail.profile import RailProfile
        from solver.ride.spatial.ride import simulate

        p = prepared.profile
        part = slice(realizations.start, realizations.stop)
        sub = RailProfile(p.kind, p.spacing, p.heights[part], p.tracks, p.seeds[part], p.notes)
        ens, hist = simulate(prepared.system, sub, history_every=1, threads=threads, lanes=1, **kw)
        return [(r, None if ens.status[i] else hist[i], ens.step) for i, r in enumerate(realizations)]
    from solver.ride.driver import simulate

    ens, hist = simulate(prepared.system, prepared.profile, realizations=list(realizations), history_every=1,
                         threads=threads, lanes=1, **kw)  # fmt: skip
    step = ens.integration.step
    return [(r, None if ens.status[i] else hist[i], step) for i, r in enumerate(realizations)]


@dataclass
class TestComparison:
    """A measured record against the ensemble's levels at one channel, per 1/3-octave band in dB."""

    channel: str
    record: AccelerationRecord
    spectra: Spectra
    srs_margins: list  # levels.BandMargin against P95/50
    psd_margins: list


def compare_record(env: RideEnvironments, channel: str, record: AccelerationRecord,
                   settings: EnvironmentSettings) -> TestComparison:  # fmt: skip
    """Process ``record`` (in g) with the ride's own natural frequencies and bands, and compare its
    SRS and PSD with the ensemble's P95/50 band by band (the test PSD interpolated, linearly in
    log-log, onto the ride's frequency lines, where the two Welch grids differ)."""
    if record.unit != "g":
        raise RideInputError("test.unit", f"the record must be in g (convert it when reading), got {record.unit!r}")
    fixed = EnvironmentSettings(settings.welch, settings.q, settings.octave, float(env.spectra.srs_frequency[0]),
                                float(env.spectra.srs_frequency[-1]), settings.residual, settings.band_octave)  # fmt: skip
    s = spectra(record.values, record.sample_rate, fixed)
    srs_level = env.levels("srs")[channel]
    psd_level = env.levels("psd")[channel]
    bands = [(b.lo, b.hi) for b in env.spectra.bands]
    if srs_level is None or psd_level is None:
        raise RideInputError("realizations", "a comparison with P95/50 needs at least two realizations")
    srs_test = np.interp(srs_level.frequency, s.srs_frequency, s.srs_maximax)
    f = psd_level.frequency[psd_level.frequency > 0]
    lines = (s.psd > 0) & (s.psd_frequency > 0)
    psd_test = np.exp(np.interp(np.log(f), np.log(s.psd_frequency[lines]), np.log(s.psd[lines])))
    return TestComparison(
        channel, record, s,
        compare_db(srs_level.frequency, srs_test, srs_level.p95_50, bands, "srs"),
        compare_db(f, psd_test, psd_level.p95_50[psd_level.frequency > 0], bands, "psd"),
    )  # fmt: skip
