"""The Monte Carlo adjusted profile (MCAP) of Ionides, Breto, Park, Smith & King (2017, "Monte Carlo
profile confidence intervals for dynamic systems", J. R. Soc. Interface 14: 20170126): an estimate and
a confidence interval from profile log-likelihood points that carry Monte Carlo error
(docs/calibration.md). The same algorithm as pomp's ``mcap()`` (R, by E. L. Ionides):

1. Smooth the points (θ_i, ℓ_i) by loess — a local quadratic regression with tricube weights on the
   nearest ``span``·n points (R's ``loess`` defaults: degree 2, span 0.75; evaluated directly at each
   point, R's ``surface = "direct"``) — on ``ngrid`` points over [min θ, max θ]. The estimate is the
   smoothed profile's maximizer θ̂.
2. Fit ℓ ≈ c − aθ² + bθ by weighted least squares, the weights tricube in |θ_i − θ̂| over the nearest
   points (pomp's: those closer than the trunc(span·n)-th smallest distance), so that the maximizer is
   b/(2a), the statistical standard error SE_stat² = 1/(2a) (the curvature's), and the Monte Carlo
   standard error of the maximizer, by the delta method on the regression's covariance of (a, b):
   SE_mc² = (Var b − 2(b/a) Cov(a, b) + (b/a)² Var a) / (4a²).
3. The interval is where the smoothed profile is within δ = χ²₁(level)·(a·SE_mc² + ½) of its maximum:
   on the quadratic, θ̂ ± z·√(SE_stat² + SE_mc²) — the profile interval (δ = χ²/2) widened by the
   Monte Carlo variance of the maximizer.

Two refinements of pomp's grid answers, for precision only: the maximizer and the interval's ends are
located on the smoothed curve by a bounded scalar search and Brent's root finder inside the grid cell
pomp's grid puts them in (pomp's own grid values are reported too). The regression is computed in
θ − θ̂ (the same fit; it keeps the normal equations well conditioned where θ is large) and its
coefficients reported in θ as pomp's are.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, stats

MIN_POINTS = 8  # a local quadratic on 75 % of them needs a handful of points with positive weight


def tricube(d: np.ndarray, h: float) -> np.ndarray:
    r = np.clip(np.abs(d) / h, 0.0, 1.0)
    return (1.0 - r**3) ** 3


def loess_quadratic(x: np.ndarray, y: np.ndarray, at, span: float = 0.75) -> np.ndarray:
    """R's loess(y ~ x, span, degree = 2) evaluated directly at ``at``: at each t a weighted quadratic
    regression on the q = floor(span·n) nearest points, tricube weights in |x − t| / d_q (d_q the
    q-th smallest distance)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    q = math.floor(len(x) * span)
    if q < 4:
        raise ValueError(f"{len(x)} points at span {span}: too few for a local quadratic")
    out = []
    for t in np.atleast_1d(np.asarray(at, float)):
        d = np.abs(x - t)
        h = float(np.partition(d, q - 1)[q - 1])
        w = np.sqrt(tricube(d, h) if h > 0 else (d == 0).astype(float))
        design = np.column_stack([np.ones_like(x), x - t, (x - t) ** 2])
        coef = np.linalg.lstsq(design * w[:, None], y * w, rcond=None)[0]
        out.append(coef[0])
    return np.asarray(out)


