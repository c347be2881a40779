"""Ride calibration (docs/calibration.md): infer ride inputs nobody measured (V_max, slipper stiffness,
damping, the gap) from values observed on single rides.

A ``CalibrationSpec`` holds a ride spec (an ensemble: ``realizations: N``), optionally ride cases
(named overrides of it: the thesis's three stiffnesses), the parameters to infer (dotted paths into
the ride spec, with bounds) and the observations (``solver.ride.calibrate_observe``: a slipper's
peak force, z̈, θ̈, strain energy; a grid's g rms or SRS, given or from a test record), each on a
case. Every candidate rides every case's ensemble on common random numbers — the seed is fixed, so
every candidate and every case rides the same rail realizations (checked on every evaluation) — and
scores the observations by log L = Σ_obs log f̂_obs(y_obs), f̂ the density of that quantity over its
case's ensemble (``solver.ride.calibrate_stats``), the observations taken as independent. One
parameter: a bounded scalar search (Brent); several: differential evolution with the seed. The raw
interval is the profile likelihood's (2·Δlog L ≤ 3.84 on a grid over the bounds, the other
parameters re-optimized at each point); log L is a Monte Carlo estimate, so for one parameter with a
rough profile (``interval: auto``; or ``interval: mcap``) the headline estimate and interval are the
Monte Carlo adjusted profile's (``solver.ride.calibrate_mcap``) on a local grid around the maximum,
the raw ones kept beside them.

``calibrate(spec_dict, base_dir, threads=, progress=)`` is the entry point of the CLI and the API.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError
from scipy import stats

from solver.ride.calibrate_mcap import mcap
from solver.ride.calibrate_observe import (
    GRID_QUANTITIES,
    SLIPPER_QUANTITIES,
    EnvironmentProcessing,
    check_observation,
    environment_samples,
    observed_value,
    slipper_samples,
)
from solver.ride.calibrate_search import maximize, profile_likelihood
from solver.ride.calibrate_spec import (
    DEFAULT_SEED,
    KS_CAVEAT,
    MIN_REALIZATIONS,
    CalibrationSpec,
    ObservationSpec,
    ParameterSpec,
    validated_spec,
)
from solver.ride.calibrate_stats import (
    CHI2_1_95,
    dispersion,
    log_density,
    percentile_rank,
    positive_sample,
    profile_interval,
)
from solver.ride.errors import RideInputError
from solver.ride.spec import RideSpec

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


def _merged(base: dict, override: dict) -> dict:
    """``base`` with ``override``'s keys, nested mappings merged key by key (a case's changes)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _sets(override: dict, path: str) -> bool:
    node = override
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return False
        node = node[key]
    return True


def _validate(doc: dict, where: str) -> RideSpec:
    try:
        return RideSpec.model_validate(doc)
    except ValidationError as exc:
        e = exc.errors()[0]
        raise RideInputError(where, f"the ride spec refuses it: {'.'.join(map(str, e['loc']))}: {e['msg']}") from None  # fmt: skip


@dataclass
class RideCase:
    """One ride case of the calibration: its document (the parameters still at the ride's values),
    its validated dump (for paths left to defaults), and the observations made on it."""

    name: str | None
    doc: dict
    dump: dict
    observations: list[int]
    prepared: object = None  # at the ride's own values, for the checks


