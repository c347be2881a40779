"""The coverage of a calibration's interval over seeds (docs/calibration.md, Verification): rides made
with a known value of a parameter, calibrated back, repeated.

For each seed s: the observations are single rides at the true value, observation j read from ride j
of rails drawn from ``SeedSequence(offset + s)`` — one ride each, so they are independent, as the
likelihood assumes (or, ``same_ride``, all from one ride, as a row of the thesis's Table 2 is) — and the calibration's ensemble rides rails from seed s (a fresh ensemble every
time, so its Monte Carlo error varies as it would between users). The interval covers when
low ≤ truth ≤ high. Over N seeds the count of covering intervals is Binomial(N, c) for the true
coverage c; ``binomial_p`` is P(X ≤ count) under c = 0.95, small when the interval covers less
often than it claims.

Expect slightly less than 95 %: the interval treats the ensemble's density as exact, and its
Monte Carlo error adds to the estimate's variance about the share n_obs / n_rides (for the log-normal
location), so the expected coverage is near P(|Z| ≤ 1.96 / √(1 + n_obs / n_rides)).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from pathlib import Path

from scipy import stats

from solver.ride.calibrate import Calibration, calibrate

OBSERVATION_SEED_OFFSET = 100_000  # the observed rides' seeds: far from the ensembles' (0 … N)
NOMINAL = 0.95


def observed_rides(ride: dict, base_dir, path: str, truth: float, templates: list[dict], seed: int,
                   same_ride: bool = False) -> list[dict]:  # fmt: skip
    """The observations of one trial: template j's quantity from ride j at the truth (seed ``seed``);
    with ``same_ride``, every observation from ride 0 (as Table 2's row of one ride)."""
    doc = {"ride": copy.deepcopy(ride) | {"realizations": max(len(templates), 8)},
           "parameters": [{"path": path, "bounds": [truth * 0.5, truth * 2.0]}],
           "observations": [t | {"value": 1.0} for t in templates], "seed": seed}  # fmt: skip
    cal = Calibration(doc, base_dir, threads=1)
    samples = cal.evaluate([truth])["samples"]
    return [
        t | {"value": float(x[0 if same_ride else j])} for j, (t, x) in enumerate(zip(templates, samples, strict=True))
    ]


def coverage_study(ride: dict, base_dir: str | Path, *, parameter: dict, truth: float, templates: list[dict],
                   seeds: Iterable[int], optimizer: dict | None = None, estimator: str = "lognormal",
                   threads: int | None = 1, same_ride: bool = False) -> dict:  # fmt: skip
    """Calibrate ``parameter`` (a spec's parameters entry) back to ``truth`` once per seed; ``templates``:
    the observations without values ({quantity, slipper} …). ``same_ride``: every observation of a
    trial from one ride (dependent, against the likelihood's assumption: how much too narrow the
    interval is then). Returns every trial and the coverage."""
    trials = []
    for s in seeds:
        observations = observed_rides(ride, base_dir, parameter["path"], truth, templates,
                                      OBSERVATION_SEED_OFFSET + s, same_ride)  # fmt: skip
        spec = {"ride": ride, "parameters": [parameter], "observations": observations, "seed": int(s),
                "estimator": estimator, "optimizer": optimizer or {}}  # fmt: skip
        r = calibrate(spec, base_dir, threads=threads)
        p = r["parameters"][0]
        iv = p["interval"]
        trials.append({"seed": int(s), "estimate": p["estimate"], "low": iv["low"], "high": iv["high"],
                       "covered": bool(iv["low"] <= truth <= iv["high"]), "contiguous": iv["contiguous"],
                       "at_bound": bool(iv["low_at_bound"] or iv["high_at_bound"]),
                       "evaluations": r["evaluations"]})  # fmt: skip
    n = len(trials)
    k = sum(t["covered"] for t in trials)
    return {"truth": truth, "trials": trials, "n": n, "covered": k, "coverage": k / n, "nominal": NOMINAL,
            "binomial_p": float(stats.binom.cdf(k, n, NOMINAL)),
            "observations": "all from one ride" if same_ride else "one independent ride each",
            "method": "observations: rides at the truth (seed offset + s); the ensemble: seed s; "
            "binomial_p = P(X ≤ covered), X ~ Binomial(n, 0.95)"}  # fmt: skip