def quadratic_fit(x: np.ndarray, y: np.ndarray, center: float, span: float = 0.75) -> dict:
    """pomp's weighted quadratic ℓ ≈ c − aθ² + bθ around ``center``: the coefficients, their covariance
    (the residual variance with the df of the points of positive weight, as R's lm), the weights."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    dist = np.abs(x - center)
    cut = np.sort(dist)[int(span * len(x)) - 1]  # R: sort(dist)[trunc(span*n)]
    included = dist < cut
    if included.sum() < 4:
        raise ValueError(f"{int(included.sum())} points near the maximizer: too few for the quadratic")
    weights = np.zeros_like(x)
    weights[included] = tricube(dist[included], float(dist[included].max()))
    keep = weights > 0  # R's lm drops zero weights, from the fit and its degrees of freedom
    t, w, yk = x[keep] - center, weights[keep], y[keep]
    design = np.column_stack([np.ones_like(t), -(t**2), t])  # (c', a, b') in θ − center
    normal = design.T @ (design * w[:, None])
    coef = np.linalg.solve(normal, design.T @ (w * yk))
    resid = yk - design @ coef
    df = int(keep.sum()) - 3
    if df < 1:
        raise ValueError(f"{int(keep.sum())} points of positive weight: no degrees of freedom for the quadratic")
    cov = float(w @ resid**2) / df * np.linalg.inv(normal)
    c0, a, b_centred = (float(v) for v in coef)
    return {"a": a, "b_centred": b_centred, "center": center, "c_centred": c0, "cov": cov[1:, 1:],
            "weights": weights, "points": int(keep.sum()), "residual_sd": math.sqrt(float(w @ resid**2) / df)}  # fmt: skip


def mcap(loglik, parameter, level: float = 0.95, span: float = 0.75, ngrid: int = 1000) -> dict:
    """The Monte Carlo adjusted profile of (parameter, profile log L) points (the module's docstring).
    Returns the estimate ``mle`` (the smoothed maximizer), the interval ``low``/``high`` (open at the
    points' range: ``*_at_edge``), ``delta``, ``se_stat``, ``se_mc``, ``se``, the quadratic's ``a``,
    ``b`` (in θ: ℓ ≈ c − aθ² + bθ) and ``quadratic_max`` = b/(2a), pomp's grid answers
    ``grid_mle`` and ``grid_ci``, and the smoothed curve on the grid. Raises ValueError where the
    points do not make one (too few; no curvature: a ≤ 0)."""
    theta, ll = np.asarray(parameter, float), np.asarray(loglik, float)
    ok = np.isfinite(theta) & np.isfinite(ll)
    theta, ll = theta[ok], ll[ok]
    if len(theta) < MIN_POINTS:
        raise ValueError(f"{len(theta)} finite profile points: the MCAP needs at least {MIN_POINTS}")
    grid = np.linspace(theta.min(), theta.max(), ngrid)
    smoothed = loess_quadratic(theta, ll, grid, span)

    def smooth(v: float) -> float:
        return float(loess_quadratic(theta, ll, [v], span)[0])

    k = int(np.argmax(smoothed))
    mle = _refined_max(smooth, grid, k)
    top = max(smooth(mle), float(smoothed[k]))
    fit = quadratic_fit(theta, ll, float(grid[k]), span)  # pomp centres the weights on its grid argmax
    a, bc, cov = fit["a"], fit["b_centred"], fit["cov"]
    if not a > 0:
        raise ValueError(f"the quadratic's curvature a = {a:.3g} ≤ 0: the profile has no maximum to smooth")
    var_a, var_b, cov_ab = cov[0, 0], cov[1, 1], cov[0, 1]
    # b/(2a) in θ − center: the delta method is the same as in θ (a shift of the maximizer)
    se_mc2 = float(var_b - 2 * (bc / a) * cov_ab + (bc / a) ** 2 * var_a) / (4 * a * a)
    se_stat2 = 1.0 / (2.0 * a)
    chi2 = float(stats.chi2.ppf(level, df=1))
    delta = float(chi2 * (a * se_mc2 + 0.5))
    inside = np.flatnonzero(top - smoothed < delta)
    first, last = int(inside[0]), int(inside[-1])
    low = _refined_end(smooth, grid, first, first - 1, top - delta)
    high = _refined_end(smooth, grid, last, last + 1, top - delta)
    center = fit["center"]
    return {
        "mle": mle, "low": low, "high": high, "low_at_edge": first == 0, "high_at_edge": last == ngrid - 1,
        "contiguous": len(inside) == last - first + 1, "smoothed_max": top,
        "delta": delta, "level": level, "span": span, "se_stat": math.sqrt(se_stat2), "se_mc": math.sqrt(se_mc2),
        "se": math.sqrt(se_stat2 + se_mc2), "a": a, "b": bc + 2 * a * center,
        "quadratic_max": center + bc / (2 * a), "var_a": var_a, "var_b_centred": var_b,
        "quadratic_points": fit["points"], "residual_sd": fit["residual_sd"],
        "grid_mle": float(grid[k]), "grid_ci": (float(grid[first]), float(grid[last])),
        "grid": grid, "smoothed": smoothed, "points": len(theta),
    }  # fmt: skip


def _refined_max(smooth, grid: np.ndarray, k: int) -> float:
    """The smoothed curve's maximizer near grid point k: the root of its central difference between
    the neighbouring grid points (a bounded search where it does not change sign there)."""
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    if lo == hi:
        return float(grid[k])
    h = 0.1 * (hi - lo)  # exact on a quadratic at any h; large enough that rounding stays ~1e-13
    slope = lambda v: (smooth(v + h) - smooth(v - h)) / (2 * h)  # noqa: E731
    if slope(lo) > 0 > slope(hi):
        return float(optimize.brentq(slope, lo, hi, xtol=1e-15, rtol=1e-15))
    r = optimize.minimize_scalar(lambda v: -smooth(v), bounds=(lo, hi), method="bounded")
    return float(r.x) if -r.fun >= smooth(grid[k]) else float(grid[k])


def _refined_end(smooth, grid: np.ndarray, i: int, j: int, level_line: float) -> float:
    """The crossing of the smoothed curve with max − δ between grid point i (inside) and j (outside);
    grid point i itself where j is off the grid (an open end)."""
    if not 0 <= j < len(grid):
        return float(grid[i])
    g = lambda v: smooth(v) - level_line  # noqa: E731
    gi, gj = g(grid[i]), g(grid[j])
    if not (gi > 0 >= gj):
        return float(grid[i])
    return float(optimize.brentq(g, min(grid[i], grid[j]), max(grid[i], grid[j]), xtol=1e-14, rtol=1e-14))
