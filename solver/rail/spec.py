"""``ProfileSpec``: what rail to ride, as validated input; ``build_profile``: the rail itself.

A profile spec is one of four kinds (a pydantic union discriminated on ``kind``):

* ``sledyne``    — thesis §IV, eqs. (42)–(43): measured segments in random order, per rail;
* ``montecarlo`` — thesis §IV, Table 1: inverse-transform draws, per slipper or per rail;
* ``psd``        — FRA class 1–6 or a user's one-sided PSD, random-phase synthesis;
* ``measured``   — a ``station,right,left`` survey (file or inline rows), resampled.

Every kind takes ``rails``: ``"dual"`` (the default: tracks "right", "left") or ``"monorail"``
(one track "rail" that every slipper rides). The PSD kind's optional ``alignment`` and a
measured survey's alignment columns add the lateral tracks "<rail>.alignment" after the
vertical ones (docs/rail-roughness.md §8).

Everything is in the model's length unit (the unit system comes with the model, the spec is
unit-free); velocities in length/s. The spec is self-contained and JSON-schema-able because the
ride spec and the HTTP API embed it.

Randomness: a random kind's numbers depend only on the spec and its seed. The seed is an integer
entropy for ``np.random.SeedSequence``; if none is given one is drawn and recorded in the
profile's ``seeds``. A single profile uses ``SeedSequence(entropy)`` itself; realization i of an
ensemble uses the spawned child ``SeedSequence(entropy, spawn_key=(i,))``, so any realization can
be rebuilt alone — pass ``seed=profile.seeds[i]`` (or ``first_realization=i``).
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationInfo, field_validator, model_validator

from solver.rail import measured as measured_mod
from solver.rail import psd as psd_mod
from solver.rail import psd_build
from solver.rail.grid import RunGrid, station_grid, thesis_grid
from solver.rail.montecarlo import TRACKS as MC_TRACKS
from solver.rail.montecarlo import montecarlo_heights
from solver.rail.profile import MONORAIL, HeightsBuffer, RailProfile, SeedRecord, heights_array
from solver.rail.psd_build import alignment_band as alignment_band
from solver.rail.psd_build import alignment_plan as alignment_plan
from solver.rail.psd_build import psd_band as psd_band
from solver.rail.psd_build import psd_heights_for as psd_heights_for
from solver.rail.psd_build import psd_plan as psd_plan
from solver.rail.psd_build import rail_names
from solver.rail.reconstruct import MeasurementSet, load_reconstructed
from solver.rail.sledyne_profile import sledyne_heights
from solver.rail.streams import ALIGNMENT_STREAM as ALIGNMENT_STREAM
from solver.rail.streams import child_states, root_state_numpy
from solver.rail.streams import seed_states as seed_states
from solver.rail.table1 import ASSUMED_VMAX_INCHES, Histogram, table1
from solver.units import UnitSystem, unit_system

PositiveLength = Annotated[float, Field(gt=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

SEED_DESCRIPTION = (
    "Integer entropy of the numpy SeedSequence the profile is drawn from (>= 0). Omitted: one is "
    "drawn and recorded in the profile. Realization i of an ensemble uses SeedSequence(seed, spawn_key=(i,))."
)
VMAX_DESCRIPTION = (
    "V_max, the normalizing maximum |V_i| of the measurement set, in the model's length unit: heights are "
    "(V_i / V_max) * vmax. Required: the thesis does not give it. The thesis examples use the value "
    "inferred from the thesis's own tables (examples/calibrate_thesis.yaml); without a source "
    f"(vmax_source) `sledyne profile` ASSUMES {ASSUMED_VMAX_INCHES} in."
)
VMAX_SOURCE_DESCRIPTION = (
    "Where vmax comes from (a measurement, a calibration and its interval), in words: carried into the "
    "profile's notes beside the value, so every result that rests on it says so."
)


RAILS_DESCRIPTION = (
    "'dual' (default): two rails, tracks right and left (F1, A1 ride right; F2, A2 left). 'monorail': one rail, "
    "track 'rail', that every slipper rides."
)
Rails = Literal["dual", "monorail"]


def _vmax_note(spec) -> str:
    note = f"vmax = {spec.vmax:g} (model length)"
    return f"{note}: {spec.vmax_source}" if spec.vmax_source else note


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SledyneProfileSpec(_Spec):
    """The original SLEDYNE profile (§IV, eqs. 42–43): segments drawn by J = ⌊10y + 1⌋, one per rail."""

    kind: Literal["sledyne"] = Field("sledyne", description="Profile kind: the original SLEDYNE segment profile.")
    vmax: PositiveLength = Field(description=VMAX_DESCRIPTION)
    vmax_source: str | None = Field(None, min_length=1, max_length=400, description=VMAX_SOURCE_DESCRIPTION)
    seed: int | None = Field(None, ge=0, description=SEED_DESCRIPTION)
    rails: Rails = Field(
        "dual", description=RAILS_DESCRIPTION + " A monorail's rail is drawn as the dual profile's right rail."
    )
    segments: list[list[FiniteFloat]] | None = Field(
        None,
        description=(
            "Your own normalized measurement set (V_i / V_max, each in [-1, 1]) split into segments, each "
            "starting at 0 as in the thesis; segment J = floor(n_segments * y + 1). Omitted: the RECONSTRUCTED "
            "430-point Holloman set (solver/data/holloman_reconstructed.json)."
        ),
    )

    @field_validator("segments")
    @classmethod
    def _segments_ok(cls, v):
        if v is None:
            return v
        if len(v) < 1:
            raise ValueError("segments: give at least one segment")
        for i, seg in enumerate(v, start=1):
            if len(seg) < 1:
                raise ValueError(f"segments: segment {i} is empty")
            bad = [x for x in seg if abs(x) > 1.0]
            if bad:
                raise ValueError(f"segments: segment {i} has values outside [-1, 1] (normalized by V_max): {bad[:3]}")
        return v


class HistogramSpec(_Spec):
    """A rail-roughness histogram: interval values VAL_j and counts FREQ_j (Table 1's columns 2–3)."""

    val: list[FiniteFloat] = Field(description="VAL_j, the normalized value assigned to interval j (in [-1, 1]).")
    freq: list[Annotated[int, Field(ge=0)]] = Field(
        description="FREQ_j, the number of measurements in interval j; P_j = FREQ_j / sum(FREQ)."
    )

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.val) != len(self.freq) or len(self.val) < 1:
            raise ValueError("histogram: val and freq must be non-empty lists of the same length")
        if any(abs(x) > 1.0 for x in self.val):
            raise ValueError("histogram: val must lie in [-1, 1] (normalized by V_max)")
        if not 2 <= sum(self.freq) <= 65535:
            raise ValueError("histogram: the counts must sum to between 2 and 65535")
        return self

    def to_histogram(self) -> Histogram:
        v = np.asarray(self.val, dtype=float)
        return Histogram(v, v, v, self.freq, "user histogram")


