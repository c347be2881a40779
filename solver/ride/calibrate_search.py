"""The search and the profile likelihood of a ride calibration (``solver.ride.calibrate``).

Every parameter is searched in a coordinate u ∈ [0, 1] over its bounds (linear or log). One free
parameter: ``scipy.optimize.minimize_scalar(method="bounded")`` (Brent); several: differential
evolution with the calibration's seed. The profile log L of parameter i at a value is log L with
that parameter fixed and the others re-optimized (for one parameter, log L itself); its interval is
bracketed on a grid over the bounds and each end located by Brent's root finder on
2·(log L_max − log L_p) − 3.84.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from solver.ride.calibrate_stats import profile_interval


def _negative(cal, fixed: dict[int, float]):
    params = cal.spec.parameters
    free = [i for i in range(len(params)) if i not in fixed]

    def f(u):
        ll = cal.loglik(_values(params, fixed, free, np.atleast_1d(u)))
        return -ll if np.isfinite(ll) else 1e300

    return f, free


def _values(params, fixed: dict[int, float], free: list[int], u) -> list[float]:
    values = [0.0] * len(params)
    for i, v in fixed.items():
        values[i] = v
    for i, ui in zip(free, u, strict=True):
        values[i] = params[i].value(float(np.clip(ui, 0.0, 1.0)))
    return values


def maximize(cal, fixed: dict[int, float] | None = None) -> tuple[list[float], float]:
    """The maximum-likelihood values of the parameters not in ``fixed``: (all values, log L)."""
    params = cal.spec.parameters
    opt = cal.spec.optimizer
    fixed = fixed or {}
    f, free = _negative(cal, fixed)
    if not free:
        return _values(params, fixed, free, []), cal.loglik(_values(params, fixed, free, []))
    if len(free) == 1:
        r = optimize.minimize_scalar(f, bounds=(0.0, 1.0), method="bounded", options={"xatol": opt.xatol})
        u = [float(r.x)]
    else:
        x0 = [params[i].coordinate(cal.start(i)) for i in free]
        r = optimize.differential_evolution(f, [(0.0, 1.0)] * len(free), seed=cal.seed, popsize=opt.popsize,
                                            maxiter=opt.maxiter, polish=False, x0=x0, tol=1e-6)  # fmt: skip
        u = [float(x) for x in r.x]
    values = _values(params, fixed, free, u)
    return values, cal.loglik(values)


def profile_likelihood(cal, best: list[float], best_ll: float, n_points: int):
    """Each parameter's profile and interval: (results, profiles, moved); ``moved`` when a point of the
    profile beat the search (a rough objective), the estimate then being the best point seen."""
    params = cal.spec.parameters

    def profile(i: int, value: float) -> float:
        if len(params) == 1:
            return cal.loglik([value])
        return maximize(cal, {i: value})[1]

    profiles = []
    for i, p in enumerate(params):
        grid = [p.value(u) for u in np.linspace(0.0, 1.0, n_points)]
        profiles.append({"path": p.path, "values": grid, "log_likelihood": [profile(i, g) for g in grid]})
    if len(params) == 1:  # every point evaluated (the search's too) is a point of the profile
        profiles[0]["values"] = [r["values"][0] for r in cal.evaluations.values()]
        profiles[0]["log_likelihood"] = [r["log_likelihood"] for r in cal.evaluations.values()]
    seen = max(cal.evaluations.values(), key=lambda r: r["log_likelihood"])
    moved = seen["log_likelihood"] > best_ll + 1e-9
    if moved:
        best, best_ll = list(seen["values"]), seen["log_likelihood"]
    results = []
    for i, p in enumerate(params):
        pr = profiles[i]
        iv = profile_interval(np.asarray(pr["values"]), np.asarray(pr["log_likelihood"]), best[i], best_ll)
        iv["refined"] = []
        for end in ("low", "high"):
            bracket = iv.pop(f"{end}_bracket")
            if bracket is None:
                continue

            def g(u, i=i, pr=pr, p=p, threshold=iv["threshold"]):
                v = p.value(u)
                ll = profile(i, v)
                pr["values"].append(v)
                pr["log_likelihood"].append(ll)
                return 2.0 * (best_ll - ll) - threshold if np.isfinite(ll) else 1e300

            a, b = (p.coordinate(x) for x in bracket)
            ga, gb = g(a), g(b)
            if ga <= 0 < gb:  # else the linear interpolation stands (a rough profile)
                u = optimize.brentq(g, a, b, xtol=cal.spec.optimizer.xatol) if ga < 0 else a
                iv[end] = p.value(u)
                iv["refined"].append(end)
        order = np.argsort(pr["values"])
        pr["values"] = [float(pr["values"][k]) for k in order]
        pr["log_likelihood"] = [float(pr["log_likelihood"][k]) for k in order]
        results.append({"path": p.path, "initial": cal.initial[i], "estimate": best[i], "bounds": list(p.bounds),
                        "scale": p.scale, "interval": iv})  # fmt: skip
    return results, profiles, moved