class Calibration:
    """The objective of a spec: candidate values → each case's ensemble → log L, every evaluation kept."""

    def __init__(self, spec: CalibrationSpec | dict, base_dir: str | Path = ".", *, threads: int | None = None,
                 progress: Callable[[dict], None] | None = None):  # fmt: skip
        from solver.ride.formulation import prepare_ride

        self.spec = spec = validated_spec(spec)
        self.base_dir = Path(base_dir)
        self.threads = threads
        self.progress = progress
        self.stage = "search"
        self.timers: dict[str, float] = {}
        self.processing = EnvironmentProcessing(spec.environment.resolution_hz, spec.environment.overlap,
                                                spec.environment.window, spec.environment.q)  # fmt: skip
        ride = self._ride(spec.ride, "ride")
        self.seed, self.seed_note = self._seed(ride)
        base = copy.deepcopy(spec.ride) | {"seed": self.seed}
        self.cases = self._cases(base)
        first = self.cases[0]
        self._dump = first.dump  # the parameters' paths and starts are read on the (first) case's ride
        self.initial = []
        for i, p in enumerate(spec.parameters):
            self.initial.append(_resolve(first.dump, p.path, f"parameters[{i}].path"))
            for b in p.bounds:
                for c in self.cases:
                    _validate(self._document(c, {i: b}), f"parameters[{i}].bounds")
            self._check_start(i, p)
        names = [c.name for c in self.cases] if spec.cases else None
        for c in self.cases:
            c.prepared = prepare_ride(c.doc, self.base_dir)
        by_name = {c.name: c for c in self.cases}
        for i, o in enumerate(spec.observations):
            case = by_name.get(o.case) if names is not None else self.cases[0]
            check_observation(i, o, (case or self.cases[0]).prepared, names)
            case.observations.append(i)
        self.observed = [observed_value(i, o, self.base_dir, self.processing) for i, o in enumerate(spec.observations)]
        self.cases_used = [c for c in self.cases if c.observations]
        self.evaluations: dict[tuple, dict] = {}
        self.reference_seeds = None

    def _ride(self, doc: dict, where: str) -> RideSpec:
        try:
            ride = RideSpec.model_validate(doc)
        except ValidationError as exc:
            e = exc.errors()[0]
            raise RideInputError(where + "." + ".".join(str(x) for x in e["loc"]), e["msg"]) from None
        if ride.resolved_formulation != "thesis":
            raise RideInputError(f"{where}.formulation", "calibration rides formulation: thesis (the planar ride) so far")  # fmt: skip
        if ride.realizations < MIN_REALIZATIONS:
            raise RideInputError(f"{where}.realizations", f"{ride.realizations}: an ensemble of at least {MIN_REALIZATIONS} is needed")  # fmt: skip
        return ride

    def _seed(self, ride: RideSpec) -> tuple[int, str | None]:
        spec = self.spec
        seed = spec.seed if spec.seed is not None else ride.seed if ride.seed is not None else ride.profile.seed
        if seed is None:
            return DEFAULT_SEED, f"no seed given: the rails' seed is {DEFAULT_SEED}"
        return int(seed), None

    def _cases(self, base: dict) -> list[RideCase]:
        if not self.spec.cases:
            return [RideCase(None, base, RideSpec.model_validate(base).model_dump(), [])]
        out, seen = [], set()
        for j, c in enumerate(self.spec.cases):
            if c.name in seen:
                raise RideInputError(f"cases[{j}].name", f"{c.name!r} names two cases")
            seen.add(c.name)
            for key in ("seed", "realizations"):  # common random numbers: every case rides the same rails
                if key in c.ride or _sets(c.ride, f"profile.{key}"):
                    raise RideInputError(f"cases[{j}].ride.{key}", "every case rides the calibration's rails: "
                                         "the seed and the ensemble's size are the calibration's")  # fmt: skip
            for i, p in enumerate(self.spec.parameters):
                if _sets(c.ride, p.path):
                    raise RideInputError(f"cases[{j}].ride.{p.path}", f"the case sets parameters[{i}].path, which "
                                         "the calibration varies")  # fmt: skip
            doc = _merged(base, c.ride)
            ride = self._ride(doc, f"cases[{j}].ride")
            out.append(RideCase(c.name, doc, ride.model_dump(), []))
        return out

    def _check_start(self, i: int, p: ParameterSpec) -> None:
        lo, hi = p.bounds
        if p.start is not None:
            if not lo <= p.start <= hi:
                raise RideInputError(f"parameters[{i}].start", f"{p.start} is outside the bounds {list(p.bounds)}")
        elif not lo <= self.initial[i] <= hi:
            raise RideInputError(f"parameters[{i}].bounds", f"{list(p.bounds)} exclude the start, the ride's "
                                 f"{p.path} = {self.initial[i]:g} (give start: inside them)")  # fmt: skip

    def start(self, i: int) -> float:
        p = self.spec.parameters[i]
        return p.start if p.start is not None else self.initial[i]

    def _document(self, case: RideCase, values: dict[int, float]) -> dict:
        doc = copy.deepcopy(case.doc)
        for i, v in values.items():
            _assign(doc, case.dump, self.spec.parameters[i].path, float(v))
        return doc

    def document(self, values, case: int = 0) -> dict:
        """The ride document of a case (the first by default) at the candidate ``values``."""
        return self._document(self.cases[case], dict(enumerate(values)))

    def _timed(self, name: str, t0: float) -> None:
        self.timers[name] = self.timers.get(name, 0.0) + time.perf_counter() - t0

    def _case_samples(self, case: RideCase, values) -> tuple[list[np.ndarray], object, int]:
        """(each of the case's observations' values over its ensemble, the prepared ride, diverged rides)."""
        from solver.ride.driver import simulate
        from solver.ride.formulation import prepare_ride

        t0 = time.perf_counter()
        prep = prepare_ride(_validate(self._document(case, dict(enumerate(values))), "parameters"), self.base_dir)
        self._timed("prepare", t0)
        t0 = time.perf_counter()
        ens, _ = simulate(prep.system, prep.profile, threads=self.threads, **prep.ride_kwargs())
        self._timed("ensemble", t0)
        seeds = [(d["entropy"], tuple(d["spawn_key"])) for d in (ens.seeds or [])]
        if self.reference_seeds is None:
            self.reference_seeds = seeds
        elif seeds != self.reference_seeds:  # common random numbers, or the comparison means nothing
            raise RuntimeError(f"candidate {values}, case {case.name}: other rails than the first candidate's")
        obs = [self.spec.observations[i] for i in case.observations]
        at_slipper = [k for k, o in enumerate(obs) if o.quantity in SLIPPER_QUANTITIES]
        at_grid = [k for k, o in enumerate(obs) if o.quantity in GRID_QUANTITIES]
        samples: list = [None] * len(obs)
        t0 = time.perf_counter()
        for k, x in zip(at_slipper, slipper_samples(prep, ens, [obs[k] for k in at_slipper]), strict=True):
            samples[k] = x
        self._timed("peaks", t0)
        if at_grid:
            t0 = time.perf_counter()
            env = environment_samples(prep, [obs[k] for k in at_grid], self.processing, self.threads)
            for k, x in zip(at_grid, env, strict=True):
                samples[k] = x
            self._timed("environments", t0)
        return samples, prep, int((ens.status != 0).sum())

    def evaluate(self, values) -> dict:
        key = tuple(float(v) for v in values)
        if key in self.evaluations:
            return self.evaluations[key]
        samples: list = [None] * len(self.spec.observations)
        notes, diverged = [], {}
        for case in self.cases_used:
            case_samples, prep, bad = self._case_samples(case, key)
            for i, x in zip(case.observations, case_samples, strict=True):
                samples[i] = x
            notes.extend(n for n in prep.notes if n not in notes)
            diverged[case.name] = bad
        t0 = time.perf_counter()
        terms = [log_density(v, x, self.spec.estimator) for (v, _), x in zip(self.observed, samples, strict=True)]
        self._timed("likelihood", t0)
        rec = {"values": key, "log_likelihood": float(sum(terms)), "terms": terms, "samples": samples,
               "diverged": sum(diverged.values()), "diverged_by_case": diverged, "notes": notes}  # fmt: skip
        self.evaluations[key] = rec
        if self.progress is not None:
            self.progress({"stage": self.stage, "evaluations": len(self.evaluations), "values": list(key),
                           "log_likelihood": rec["log_likelihood"]})  # fmt: skip
        return rec

    def loglik(self, values) -> float:
        return self.evaluate(values)["log_likelihood"]