class MonteCarloProfileSpec(_Spec):
    """The Monte Carlo profile (§IV, Table 1): independent inverse-transform draws at every station."""

    kind: Literal["montecarlo"] = Field("montecarlo", description="Profile kind: Table 1 inverse-transform draws.")
    vmax: PositiveLength = Field(description=VMAX_DESCRIPTION)
    vmax_source: str | None = Field(None, min_length=1, max_length=400, description=VMAX_SOURCE_DESCRIPTION)
    seed: int | None = Field(None, ge=0, description=SEED_DESCRIPTION)
    rails: Rails = Field("dual", description=RAILS_DESCRIPTION)
    correlation: Literal["slipper", "rail"] = Field(
        "slipper",
        description=(
            "'slipper' (the thesis; the default on two rails): an independent profile for each slipper, tracks "
            "F1, F2, A1, A2. 'rail' (the only choice, and the default, on a monorail): one profile per rail, tracks "
            "right, left (a monorail: rail), so the aft slipper meets what the forward slipper met l earlier."
        ),
    )
    histogram: HistogramSpec | None = Field(None, description="Your own histogram; omitted: the thesis's Table 1.")

    @model_validator(mode="before")
    @classmethod
    def _monorail_correlation(cls, data):
        if isinstance(data, dict) and data.get("rails") == "monorail" and "correlation" not in data:
            data = {**data, "correlation": "rail"}
        return data

    @field_validator("correlation")
    @classmethod
    def _slipper_needs_two_rails(cls, v, info: ValidationInfo):
        if info.data.get("rails") == "monorail" and v == "slipper":
            raise ValueError(
                "correlation 'slipper' (an independent profile for each of F1, F2, A1, A2) is for two rails; "
                "a monorail (rails: monorail) takes correlation 'rail', one track 'rail' for every slipper"
            )
        return v

    @property
    def tracks(self) -> tuple[str, ...]:
        return (MONORAIL,) if self.rails == "monorail" else MC_TRACKS[self.correlation]


