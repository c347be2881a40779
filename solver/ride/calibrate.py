"""Ride calibration (docs/calibration.md): infer ride inputs nobody measured (V_max, slipper stiffness,
damping, the gap) from peaks observed on single rides.

A ``CalibrationSpec`` holds a ride spec (an ensemble: ``realizations: N``), the parameters to infer
(dotted paths into that spec, with bounds) and the observations. Every candidate rides the same
ensemble on common random numbers — the seed is fixed, so every candidate rides the same rail
realizations (checked on every evaluation) — and scores the observations by
log L = Σ_obs log f̂_obs(y_obs), f̂ the density of that quantity over the ensemble
(``solver.ride.calibrate_stats``), the observations taken as independent. One parameter: a bounded
scalar search (Brent); several: differential evolution with the seed. The interval is the profile
likelihood's (2·Δlog L ≤ 3.84 on a grid over the bounds, the other parameters re-optimized at each
point).
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy import stats

from solver.ride.calibrate_search import maximize, profile_likelihood
from solver.ride.calibrate_stats import CHI2_1_95, log_density, percentile_rank, positive_sample
from solver.ride.errors import RideInputError
from solver.ride.spec import RideSpec

QUANTITIES = {
    "peak_force": "max_t |F_s|, the slipper's peak dynamic force",
    "zdd": "|z̈| at the slipper's peak force (Table 2's z̈)",
    "thetadd": "|θ̈| at the slipper's peak force (Table 2's θ̈)",
}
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
    start: float | None = Field(None, description="a first guess (differential evolution's x0)")

    @model_validator(mode="after")
    def _bounds(self):
        lo, hi = self.bounds
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds {list(self.bounds)} must be finite with low < high")
        if self.scale == "log" and lo <= 0:
            raise ValueError(f"bounds {list(self.bounds)}: scale log needs a positive low bound")
        if self.start is not None and not lo <= self.start <= hi:
            raise ValueError(f"start {self.start} is outside the bounds {list(self.bounds)}")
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


class ObservationSpec(_Spec):
    quantity: Literal["peak_force", "zdd", "thetadd"] = Field(description="; ".join(f"{k}: {v}" for k, v in QUANTITIES.items()))  # fmt: skip
    slipper: str = Field(description="the slipper whose peak it is (F1, F2, A1, A2)")
    value: float = Field(gt=0, allow_inf_nan=False, description="the observed value, model units, positive")
    label: str | None = Field(None, description="where it comes from (e.g. 'Table 2b, 96e4, F1')")


class OptimizerSpec(_Spec):
    xatol: float = Field(1e-3, gt=0, description="1-D: tolerance on the search coordinate (bounds mapped to [0, 1])")
    popsize: int = Field(6, ge=2, description="differential evolution: population per parameter")
    maxiter: int = Field(8, ge=1, description="differential evolution: generations")
    profile_points: int | None = Field(None, ge=3, description="profile grid points (default 25 for 1-D, 9 for more)")


class CalibrationSpec(_Spec):
    ride: dict = Field(description="the ride spec (solver.ride.spec.RideSpec), an ensemble: realizations ≥ 8")
    parameters: list[ParameterSpec] = Field(min_length=1)
    observations: list[ObservationSpec] = Field(min_length=1)
    seed: int | None = Field(None, ge=0, description="the rails' seed for every candidate (default: the ride's)")
    estimator: Literal["lognormal", "kde"] = "lognormal"
    optimizer: OptimizerSpec = Field(default_factory=OptimizerSpec)


# ---------------------------------------------------------------- the ride document at a candidate


def _resolve(dump: dict, path: str, where: str):
    node = dump
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise RideInputError(where, f"{path!r} is not a field of this ride spec (no {key!r})")
        node = node[key]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise RideInputError(where, f"{path!r} is not a number in this ride spec (it is {node!r})")
    return float(node)


def _assign(doc: dict, dump: dict, path: str, value: float) -> None:
    """Set ``path`` in the document; a level the document leaves to its default is copied from the
    validated spec first (so e.g. a damping model keeps its ``kind``)."""
    keys = path.split(".")
    for key in keys[:-1]:
        dump = dump[key]
        if not isinstance(doc.get(key), dict):
            doc[key] = copy.deepcopy(dump)
        doc = doc[key]
    doc[keys[-1]] = value


class Calibration:
    """The objective of a spec: candidate values → the ensemble → log L, with every evaluation kept."""

    def __init__(self, spec: CalibrationSpec, base_dir: str | Path = ".", *, threads: int | None = None):
        self.spec = spec
        self.base_dir = Path(base_dir)
        self.threads = threads
        try:
            ride = RideSpec.model_validate(spec.ride)
        except ValidationError as exc:
            e = exc.errors()[0]
            raise RideInputError("ride." + ".".join(str(x) for x in e["loc"]), e["msg"]) from None
        if ride.resolved_formulation != "thesis":
            raise RideInputError("ride.formulation", "calibration rides formulation: thesis (the planar ride) so far")
        if ride.realizations < MIN_REALIZATIONS:
            raise RideInputError("ride.realizations", f"{ride.realizations}: an ensemble of at least {MIN_REALIZATIONS} is needed")  # fmt: skip
        self.doc = copy.deepcopy(spec.ride)
        seed = spec.seed if spec.seed is not None else ride.seed if ride.seed is not None else ride.profile.seed
        self.seed_note = None
        if seed is None:
            seed = DEFAULT_SEED
            self.seed_note = f"no seed given: the rails' seed is {DEFAULT_SEED}"
        self.seed = int(seed)
        self.doc["seed"] = self.seed
        self._dump = RideSpec.model_validate(self.doc).model_dump()
        self.initial = []
        for i, p in enumerate(spec.parameters):
            where = f"parameters[{i}].path"
            self.initial.append(_resolve(self._dump, p.path, where))
            for b in p.bounds:
                self._validate(self._document_with(i, b), f"parameters[{i}].bounds")
        names = self._slippers()
        for i, o in enumerate(spec.observations):
            if o.slipper not in names:
                raise RideInputError(f"observations[{i}].slipper", f"no slipper {o.slipper!r} (the ride has {names})")
        self.evaluations: dict[tuple, dict] = {}
        self.reference_seeds = None

    def _slippers(self) -> list[str]:
        grids = self._dump["slippers"].get("grids")
        return list(grids) if grids else ["F1", "F2", "A1", "A2"]

    def _document_with(self, i: int, value: float) -> dict:
        doc = copy.deepcopy(self.doc)
        _assign(doc, self._dump, self.spec.parameters[i].path, value)
        return doc

    def _validate(self, doc: dict, where: str) -> RideSpec:
        try:
            return RideSpec.model_validate(doc)
        except ValidationError as exc:
            e = exc.errors()[0]
            raise RideInputError(where, f"the ride spec refuses it: {'.'.join(map(str, e['loc']))}: {e['msg']}") from None  # fmt: skip

    def document(self, values) -> dict:
        doc = copy.deepcopy(self.doc)
        for p, v in zip(self.spec.parameters, values, strict=True):
            _assign(doc, self._dump, p.path, float(v))
        return doc

    def ensemble(self, values):
        """(prepared ride, ensemble) of a candidate."""
        from solver.ride.formulation import run

        spec = self._validate(self.document(values), "parameters")
        return run(spec, self.base_dir, history=False, threads=self.threads)

    def samples(self, ens) -> list[np.ndarray]:
        ok = ens.status == 0
        names = ens.slipper_names
        out = []
        for o in self.spec.observations:
            s = names.index(o.slipper)
            if o.quantity == "peak_force":
                x = ens.peak_force[ok, s]
            else:
                x = np.abs(ens.peak_acc[ok, s, 0 if o.quantity == "zdd" else 1])
            out.append(x)
        return out

    def evaluate(self, values) -> dict:
        key = tuple(float(v) for v in values)
        if key in self.evaluations:
            return self.evaluations[key]
        prep, ens = self.ensemble(key)
        seeds = [(d["entropy"], tuple(d["spawn_key"])) for d in (ens.seeds or [])]
        if self.reference_seeds is None:
            self.reference_seeds = seeds
        elif seeds != self.reference_seeds:  # common random numbers, or the comparison means nothing
            raise RuntimeError(f"candidate {key} rode other rails than the first candidate")
        samples = self.samples(ens)
        terms = [log_density(o.value, x, self.spec.estimator) for o, x in zip(self.spec.observations, samples, strict=True)]  # fmt: skip
        rec = {
            "values": key,
            "log_likelihood": float(sum(terms)),
            "terms": terms,
            "samples": samples,
            "diverged": int((ens.status != 0).sum()),
            "notes": prep.notes,
        }
        self.evaluations[key] = rec
        return rec

    def loglik(self, values) -> float:
        return self.evaluate(values)["log_likelihood"]


def calibrate(spec: CalibrationSpec | dict, base_dir: str | Path = ".", *, threads: int | None = None) -> dict:
    """Estimate, profile-likelihood interval, percentile ranks and their KS test (docs/calibration.md)."""
    t0 = time.perf_counter()
    spec = spec if isinstance(spec, CalibrationSpec) else CalibrationSpec.model_validate(spec)
    cal = Calibration(spec, base_dir, threads=threads)
    params = spec.parameters
    best, best_ll = maximize(cal)
    n_points = spec.optimizer.profile_points or (25 if len(params) == 1 else 9)
    results, profiles, moved = profile_likelihood(cal, best, best_ll, n_points)
    if moved:
        best = [r["estimate"] for r in results]
    best_ll = cal.loglik(best)
    rec = cal.evaluate(best)
    obs = []
    for o, x, term in zip(spec.observations, rec["samples"], rec["terms"], strict=True):
        q = np.percentile(x, [5, 50, 95])
        obs.append({"quantity": o.quantity, "slipper": o.slipper, "value": o.value, "label": o.label,
                    "percentile": percentile_rank(o.value, x), "log_density": term,
                    "ensemble_p5": float(q[0]), "ensemble_median": float(q[1]), "ensemble_p95": float(q[2]),
                    "ensemble_values": len(x), "positive_values": len(positive_sample(x))})  # fmt: skip
    ranks = [r["percentile"] for r in obs]
    ks = stats.kstest(ranks, "uniform")
    notes = list(rec["notes"]) + ([cal.seed_note] if cal.seed_note else [])
    for r in results:
        if not r["interval"]["contiguous"]:
            notes.append(f"{r['path']}: the profile is rough (points outside the threshold lie between points inside "
                         "it): the interval is their hull; a larger ensemble smooths the objective")  # fmt: skip
    top = max(r["log_likelihood"] for r in cal.evaluations.values())
    if top > best_ll + 1e-9:
        notes.append(f"a point evaluated while locating the interval has log L higher by {top - best_ll:.3g} "
                     "(a rough objective); the estimate is the search's")  # fmt: skip
    if moved:
        notes.append("the profile grid found a higher likelihood than the search; the estimate is that grid point")
    return {
        "parameters": results,
        "log_likelihood": best_ll,
        "estimator": estimator_statement(spec.estimator),
        "interval_method": f"profile likelihood: 2·(log L_max − log L) ≤ {CHI2_1_95:.2f} (χ²₁ 95 %), bracketed on "
        f"{n_points} grid points over the bounds and each end located by Brent's root finder"
        + ("" if len(params) == 1 else "; the other parameters re-optimized at every point"),
        "observations": obs,
        "uniformity": {
            "test": "Kolmogorov-Smirnov, percentile ranks against U(0, 1)",
            "statistic": float(ks.statistic),
            "p_value": float(ks.pvalue),
            "n": len(ranks),
            "caveat": KS_CAVEAT,
        },
        "profiles": profiles,
        "realizations": int(cal._dump["realizations"]),
        "diverged": rec["diverged"],
        "seed": cal.seed,
        "rails": {"common": True, "seeds": [list(s[1]) for s in (cal.reference_seeds or [])[:3]], "entropy": cal.seed},
        "evaluations": len(cal.evaluations),
        "notes": notes,
        "elapsed_s": time.perf_counter() - t0,
    }


def estimator_statement(estimator: str) -> str:
    density = {
        "lognormal": "a log-normal fit (mean and standard deviation, ddof 1, of the log of the ensemble's values)",
        "kde": "a Gaussian kernel density estimate of the log of the ensemble's values (Silverman's bandwidth)",
    }[estimator]
    return (f"log L = Σ over observations of log f(y), f the density of that quantity over the ensemble by "
            f"{density}; observations independent (an assumption: they come from the same rides)")  # fmt: skip