def calibrate(spec: CalibrationSpec | dict, base_dir: str | Path = ".", *, threads: int | None = None,
              progress: Callable[[dict], None] | None = None) -> dict:  # fmt: skip
    """The library's entry point (the CLI's and the API's): a spec (a parsed YAML/JSON dict or a
    ``CalibrationSpec``) → the report (docs/calibration.md): estimate, interval (the MCAP's or the raw
    profile's), the raw profile, percentile ranks and their KS test. ``base_dir``: where the spec's relative paths (model, test
    records) are. ``progress``, if given, is called after every new evaluation with
    ``{"stage": "search" | "profile" | "mcap", "evaluations": n, "values": [...], "log_likelihood": float}``.
    Bad input raises ``RideInputError`` (a ValueError) whose ``field`` names the spec's field."""
    t0 = time.perf_counter()
    cal = Calibration(spec, base_dir, threads=threads, progress=progress)
    spec = cal.spec
    params = spec.parameters
    if spec.interval == "mcap" and len(params) > 1:
        raise RideInputError("interval", "mcap is built for one parameter: several parameters take interval: profile")
    best, best_ll = maximize(cal)
    cal.stage = "profile"
    n_points = spec.optimizer.profile_points or (25 if len(params) == 1 else 9)
    results, profiles, moved = profile_likelihood(cal, best, best_ll, n_points)
    if moved:
        best = [r["estimate"] for r in results]
    raw_best, raw_ll = list(best), cal.loglik(best)
    notes: list[str] = []
    method = _profile_method(n_points, len(params))
    if _wants_mcap(spec.interval, results, profiles):
        cal.stage = "mcap"
        adjusted = mcap_parameter(cal, 0, n_points)
        if isinstance(adjusted, str):  # the points make no MCAP: the raw profile stays the headline
            notes.append(f"{params[0].path}: no Monte Carlo adjusted profile ({adjusted}); the interval is the raw "
                         "profile's")  # fmt: skip
        else:
            best = [adjusted["estimate"]]
            results[0] |= {"estimate_profile": results[0]["estimate"], "interval_profile": results[0]["interval"],
                           "estimate": adjusted["estimate"], "interval": adjusted["interval"], "mcap": adjusted}  # fmt: skip
            method = MCAP_METHOD + "; the raw profile's interval: interval_profile (" + method + ")"
            profiles[0] = _profile_points(cal, 0)
    best_ll = cal.loglik(best)
    rec = cal.evaluate(best)
    obs = [_observation_report(o, value, source, x, term)
           for o, (value, source), x, term in zip(spec.observations, cal.observed, rec["samples"], rec["terms"],
                                                  strict=True)]  # fmt: skip
    ranks = [r["percentile"] for r in obs]
    ks = stats.kstest(ranks, "uniform")
    phi = dispersion([v for v, _ in cal.observed], rec["samples"])
    for r, pr, b in zip(results, profiles, raw_best, strict=True):
        r.setdefault("estimate_profile", r["estimate"])
        r.setdefault("interval_profile", r["interval"])
        r.setdefault("mcap", None)
        r["interval_dispersed"] = _dispersed_interval(pr, b, raw_ll, phi)
    notes = list(rec["notes"]) + ([cal.seed_note] if cal.seed_note else []) + notes
    for r in results:
        if not r["interval_profile"]["contiguous"]:
            notes.append(f"{r['path']}: the raw profile is rough (points outside the threshold lie between points "
                         "inside it): its interval is their hull" + ("" if r["mcap"] else
                         "; a larger ensemble or interval: mcap smooths it"))  # fmt: skip
        if r["mcap"] and r["mcap"]["window_edge"]:
            notes.append(f"{r['path']}: the smoothed profile does not fall by δ inside the MCAP window at its "
                         f"{' and '.join(r['mcap']['window_edge'])} end: that end is open (raise "
                         "optimizer.mcap_window)")  # fmt: skip
    top = max(r["log_likelihood"] for r in cal.evaluations.values())
    if results[0]["mcap"]:
        notes.append(f"the estimate is the smoothed profile's maximizer (MCAP); single evaluations reach log L "
                     f"{top:.6g} against {best_ll:.6g} at the estimate: the Monte Carlo noise of the ensemble's "
                     "likelihood, which the MCAP's regression measures (se_mc)")  # fmt: skip
    elif top > best_ll + 1e-9:
        notes.append(f"a point evaluated while locating the interval has log L higher by {top - best_ll:.3g} "
                     "(a rough objective); the estimate is the search's")  # fmt: skip
    if moved:
        notes.append("the profile grid found a higher likelihood than the search; the raw estimate is that grid point")
    if any(o.quantity in GRID_QUANTITIES for o in spec.observations):
        notes.append("environment observations: " + "; ".join(cal.processing.statement().values()))
    return {
        "parameters": results,
        "log_likelihood": best_ll,
        "log_likelihood_profile": raw_ll,
        "estimator": estimator_statement(spec.estimator),
        "interval_method": method,
        "interval_choice": spec.interval,
        "observations": obs,
        "uniformity": {
            "test": "Kolmogorov-Smirnov, percentile ranks against U(0, 1)",
            "statistic": float(ks.statistic),
            "p_value": float(ks.pvalue),
            "n": len(ranks),
            "caveat": KS_CAVEAT,
        },
        "profiles": profiles,
        "cases": [
            {"name": c.name, "observations": len(c.observations), "diverged": rec["diverged_by_case"][c.name]}
            for c in cal.cases_used
        ],
        "realizations": int(cal._dump["realizations"]),
        "rides_per_evaluation": int(cal._dump["realizations"]) * len(cal.cases_used),
        "diverged": rec["diverged"],
        "seed": cal.seed,
        "rails": {
            "common": True,
            "seeds": [list(s[1]) for s in (cal.reference_seeds or [])[:3]],
            "entropy": cal.seed,
            "cases": "every case rides the same rail realizations",
        },
        "evaluations": len(cal.evaluations),
        "timers_s": dict(cal.timers),
        "notes": notes,
        "elapsed_s": time.perf_counter() - t0,
    }