def _check_spectrum(where: str, fra_class, psd_table, wavelength_min, wavelength_max) -> None:
    if (fra_class is None) == (psd_table is None):
        raise ValueError(f"{where}: give exactly one of fra_class and psd_table")
    if psd_table is not None:
        w = [r[0] for r in psd_table]
        if len(w) < 2 or any(b <= a for a, b in itertools.pairwise(w)):
            field = "psd_table" if where == "psd" else f"{where}.psd_table"
            raise ValueError(f"{field}: needs at least 2 rows with strictly increasing omega")
    if None not in (wavelength_min, wavelength_max) and not wavelength_min < wavelength_max:
        raise ValueError(f"{where}: wavelength_min must be shorter than wavelength_max")


class AlignmentSpec(_Spec):
    """The rails' lateral (alignment) irregularity of a PSD profile: its own spectrum and coherence."""

    fra_class: int | None = Field(
        None,
        ge=1,
        le=6,
        description=(
            "FRA track class 1-6: alignment PSD S = 0.25 Aa Oc^2 / (O^2 (O^2 + Oc^2)), Oc = 0.8245 rad/m, Aa in "
            "cm^2 rad/m (3.3634, 1.2107, 0.4128, 0.3027, 0.0762, 0.0339 for classes 1-6), one-sided in rad/m "
            "(docs/rail-roughness.md). Give this or psd_table."
        ),
    )
    psd_table: list[tuple[PositiveLength, PositiveLength]] | None = Field(
        None,
        description=(
            "Your own one-sided alignment PSD as [omega, S] rows: omega in rad per model length unit (increasing), "
            "S in length^2 / (rad/length); log-log interpolation, zero outside. Give this or fra_class."
        ),
    )
    wavelength_min: PositiveLength | None = Field(
        None,
        description=(
            "Shortest alignment wavelength (model length). Default: the profile's wavelength_min if given, else "
            "1.524 m (FRA) or the table's range."
        ),
    )
    wavelength_max: PositiveLength | None = Field(
        None,
        description=(
            "Longest alignment wavelength (model length). Default: the profile's wavelength_max if given, else "
            "304.8 m (FRA) or the table's range."
        ),
    )
    coherence: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description=(
            "Coherency of the two rails' alignments at every wavenumber (0 independent, 1 identical: the rails "
            "move sideways together, the gauge stays constant). Independent of the vertical coherence."
        ),
    )

    @model_validator(mode="after")
    def _one_spectrum(self):
        _check_spectrum("alignment", self.fra_class, self.psd_table, self.wavelength_min, self.wavelength_max)
        return self

    def spectrum(self, units: UnitSystem) -> psd_mod.Spectrum:
        if self.fra_class is not None:
            return psd_mod.FraSpectrum(self.fra_class, units.metres_per_length, "alignment")
        w, s = zip(*self.psd_table, strict=True)
        return psd_mod.TableSpectrum(w, s)


