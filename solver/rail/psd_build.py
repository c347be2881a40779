"""Building a PSD profile from its spec: the bands, the synthesis plans and the tracks.

The vertical tracks (one per rail) come from each realization's own stream; the alignment
tracks, when the spec has an ``alignment``, from the realization's alignment stream (its seed
with ``spawn_key + (ALIGNMENT_STREAM,)``, :mod:`solver.rail.streams`), so adding alignment leaves
the vertical tracks bit for bit as they were. ``spec`` below is a ``PsdProfileSpec``
(:mod:`solver.rail.spec`). Formulas and sources: docs/rail-roughness.md §6 and §8.1.
"""

from __future__ import annotations

import math

import numpy as np

from solver.rail import psd as psd_mod
from solver.rail.grid import RunGrid
from solver.rail.profile import DUAL_RAILS, MONORAIL, HeightsBuffer, alignment_track, heights_array
from solver.rail.streams import ALIGNMENT_STREAM, ALIGNMENT_SUFFIX, seed_states
from solver.units import UnitSystem


def rail_names(rails: str) -> tuple[str, ...]:
    """The rails of a layout: ("right", "left") or ("rail",)."""
    return (MONORAIL,) if rails == "monorail" else DUAL_RAILS


def psd_profile(
    spec, u: UnitSystem, grid: RunGrid, states: np.ndarray, seeds, buffer: HeightsBuffer | None = None
) -> tuple[np.ndarray, tuple, list]:
    """(heights (realizations, tracks, stations), track names, notes) of a PSD spec.

    ``states``: the realizations' PCG64 states; ``seeds``: their seed records (the alignment
    streams are derived from them); ``buffer``: where to build the heights (else a new array)."""
    n = grid.n_stations
    notes = []
    rails = rail_names(spec.rails)
    p = psd_plan(spec, u, grid)
    tracks = rails
    if spec.alignment is None:
        heights = psd_heights_for(spec, p, states, out=heights_array((states.shape[0], len(rails), n), buffer))
    else:
        tracks = (*rails, *(alignment_track(r) for r in rails))
        heights = heights_array((states.shape[0], len(tracks), n), buffer)
        psd_heights_for(spec, p, states, out=heights[:, : len(rails)])
    notes.extend(p.notes)
    notes.append(
        f"PSD profile: {spec.spectrum(u).description}; wavelengths {2 * math.pi / p.band[1]:.6g} … "
        f"{2 * math.pi / p.band[0]:.6g}; target variance {p.target_variance:.6g} length^2; coherence {spec.coherence}"
        + ("; one rail (a monorail)" if spec.rails == "monorail" else "")
    )
    if spec.alignment is not None:
        a = alignment_plan(spec, u, grid)
        psd_mod.psd_heights(
            a, seed_states(seeds, ALIGNMENT_SUFFIX), coherence=spec.alignment.coherence,
            random_amplitude=spec.random_amplitude, n_tracks=len(rails), out=heights[:, len(rails) :],
        )  # fmt: skip
        notes.extend(f"alignment: {note}" for note in a.notes)
        notes.append(
            f"PSD alignment: {spec.alignment.spectrum(u).description}; wavelengths {2 * math.pi / a.band[1]:.6g} … "
            f"{2 * math.pi / a.band[0]:.6g}; target variance {a.target_variance:.6g} length^2; coherence "
            f"{spec.alignment.coherence}; random streams: each realization's seed with spawn_key + "
            f"({ALIGNMENT_STREAM},)"
        )
    return heights, tracks, notes


def _band(fra_class, psd_table, wavelength_min, wavelength_max, units: UnitSystem, spacing: float):
    notes = []
    if fra_class is not None:
        lo_d, hi_d = (x / units.metres_per_length for x in psd_mod.FRA_BAND_M)
    else:
        lo_d, hi_d = 2 * math.pi / psd_table[-1][0], 2 * math.pi / psd_table[0][0]
    lo = wavelength_min if wavelength_min is not None else lo_d
    hi = wavelength_max if wavelength_max is not None else hi_d
    if wavelength_min is None and lo < 2 * spacing:
        notes.append(f"default shortest wavelength {lo:.6g} raised to two station spacings {2 * spacing:.6g}")
        lo = 2 * spacing
    if not lo < hi:
        raise ValueError(f"psd: empty wavelength band {lo:.6g} … {hi:.6g}")
    return lo, hi, notes


def psd_band(spec, units: UnitSystem, spacing: float) -> tuple[float, float, list[str]]:
    """The wavelength band (model length): the spec's, else FRA's 1.524–304.8 m or the table's range."""
    return _band(spec.fra_class, spec.psd_table, spec.wavelength_min, spec.wavelength_max, units, spacing)


def alignment_band(spec, units: UnitSystem, spacing: float) -> tuple[float, float, list[str]]:
    """The alignment's band: its own wavelengths, else the profile's given ones, else its spectrum's default."""
    a = spec.alignment
    wmin = a.wavelength_min if a.wavelength_min is not None else spec.wavelength_min
    wmax = a.wavelength_max if a.wavelength_max is not None else spec.wavelength_max
    return _band(a.fra_class, a.psd_table, wmin, wmax, units, spacing)


def _plan(spectrum, band, grid: RunGrid) -> psd_mod.SynthesisPlan:
    lo, hi, notes = band
    p = psd_mod.plan(spectrum, grid.n_stations, grid.spacing, lo, hi)
    return psd_mod.SynthesisPlan(**{**p.__dict__, "notes": (*notes, *p.notes)})


def psd_plan(spec, units: UnitSystem, grid: RunGrid) -> psd_mod.SynthesisPlan:
    return _plan(spec.spectrum(units), psd_band(spec, units, grid.spacing), grid)


def alignment_plan(spec, units: UnitSystem, grid: RunGrid) -> psd_mod.SynthesisPlan:
    """The alignment tracks' synthesis plan (the spec must have an ``alignment``)."""
    if spec.alignment is None:
        raise ValueError("psd: this profile has no alignment")
    return _plan(spec.alignment.spectrum(units), alignment_band(spec, units, grid.spacing), grid)


def psd_heights_for(spec, p: psd_mod.SynthesisPlan, states: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The vertical tracks (one per rail) of a PSD spec from the realizations' streams."""
    return psd_mod.psd_heights(
        p, states, coherence=spec.coherence, random_amplitude=spec.random_amplitude,
        n_tracks=len(rail_names(spec.rails)), out=out,
    )  # fmt: skip