MCAP_METHOD = (
    "Monte Carlo adjusted profile (Ionides et al. 2017, pomp's mcap): the profile's points on the search scale "
    "smoothed by loess (local quadratic, span of the spec), the estimate its maximizer, the interval where it is "
    "within δ = χ²₁(0.95)·(a·SE_mc² + ½) of its maximum, a the curvature and SE_mc the Monte Carlo standard "
    "error of the maximizer from a weighted quadratic regression"
)


def _profile_method(n_points: int, n_params: int) -> str:
    return (f"profile likelihood: 2·(log L_max − log L) ≤ {CHI2_1_95:.2f} (χ²₁ 95 %), bracketed on {n_points} grid "
            "points over the bounds and each end located by Brent's root finder"
            + ("" if n_params == 1 else "; the other parameters re-optimized at every point"))  # fmt: skip


def _wants_mcap(choice: str, results: list[dict], profiles: list[dict]) -> bool:
    """interval: mcap, or auto with one parameter whose raw profile is rough: its interval is not
    contiguous, or fewer than ROUGH_INSIDE profile points lie strictly inside it (it rests on the
    estimate's own spike, as on the thesis example)."""
    if choice != "auto":
        return choice == "mcap"
    if len(results) != 1:
        return False
    iv = results[0]["interval"]
    inside = sum(iv["low"] < v < iv["high"] and v != results[0]["estimate"] for v in profiles[0]["values"])
    return not iv["contiguous"] or inside < ROUGH_INSIDE