class PsdProfileSpec(_Spec):
    """Random-phase synthesis of a one-sided PSD: an FRA class 1–6 spectrum or your own table."""

    kind: Literal["psd"] = Field("psd", description="Profile kind: PSD synthesis (beyond the thesis).")
    seed: int | None = Field(None, ge=0, description=SEED_DESCRIPTION)
    rails: Rails = Field(
        "dual", description=RAILS_DESCRIPTION + " A monorail's rail is drawn as the dual profile's right rail."
    )
    fra_class: int | None = Field(
        None,
        ge=1,
        le=6,
        description=(
            "FRA track class 1-6: vertical-profile PSD S = 0.25 Av Oc^2 / (O^2 (O^2 + Oc^2)), Oc = 0.8245 rad/m, "
            "Av in cm^2 rad/m, one-sided in rad/m (docs/rail-roughness.md). Give this or psd_table."
        ),
    )
    psd_table: list[tuple[PositiveLength, PositiveLength]] | None = Field(
        None,
        description=(
            "Your own one-sided PSD as [omega, S] rows: omega in rad per model length unit (increasing), S in "
            "length^2 / (rad/length); log-log interpolation, zero outside. Give this or fra_class."
        ),
    )
    wavelength_min: PositiveLength | None = Field(
        None,
        description="Shortest wavelength synthesized (model length). Default: 1.524 m (FRA) or the table's range.",
    )
    wavelength_max: PositiveLength | None = Field(
        None,
        description="Longest wavelength synthesized (model length). Default: 304.8 m (FRA) or the table's range.",
    )
    coherence: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="Left/right rail coherency at every wavenumber (0 independent, 1 identical rails).",
    )
    random_amplitude: bool = Field(
        False,
        description="Rayleigh-distributed amplitudes (Gaussian process) instead of Shinozuka's fixed amplitudes.",
    )
    spacing: PositiveLength | None = Field(
        None, description="Station spacing (model length). Default: the SLEDYNE grid of eqs. (42)-(43)."
    )
    alignment: AlignmentSpec | None = Field(
        None,
        description=(
            "The rails' lateral (alignment) irregularity: tracks right.alignment, left.alignment (a monorail: "
            "rail.alignment) after the vertical ones, from their own random streams, so the vertical tracks are "
            "the same with or without it. Omitted: rails straight sideways."
        ),
    )

    @model_validator(mode="after")
    def _one_spectrum(self):
        _check_spectrum("psd", self.fra_class, self.psd_table, self.wavelength_min, self.wavelength_max)
        return self

    @field_validator("coherence")
    @classmethod
    def _one_rail_no_coherence(cls, v, info: ValidationInfo):
        if info.data.get("rails") == "monorail" and v != 0.0:
            raise ValueError("a monorail (rails: monorail) has one rail: coherence between rails must stay 0")
        return v

    @field_validator("alignment")
    @classmethod
    def _one_rail_no_alignment_coherence(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("rails") == "monorail" and v.coherence != 0.0:
            raise ValueError(
                "alignment.coherence: a monorail (rails: monorail) has one rail: coherence between rails must stay 0"
            )
        return v

    def spectrum(self, units: UnitSystem) -> psd_mod.Spectrum:
        if self.fra_class is not None:
            return psd_mod.FraSpectrum(self.fra_class, units.metres_per_length)
        w, s = zip(*self.psd_table, strict=True)
        return psd_mod.TableSpectrum(w, s)


class MeasuredProfileSpec(_Spec):
    """A measured survey of the rails, resampled to the run's stations (straight lines between points)."""

    kind: Literal["measured"] = Field("measured", description="Profile kind: a measured station,right,left survey.")
    rails: Rails = Field("dual", description=RAILS_DESCRIPTION + " Sets which columns the survey must have.")
    path: str | None = Field(
        None,
        description=(
            "CSV file (model length units) with the header station,right,left or "
            "station,right,left,right_alignment,left_alignment; a monorail station,rail or station,rail,rail_alignment. "
            "Give this or rows."
        ),
    )
    rows: list[Annotated[list[FiniteFloat], Field(min_length=2, max_length=5)]] | None = Field(
        None,
        description=(
            "Inline rows (model length units): [station, right, left] or [station, right, left, right_alignment, "
            "left_alignment]; a monorail [station, rail] or [station, rail, rail_alignment]. Give this or path."
        ),
    )
    start: FiniteFloat | None = Field(
        None, description="Survey station where the run's track position 0 lies. Default: the first survey station."
    )
    spacing: PositiveLength | None = Field(
        None, description="Station spacing (model length). Default: the SLEDYNE grid of eqs. (42)-(43)."
    )

    @field_validator("rows")
    @classmethod
    def _rows_ok(cls, v, info: ValidationInfo):
        if v is not None and "rails" in info.data:
            measured_mod.from_rows(v, info.data["rails"])  # row-numbered messages at the boundary
        return v

    @model_validator(mode="after")
    def _one_source(self):
        if (self.path is None) == (self.rows is None):
            raise ValueError("measured: give exactly one of path and rows")
        return self

    def survey(self) -> measured_mod.Survey:
        if self.path is not None:
            return measured_mod.read_csv(self.path, self.rails)
        return measured_mod.from_rows(self.rows, self.rails)


ProfileSpec = Annotated[
    SledyneProfileSpec | MonteCarloProfileSpec | PsdProfileSpec | MeasuredProfileSpec,
    Field(discriminator="kind"),
]
PROFILE_SPEC = TypeAdapter(ProfileSpec)
KINDS = ("sledyne", "montecarlo", "psd", "measured")


def parse_profile_spec(data) -> SledyneProfileSpec | MonteCarloProfileSpec | PsdProfileSpec | MeasuredProfileSpec:
    """Validate a dict (e.g. from JSON/YAML) into its ProfileSpec kind."""
    if isinstance(data, BaseModel):
        return data
    return PROFILE_SPEC.validate_python(data)


def profile_spec_schema() -> dict:
    return PROFILE_SPEC.json_schema()


# --- building -------------------------------------------------------------------------------


def resolve_seed(spec_seed: int | None, seed: int | SeedRecord | None) -> SeedRecord:
    """The root seed: an explicit ``seed`` argument, else the spec's, else freshly drawn entropy."""
    if isinstance(seed, SeedRecord):
        return seed
    if seed is not None:
        if int(seed) < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        return SeedRecord(int(seed))
    if spec_seed is not None:
        return SeedRecord(int(spec_seed))
    return SeedRecord(int(np.random.SeedSequence().entropy))


def realization_streams(
    root: SeedRecord, n_realizations: int, first_realization: int | None
) -> tuple[np.ndarray, tuple[SeedRecord, ...]]:
    """PCG64 states and seed records: the root itself (single profile) or children first … first+n−1."""
    if n_realizations < 1:
        raise ValueError(f"n_realizations must be >= 1, got {n_realizations}")
    if first_realization is None and n_realizations == 1:
        return root_state_numpy(root.entropy, root.spawn_key), (root,)
    first = first_realization or 0
    states = child_states(root.entropy, root.spawn_key, first, n_realizations)
    seeds = tuple(SeedRecord(root.entropy, (*root.spawn_key, first + i)) for i in range(n_realizations))
    return states, seeds


def run_grid(
    *,
    velocity: float | None,
    duration: float | None,
    units: UnitSystem,
    slipper_offset_forward: float,
    stations: int | None,
    travel: float | None,
    spacing: float | None = None,
) -> RunGrid:
    """The stations: eqs. (42)–(43) from the run, or ``stations`` at ``spacing`` (default 1/1.2 ft).

    A kind with its own ``spacing`` keeps the run's coverage: stations from 0 up to at least
    X_T of eq. (42) and v·t_f + ℓ.
    """
    if stations is not None:
        return station_grid(int(stations), units=units, spacing=spacing)
    g = thesis_grid(
        velocity=velocity, duration=duration, units=units, slipper_offset_forward=slipper_offset_forward, travel=travel
    )
    if spacing is None:
        return g
    need = max(g.x_total, g.travel + slipper_offset_forward)
    n = math.ceil(need / spacing - 1e-9) + 1
    note = f"{n} stations at spacing {spacing:.6g} cover max(X_T, v t_f + l) = {need:.6g}"
    return RunGrid(n, spacing, g.travel, g.x_total, None, (note,))


def measurement_set(spec: SledyneProfileSpec) -> MeasurementSet:
    if spec.segments is None:
        return load_reconstructed()
    return MeasurementSet(tuple(np.asarray(s, dtype=float) for s in spec.segments), "user segments")


def build_profile(
    spec,
    *,
    velocity: float | None = None,
    duration: float | None = None,
    units: str | UnitSystem,
    slipper_offset_forward: float = 0.0,
    n_realizations: int = 1,
    seed: int | SeedRecord | None = None,
    first_realization: int | None = None,
    stations: int | None = None,
    travel: float | None = None,
    buffer: HeightsBuffer | None = None,
) -> RailProfile:
    """Build the rail profile(s) a spec describes, for a run or a station count.

    velocity (length/s, constant) and duration (s) size the profile by eqs. (42)–(43); ``travel``
    replaces v·t_f for a run with a velocity table; ``stations`` gives a bare station count
    instead. ``slipper_offset_forward`` is ℓ (length): the profile is extended, with a note, if
    the forward slippers would run past its end. ``n_realizations`` > 1 (or any
    ``first_realization``) builds an ensemble of spawned children, realizations
    ``first_realization … + n − 1``. ``seed`` overrides the spec's seed; a :class:`SeedRecord`
    (e.g. ``profile.seeds[i]``) rebuilds exactly that stream. ``buffer``: where to build the random
    kinds' heights (a worker's, lent chunk after chunk), else a new array.
    """
    spec = parse_profile_spec(spec)
    u = unit_system(units) if isinstance(units, str) else units
    grid = run_grid(
        velocity=velocity, duration=duration, units=u, slipper_offset_forward=slipper_offset_forward,
        stations=stations, travel=travel, spacing=getattr(spec, "spacing", None),
    )  # fmt: skip
    n = grid.n_stations
    notes = list(grid.notes)

    if spec.kind == "measured":
        survey = spec.survey()
        h = measured_mod.resample(survey, n, grid.spacing, spec.start)
        heights = np.broadcast_to(h, (n_realizations, *h.shape))
        notes.append(
            f"measured profile from {survey.source} ({', '.join(survey.columns)}), resampled by straight lines "
            f"at {n} stations"
        )
        return RailProfile("measured", grid.spacing, heights, survey.tracks, (), tuple(notes))

    root = resolve_seed(spec.seed, seed)
    states, seeds = realization_streams(root, n_realizations, first_realization)
    notes.append(
        f"seed: SeedSequence(entropy={root.entropy}, spawn_key={root.spawn_key})"
        + (
            ""
            if len(seeds) == 1 and seeds[0] == root
            else f", realizations use spawn_key + (i,), i = {seeds[0].spawn_key[-1]} …"
        )
    )

    if spec.kind == "sledyne":
        mset = measurement_set(spec)
        rails = rail_names(spec.rails)
        out = heights_array((states.shape[0], len(rails), n), buffer)
        heights, _ = sledyne_heights(mset, spec.vmax, n, states, n_rails=len(rails), out=out)
        notes.extend(mset.notes)
        order = "right rail then left" if spec.rails == "dual" else "one rail (a monorail)"
        notes.append(
            f"SLEDYNE profile (eqs. 42-43): {len(mset.segments)} segments, J = floor({len(mset.segments)} y + 1), {order}"
        )
        notes.append(_vmax_note(spec))
        return RailProfile("sledyne", grid.spacing, heights, rails, seeds, tuple(notes))

    if spec.kind == "montecarlo":
        hist = spec.histogram.to_histogram() if spec.histogram is not None else table1()
        tracks = spec.tracks
        out = heights_array((states.shape[0], len(tracks), n), buffer)
        heights = montecarlo_heights(hist, spec.vmax, len(tracks), n, states, out=out)
        src = "Table 1 (thesis)" if spec.histogram is None else "a user histogram"
        per = spec.correlation if spec.rails == "dual" else "rail (a monorail)"
        notes.append(f"Monte Carlo profile: inverse transform of {src}, P_j = FREQ_j/{hist.total} exactly, per {per}")
        notes.append(_vmax_note(spec))
        return RailProfile("montecarlo", grid.spacing, heights, tracks, seeds, tuple(notes))

    # psd
    heights, tracks, psd_notes = psd_build.psd_profile(spec, u, grid, states, seeds, buffer)
    notes.extend(psd_notes)
    return RailProfile("psd", grid.spacing, heights, tracks, seeds, tuple(notes))
