"""The calibration spec (docs/calibration.md, "The spec"): the ride, its cases, the parameters to infer
with their bounds and scales, the observations, the estimator, the headline interval's method and the
optimizer's settings, validated; an invalid spec is a ``RideInputError`` naming its first bad field."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from solver.ride.calibrate_observe import QUANTITIES
from solver.ride.errors import RideInputError

MIN_REALIZATIONS = 8
KS_CAVEAT = (
    "few observations, from the same rides (not independent), and the parameters were fitted to them: "
    "the test has little power and its p-value is optimistic"
)
DEFAULT_SEED = 0


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ParameterSpec(_Spec):
    path: str = Field(min_length=1, description="dotted path into the ride spec, e.g. profile.vmax")
    bounds: tuple[float, float] = Field(description="[low, high], in the spec's units")
    scale: Literal["linear", "log"] = Field("linear", description="search and profile grid in the value or its log")
    start: float | None = Field(
        None, description="a first guess (differential evolution's x0; default: the ride's value)"
    )

    @model_validator(mode="after")
    def _bounds(self):
        lo, hi = self.bounds
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds {list(self.bounds)} must be finite with low < high")
        if self.scale == "log" and lo <= 0:
            raise ValueError(f"bounds {list(self.bounds)}: scale log needs a positive low bound")
        return self

    def value(self, u: float) -> float:
        """The parameter at u ∈ [0, 1] of the search coordinate."""
        lo, hi = self.bounds
        if self.scale == "log":
            return float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))
        return float(lo + u * (hi - lo))

    def coordinate(self, value: float) -> float:
        lo, hi = self.bounds
        if self.scale == "log":
            return (math.log(value) - math.log(lo)) / (math.log(hi) - math.log(lo))
        return (value - lo) / (hi - lo)


class RecordSpec(_Spec):
    file: str = Field(min_length=1, description="CSV: a time column and channels (solver.environment.records)")
    column: str = Field(min_length=1, description="the channel's header")
    unit: str = Field("g", description="g or a model acceleration unit (in/s^2, ft/s^2, m/s^2, mm/s^2)")
    time_column: str | None = Field(None, description="default: the first column")


class ObservationSpec(_Spec):
    quantity: Literal["peak_force", "zdd", "thetadd", "strain_energy", "grms", "srs"] = Field(
        description="; ".join(f"{k}: {v}" for k, v in QUANTITIES.items())
    )
    slipper: str | None = Field(None, description="a slipper's quantity: the slipper whose peak it is (F1, F2, A1, A2)")
    grid: int | None = Field(None, description="grms, srs: the accelerometer's grid (a mass point, vertical)")
    frequency_hz: float | None = Field(None, gt=0, allow_inf_nan=False, description="srs: the natural frequency")
    band_hz: tuple[float, float] | None = Field(None, description="grms: the band [low, high], Hz")
    case: str | None = Field(None, description="with cases: the case whose ride it was observed on")
    value: float | None = Field(None, gt=0, allow_inf_nan=False, description="the observed value, model units (g)")
    record: RecordSpec | None = Field(None, description="grms, srs: a test record to compute the value from")
    label: str | None = Field(None, description="where it comes from (e.g. 'Table 2b, 96e4, F1')")

    @model_validator(mode="after")
    def _band(self):
        if self.band_hz is not None:
            lo, hi = self.band_hz
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                raise ValueError(f"band_hz {list(self.band_hz)} must be finite with 0 ≤ low < high")
        return self


class CaseSpec(_Spec):
    name: str = Field(min_length=1, description="what observations call it (their case:)")
    ride: dict = Field(default_factory=dict, description="overrides merged into the ride spec (nested keys)")


class EnvironmentSpec(_Spec):
    resolution_hz: float = Field(5.0, gt=0, description="Welch PSD bin spacing")
    overlap: float = Field(0.5, ge=0, lt=1, description="Welch segment overlap")
    window: str = Field("hann", description="Welch window")
    q: float = Field(10.0, gt=0.5, description="SRS amplification Q = 1/(2ζ)")


class OptimizerSpec(_Spec):
    xatol: float = Field(1e-3, gt=0, description="1-D: tolerance on the search coordinate (bounds mapped to [0, 1])")
    popsize: int = Field(6, ge=2, description="differential evolution: population per parameter")
    maxiter: int = Field(8, ge=1, description="differential evolution: generations")
    profile_points: int | None = Field(None, ge=3, description="profile grid points (default 25 for 1-D, 9 for more)")
    mcap_points: int = Field(15, ge=0, description="MCAP: points of the local grid around the maximum (1-D)")
    mcap_window: float = Field(100.0, gt=0, description="MCAP: the local grid spans the profile points within this "
                               "many log L of the maximum, one profile grid step further each side")  # fmt: skip
    mcap_span: float = Field(0.75, gt=0, le=1, description="MCAP: loess span (share of the points in each local fit)")


class CalibrationSpec(_Spec):
    ride: dict = Field(description="the ride spec (solver.ride.spec.RideSpec), an ensemble: realizations ≥ 8")
    cases: list[CaseSpec] | None = Field(None, min_length=1, description="ride cases, each overrides of ride")
    parameters: list[ParameterSpec] = Field(min_length=1)
    observations: list[ObservationSpec] = Field(min_length=1)
    seed: int | None = Field(None, ge=0, description="the rails' seed for every candidate (default: the ride's)")
    estimator: Literal["lognormal", "lognormal_robust", "kde"] = "lognormal"
    interval: Literal["auto", "mcap", "profile"] = Field(
        "auto",
        description="the headline estimate and interval: mcap (the Monte Carlo adjusted profile, one "
        "parameter), profile (the raw profile likelihood), auto (mcap for one parameter when the raw profile is "
        "rough, else profile)",
    )
    environment: EnvironmentSpec = Field(default_factory=EnvironmentSpec, description="grms, srs: processing")
    optimizer: OptimizerSpec = Field(default_factory=OptimizerSpec)


def field_name(loc) -> str:
    """A pydantic error location as the spec's field: ('observations', 0, 'quantity') → observations[0].quantity."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(spec)"


def validated_spec(spec: CalibrationSpec | dict) -> CalibrationSpec:
    """The spec, validated; an invalid one is a RideInputError naming its first bad field."""
    if isinstance(spec, CalibrationSpec):
        return spec
    try:
        return CalibrationSpec.model_validate(spec)
    except ValidationError as exc:
        e = exc.errors()[0]
        raise RideInputError(field_name(e["loc"]), e["msg"]) from None