ROUGH_INSIDE = 3


def _profile_points(cal, i: int) -> dict:
    """Every evaluation as a point of parameter i's profile (one parameter: log L itself), sorted."""
    pts = sorted((r["values"][i], r["log_likelihood"]) for r in cal.evaluations.values())
    return {"path": cal.spec.parameters[i].path, "values": [float(v) for v, _ in pts],
            "log_likelihood": [float(ll) for _, ll in pts]}  # fmt: skip


def mcap_parameter(cal, i: int, n_points: int) -> dict | str:
    """The MCAP of a one-parameter calibration: a local grid of ``mcap_points`` candidates on the search
    coordinate over the window where the profile is within ``mcap_window`` log L of its maximum (one
    profile grid step wider each side, inside the bounds), then ``mcap`` on every evaluated point in
    the window, on the search scale (log θ for scale: log). A string says why there is none."""
    p, opt = cal.spec.parameters[i], cal.spec.optimizer
    pr = _profile_points(cal, i)
    u = np.array([p.coordinate(v) for v in pr["values"]])
    ll = np.asarray(pr["log_likelihood"])
    finite = np.isfinite(ll)
    near = u[finite & (ll >= ll[finite].max() - opt.mcap_window)]
    step = 1.0 / (n_points - 1)
    lo, hi = max(0.0, float(near.min()) - step), min(1.0, float(near.max()) + step)
    for uk in np.linspace(lo, hi, opt.mcap_points) if opt.mcap_points else []:
        cal.loglik([p.value(float(uk))])
    pr = _profile_points(cal, i)
    pts = [(v, y) for v, y in zip(pr["values"], pr["log_likelihood"], strict=True)
           if lo - 1e-12 <= p.coordinate(v) <= hi + 1e-12 and np.isfinite(y)]  # fmt: skip
    to_scale = (lambda v: math.log(v)) if p.scale == "log" else (lambda v: v)
    back = (lambda z: math.exp(z)) if p.scale == "log" else (lambda z: z)
    try:
        m = mcap([y for _, y in pts], [to_scale(v) for v, _ in pts], span=opt.mcap_span)
    except ValueError as exc:
        return str(exc)
    edge = [end for end, at in (("low", m["low_at_edge"]), ("high", m["high_at_edge"])) if at]
    interval = {"low": back(m["low"]), "high": back(m["high"]), "threshold": 2.0 * m["delta"],
                "low_at_bound": m["low_at_edge"], "high_at_bound": m["high_at_edge"],
                "contiguous": m["contiguous"], "refined": [], "method": "mcap"}  # fmt: skip
    return {"estimate": back(m["mle"]), "interval": interval, "scale": p.scale,
            "window": [p.value(lo), p.value(hi)], "window_edge": [e for e in edge if (lo, hi)[e == "high"] not in (0.0, 1.0)],
            "points": m["points"], "quadratic_points": m["quadratic_points"], "span": m["span"],
            "delta": m["delta"], "se_stat": m["se_stat"], "se_mc": m["se_mc"], "se": m["se"], "a": m["a"], "b": m["b"],
            "quadratic_max": back(m["quadratic_max"]), "residual_sd": m["residual_sd"],
            "smoothed_max": m["smoothed_max"], "level": m["level"],
            "note": "se_stat, se_mc, se, a, b on the search scale (log of the value for scale: log)",
            "smoothed": {"values": [back(z) for z in m["grid"][::20]], "log_likelihood": [float(v) for v in m["smoothed"][::20]]}}  # fmt: skip


def _dispersed_interval(profile: dict, best: float, best_ll: float, phi: float) -> dict:
    """The profile interval with the threshold scaled by φ = max(1, dispersion): quasi-likelihood's
    correction for observations that scatter more than the model says (docs/calibration.md)."""
    scale = max(1.0, phi)
    iv = profile_interval(np.asarray(profile["values"]), np.asarray(profile["log_likelihood"]), best, best_ll,
                          threshold=CHI2_1_95 * scale)  # fmt: skip
    for end in ("low_bracket", "high_bracket"):
        iv.pop(end)
    return iv | {"dispersion": phi, "scale": scale,
                 "method": "2·(log L_max − log L)/φ ≤ 3.84, φ = max(1, mean z²) at the estimate; the profile's "
                 "points, linearly interpolated"}  # fmt: skip


def _observation_report(o: ObservationSpec, value: float, source, x: np.ndarray, term: float) -> dict:
    q = np.percentile(x, [5, 50, 95])
    out = {"quantity": o.quantity, "slipper": o.slipper, "grid": o.grid, "case": o.case, "value": value,
           "label": o.label, "percentile": percentile_rank(value, x), "log_density": term,
           "ensemble_p5": float(q[0]), "ensemble_median": float(q[1]), "ensemble_p95": float(q[2]),
           "ensemble_values": len(x), "positive_values": len(positive_sample(x))}  # fmt: skip
    if o.frequency_hz is not None:
        out["frequency_hz"] = o.frequency_hz
    if o.band_hz is not None:
        out["band_hz"] = list(o.band_hz)
    if source is not None:
        out["record"] = source
    return out


def estimator_statement(estimator: str) -> str:
    density = {
        "lognormal": "a log-normal fit (mean and standard deviation, ddof 1, of the log of the ensemble's values)",
        "lognormal_robust": "a robust log-normal fit (median and interquartile range / 1.349 of the log of the "
        "ensemble's values)",
        "kde": "a Gaussian kernel density estimate of the log of the ensemble's values (Silverman's bandwidth)",
    }[estimator]
    return (f"log L = Σ over observations of log f(y), f the density of that quantity over the ensemble by "
            f"{density}; observations independent (an assumption: they come from the same rides)")  # fmt: skip
