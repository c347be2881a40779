"""Calibration panel: the service's calibrations (``sledyne calibrate``) and model updates
(``sledyne update``) — what was inferred, how sure, and how well the result explains what was seen.

* A calibration: each parameter's estimate and 95 % profile-likelihood interval; the objective
  (log-likelihood) against the parameter — the profile's points, the χ²₁ threshold that bounds the
  interval, the estimate and the interval's ends marked; and the observations placed on the
  calibrated ensemble's distributions: each observation's percentile rank in the ensemble of its
  quantity, against the ensemble's 5–95 % band and median, with the Kolmogorov–Smirnov test of the
  ranks (a calibrated model that explains the observations puts them anywhere in the band, evenly).
  Where the headline is the Monte Carlo adjusted profile (the report's ``mcap``): the raw profile's
  points as markers, the smoothed profile (the calibration's loess, re-evaluated on a fine grid over
  the points it smoothed), the cutoff max − δ, the MCAP estimate and interval; the table says which
  method gave the headline and gives the raw profile's estimate and interval beside it.
* An update: each parameter's initial value, estimate and factor; each target's frequency beside
  the model's initial and final ones, and the MAC of its shape where one was given; the updated deck
  to download.

The jobs are read from the backend's archive (``archive.inference``), or over HTTP from the API the
viewer was pointed at (``/calibrations``, ``/updates``); the report is the job's result, the same
JSON the CLI prints with ``--json``.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np
import viser.uplot as uplot

from web import charts
from web.backend.base import BackendError
from web.panels.base import Panel
from web.session import Session

CHART_ASPECT = 1.6
PLURAL = {"calibration": "calibrations", "update": "updates"}
BELOW_MAX = 25.0  # log-likelihood units below the maximum the objective chart shows at most
BAND = (5.0, 95.0)  # the ensemble band the observations are placed against (the report's P5, P95)


# --- reading the jobs ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class JobEntry:
    kind: str
    id: int
    name: str | None
    status: str

    @property
    def label(self) -> str:
        return f"{self.kind} {self.id}" + (f": {self.name}" if self.name else "") + f" ({self.status})"


class Jobs:
    """The backend's calibration and update jobs: its archive's, or its API's."""

    def __init__(self, backend):
        self.backend = backend

    def _archive_jobs(self):
        from archive.inference import InferenceJobs

        try:
            return InferenceJobs(self.backend.archive)
        except AttributeError:  # the HTTP backend has no archive of its own
            return None

    def list(self) -> list[JobEntry]:
        jobs = self._archive_jobs()
        if jobs is not None:
            page, out = None, []
            while page is None or page.next_cursor:
                page = jobs.list(cursor=page.next_cursor if page else None, limit=500)
                out += [JobEntry(j.kind, j.id, j.title, j.status.value) for j in page.items]
        else:
            out = [JobEntry(kind, j["id"], j.get("name"), j["status"])
                   for kind, plural in PLURAL.items() for j in self.backend._all(f"/{plural}")]  # fmt: skip
        return sorted(out, key=lambda e: (e.id, e.kind), reverse=True)

    def state(self, entry: JobEntry) -> tuple[dict, dict | None, str | None]:
        """(the job: status, progress, error; its report once succeeded; an update's deck)."""
        import json

        jobs = self._archive_jobs()
        if jobs is not None:
            j = jobs.get(entry.id, entry.kind)
            job = {"status": j.status.value, "progress": j.progress, "error": j.error, "name": j.title}
            return job, (json.loads(j.result) if j.result else None), j.output
        path = f"/{PLURAL[entry.kind]}/{entry.id}"
        job = self.backend._json(path)
        if job["status"] != "succeeded":
            return job, None, None
        report = self.backend._json(f"{path}/result")
        deck = self.backend._request("GET", f"{path}/deck").text if entry.kind == "update" else None
        return job, report, deck


# --- the charts ----------------------------------------------------------------------------------------


@dataclass
class ChartSpec:
    columns: list
    series: list
    axes: tuple
    scales: dict
    title: str
    caption: str
    bands: list | None = None
    x_range: tuple[float, float] | None = None


def _fmt(x) -> str:
    if x is None:
        return "—"
    x = float(x)
    return f"{x:.4g}" if 1e-3 <= abs(x) < 1e5 or x == 0 else f"{x:.3e}"


def objective_chart(report: dict, i: int) -> ChartSpec:
    """log L against parameter i: the MCAP's chart where the report has one for it (``mcap_chart``),
    else the raw profile's (``profile_chart``)."""
    if report["parameters"][i].get("mcap"):
        return mcap_chart(report, i)
    return profile_chart(report, i)


def profile_chart(report: dict, i: int) -> ChartSpec:
    """log L against parameter i: the profile's points, the threshold log L_max − χ²₁(95 %)/2, the
    estimate and the interval's ends (on the profile, interpolated between its points)."""
    p, profile = report["parameters"][i], report["profiles"][i]
    iv = p["interval"]
    x = np.asarray(profile["values"], float)
    y = np.asarray(profile["log_likelihood"], float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    top = float(report["log_likelihood"])
    threshold = top - float(iv.get("threshold", 3.84)) / 2.0
    log = p.get("scale") == "log"
    marks = {"estimate": float(p["estimate"]), "low": float(iv["low"]), "high": float(iv["high"])}
    xs = np.unique(np.concatenate([x, list(marks.values())]))
    coordinate = np.log if log else (lambda v: v)
    ys = np.interp(coordinate(xs), coordinate(x), y) if x.size else np.full(xs.size, top)
    ys[np.searchsorted(xs, marks["estimate"])] = top  # the estimate's own log L (the report's)
    at = {k: int(np.searchsorted(xs, v)) for k, v in marks.items()}
    points = tuple(int(np.searchsorted(xs, v)) for v in x)
    name = p["path"]
    profile_line = charts.line("log L (profile)", "#1f77b4", width=2.0)
    profile_line["points"] = uplot.Series_Points(show=True, size=5, stroke="#1f77b4", fill="#1f77b4", filter=points)
    estimate = charts.dots(f"estimate {_fmt(marks['estimate'])}", "#d62728", size=11.0)
    estimate["points"]["filter"] = (at["estimate"],)
    ends = charts.dots(f"95 % interval [{_fmt(marks['low'])}, {_fmt(marks['high'])}]", "#2ca02c", size=10.0)
    ends["points"]["filter"] = (at["low"], at["high"])
    columns = [xs, ys, np.full(xs.size, threshold), ys, ys]
    series = [charts.x_series(name), profile_line,
              charts.line(f"threshold log L_max − {iv.get('threshold', 3.84) / 2:.2f}", "#555555", dash=(6, 4)),
              estimate, ends]  # fmt: skip
    lowest = max(float(ys.min()), top - BELOW_MAX)
    # x: the evaluated points within BELOW_MAX of the maximum and one more on each side (a log axis
    # left to itself would round out to whole decades); y: down to BELOW_MAX below the maximum.
    near = np.flatnonzero(ys >= top - BELOW_MAX)
    x_lo, x_hi = xs[max(near[0] - 1, 0)], xs[min(near[-1] + 1, xs.size - 1)]
    scales = charts.scales()
    scales["x"] = uplot.Scale(time=False, auto=False, range=(float(x_lo), float(x_hi)), **({"distr": 3} if log else {}))
    scales["y"] = uplot.Scale(auto=False, range=(lowest - 0.5, top + 0.05 * (top - lowest) + 0.5))
    clipped = float(ys.min()) < top - BELOW_MAX
    y_size = charts.y_axis_size(np.array([lowest, top]))
    axes = charts.axes(name, "log-likelihood", y_size=y_size)
    axes[0]["space"] = charts.x_space(xs)
    if log:  # uPlot labels a log axis at whole decades only: label 1-2-5 steps inside the range
        ticks = log_ticks(float(x_lo), float(x_hi))
        axes[0]["splits"], axes[0]["values"] = tuple(ticks), tuple(f"{t:g}" for t in ticks)
    open_ends = [e for e in ("low", "high") if iv.get(f"{e}_at_bound")]
    caption = (
        f"<b>{html.escape(name)}</b>: log L over {x.size} evaluated points ({'log' if log else 'linear'} axis). "
        f"Red: the estimate; green: the interval's ends, where the profile crosses the dashed threshold "
        f"(2·Δlog L = {iv.get('threshold', 3.84):.2f}, χ²₁ 95 %)."
        + (f" The {' and '.join(open_ends)} end is at a bound: the interval is open there." if open_ends else "")
        + ("" if iv.get("contiguous", True) else " ⚠ The profile is rough: points outside the threshold lie inside "
           "the interval (its hull is reported); a larger ensemble smooths it.")
        + (f" Shown: the points within {BELOW_MAX:g} of the maximum (drag to zoom); the profile goes on to the "
           f"bounds [{_fmt(p['bounds'][0])}, {_fmt(p['bounds'][1])}]." if clipped else "")
    )  # fmt: skip
    return ChartSpec(columns, series, axes, scales, f"Objective against {name}", caption)


def mcap_used_points(report: dict, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The profile points the MCAP smoothed: the finite ones inside its window (the report's
    ``mcap.window``; ``calibrate.mcap_parameter``), sorted by value."""
    m, profile = report["parameters"][i]["mcap"], report["profiles"][i]
    x = np.asarray(profile["values"], float)
    y = np.asarray(profile["log_likelihood"], float)
    lo, hi = m["window"]
    slack = 1e-9 * max(abs(lo), abs(hi))  # the window's ends are evaluated points, up to rounding
    keep = np.isfinite(x) & np.isfinite(y) & (x >= lo - slack) & (x <= hi + slack)
    return x[keep], y[keep]


def smoothed_profile(report: dict, i: int, at) -> np.ndarray:
    """The MCAP's smoothed profile (loess, its span) at the values ``at``: the same smoother on the
    same points on the same scale (log of the value for scale: log) as the calibration's."""
    from solver.ride.calibrate_mcap import loess_quadratic

    m = report["parameters"][i]["mcap"]
    x, y = mcap_used_points(report, i)
    if x.size != m["points"]:
        raise ValueError(f"the report's profile has {x.size} points in the MCAP window, the MCAP used {m['points']}")
    scale = np.log if m.get("scale") == "log" else (lambda v: np.asarray(v, float))
    return loess_quadratic(scale(x), y, scale(np.asarray(at, float)), span=float(m["span"]))


MCAP_GRID = 400  # points of the smoothed curve drawn (evenly on the search scale)


def mcap_chart(report: dict, i: int) -> ChartSpec:
    """log L against parameter i for a report whose headline is the Monte Carlo adjusted profile: the
    raw profile's points (markers), the smoothed profile on a fine grid over the points it used, the
    cutoff max − δ, the MCAP estimate on the curve's maximum and the interval's ends on the cutoff,
    and the raw profile's estimate."""
    p = report["parameters"][i]
    m, iv = p["mcap"], p["interval"]
    log = p.get("scale") == "log"
    used_x, used_y = mcap_used_points(report, i)
    forward, back = (np.log, np.exp) if log else ((lambda v: v), (lambda v: v))
    grid = back(np.linspace(forward(used_x.min()), forward(used_x.max()), MCAP_GRID))
    marks = {"estimate": float(p["estimate"]), "low": float(iv["low"]), "high": float(iv["high"]),
             "raw": float(p["estimate_profile"])}  # fmt: skip
    xs = np.unique(np.concatenate([used_x, grid, list(marks.values())]))
    # Points at one value (a candidate evaluated again) have the same log L: one marker each.
    raw = np.interp(forward(xs), forward(used_x), used_y)
    try:
        smooth, sampled = smoothed_profile(report, i, xs), False
    except ValueError:  # the window's points are not the ones it smoothed: draw the report's samples
        carried = m["smoothed"]
        smooth = np.interp(forward(xs), forward(np.asarray(carried["values"])), carried["log_likelihood"])
        sampled = True
    top, cutoff = float(m["smoothed_max"]), float(m["smoothed_max"]) - float(m["delta"])
    at = {k: int(np.searchsorted(xs, v)) for k, v in marks.items()}
    smooth[at["estimate"]] = top  # the curve's maximum, as the report gives it (located by Brent)
    points = tuple(sorted({int(np.searchsorted(xs, v)) for v in used_x}))
    name = p["path"]
    level = 100 * float(m.get("level", 0.95))
    raw_points = charts.dots(f"log L, raw profile ({used_x.size} evaluations)", "#1f77b4", size=6.0)
    raw_points["points"]["filter"] = points
    raw_mark = charts.dots(f"raw profile's estimate {_fmt(marks['raw'])}", "#1f77b4", size=12.0)
    raw_mark["points"] |= {"fill": "#ffffff", "width": 2.0, "filter": (at["raw"],)}
    curve = charts.line(f"smoothed profile (MCAP loess, span {m['span']:g})", "#ff7f0e", width=2.0)
    estimate = charts.dots(f"MCAP estimate {_fmt(marks['estimate'])}", "#d62728", size=11.0)
    estimate["points"]["filter"] = (at["estimate"],)
    ends = charts.dots(f"{level:g} % MCAP interval [{_fmt(marks['low'])}, {_fmt(marks['high'])}]", "#2ca02c",
                       size=10.0)  # fmt: skip
    ends["points"]["filter"] = (at["low"], at["high"])
    columns = [xs, raw, raw, smooth, np.full(xs.size, cutoff), smooth, smooth]
    series = [charts.x_series(name), raw_points, raw_mark, curve,
              charts.line(f"cutoff: smoothed max − δ (δ = {m['delta']:.3g})", "#555555", dash=(6, 4)), estimate,
              ends]  # fmt: skip
    highest = max(top, float(used_y.max()))
    # x: the used points within BELOW_MAX of the maximum and one more on each side; y: down to
    # BELOW_MAX below the highest point (a raw point may lie above the smoothed curve).
    near = np.flatnonzero(used_y >= highest - BELOW_MAX)
    x_lo = min(used_x[max(near[0] - 1, 0)], marks["low"])
    x_hi = max(used_x[min(near[-1] + 1, used_x.size - 1)], marks["high"])
    shown = (xs >= x_lo) & (xs <= x_hi)
    lowest = max(float(min(raw[shown].min(), smooth[shown].min())), highest - BELOW_MAX)
    scales = charts.scales()
    scales["x"] = uplot.Scale(time=False, auto=False, range=(float(x_lo), float(x_hi)), **({"distr": 3} if log else {}))
    scales["y"] = uplot.Scale(auto=False, range=(lowest - 0.5, highest + 0.05 * (highest - lowest) + 0.5))
    axes = charts.axes(name, "log-likelihood", y_size=charts.y_axis_size(np.array([lowest, highest])))
    axes[0]["space"] = charts.x_space(used_x)
    if log:
        ticks = log_ticks(float(x_lo), float(x_hi))
        axes[0]["splits"], axes[0]["values"] = tuple(ticks), tuple(f"{t:g}" for t in ticks)
    open_ends = [e for e in ("low", "high") if iv.get(f"{e}_at_bound")]
    caption = (
        f"<b>{html.escape(name)}</b>: the Monte Carlo adjusted profile (MCAP, the headline). Blue: log L at "
        f"the {used_x.size} evaluated candidates it smoothed (window [{_fmt(m['window'][0])}, "
        f"{_fmt(m['window'][1])}]; the hollow one the raw profile's estimate); orange: their loess smooth "
        f"({'on log ' + html.escape(name) + ', ' if log else ''}span {m['span']:g}). Red: its maximizer, the "
        f"estimate; green: the {level:g} % interval's ends, where the curve crosses the dashed cutoff max − δ, "
        f"δ = χ²₁·(a·SE_mc² + ½) = {m['delta']:.3g} (the raw profile's {p['interval_profile']['threshold'] / 2:.3g} widened by the Monte "
        f"Carlo error of the maximizer: SE_stat {_fmt(m['se_stat'])}, SE_mc {_fmt(m['se_mc'])}"
        f"{' on the log scale' if log else ''})."
        + (f" The {' and '.join(open_ends)} end is at the window's edge: open there." if open_ends else "")
        + ("" if iv.get("contiguous", True) else " ⚠ The smoothed profile dips below the cutoff inside the interval.")
        + (" ⚠ The curve drawn is the report's samples of it, interpolated (the profile's points in the window "
           "are not the ones the MCAP smoothed)." if sampled else "")
    )  # fmt: skip
    return ChartSpec(columns, series, axes, scales, f"Objective against {name}", caption)


def log_ticks(lo: float, hi: float) -> list[float]:
    """Ticks 1, 2, 5 × 10^k inside [lo, hi] (every digit when that gives fewer than three)."""
    decades = range(int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi))) + 1)
    for digits in ((1, 2, 5), tuple(range(1, 10))):
        ticks = [float(f"{d}e{k}") for k in decades for d in digits if lo <= float(f"{d}e{k}") <= hi]
        if len(ticks) >= 3:
            return ticks
    return ticks


def observation_label(o: dict) -> str:
    where = o.get("slipper") or (f"grid {o['grid']}" if o.get("grid") is not None else "")
    extra = f" {o['frequency_hz']:g} Hz" if o.get("frequency_hz") else ""
    case = f" [{o['case']}]" if o.get("case") else ""
    return f"{o['quantity']} {where}{extra}{case}".strip()


def percentile_chart(report: dict) -> ChartSpec:
    """Each observation's percentile rank in the calibrated ensemble of its quantity, against the
    ensemble's 5–95 % band and its median (one category per observation)."""
    obs = report["observations"]
    n = len(obs)
    # The categories at 0 … n−1, and the band carried out to the plot's edges (half a step beyond).
    xs = np.concatenate([[-0.5], np.arange(n, dtype=float), [n - 0.5]])
    ranks = np.array([100.0 * float(o["percentile"]) for o in obs])
    ranks = np.concatenate([ranks[:1], ranks, ranks[-1:]])
    observed = charts.dots("observation's percentile in the ensemble", "#d62728", size=10.0)
    observed["points"]["filter"] = tuple(range(1, n + 1))
    series = [charts.x_series("observation"), charts.line("ensemble P95", "#1f77b4", width=0.75, dash=(3, 3)),
              charts.line("ensemble P5", "#1f77b4", width=0.75, dash=(3, 3)),
              charts.line("ensemble median", "#1f77b4", width=1.0), observed]  # fmt: skip
    columns = [xs, np.full(n + 2, BAND[1]), np.full(n + 2, BAND[0]), np.full(n + 2, 50.0), ranks]
    labels = [observation_label(o) for o in obs]
    scales = charts.scales()
    scales["y"] = uplot.Scale(auto=False, range=(-4.0, 104.0))  # a rank of 0 or 100 % stays in sight
    axes = charts.axes("observation", "percentile [%]", y_size=50,
                       x_axis=charts.categorical_axis("observation", labels))  # fmt: skip
    u = report.get("uniformity") or {}
    inside = sum(BAND[0] <= r <= BAND[1] for r in ranks[1:-1])
    caption = (
        f"Each observation placed on the calibrated ensemble's distribution of its quantity "
        f"({report.get('realizations')} rides per candidate): its percentile rank (mid-rank). Shaded: the "
        f"ensemble's 5–95 %; {inside} of {n} inside. A model that explains the observations scatters them "
        f"evenly over 0–100 %: Kolmogorov–Smirnov D = {_fmt(u.get('statistic'))}, p = {_fmt(u.get('p_value'))} "
        f"(n = {u.get('n', n)}; {html.escape(str(u.get('caveat', '')))})."
    )
    bands = [{"series": (1, 2), "fill": "rgba(31,119,180,0.12)"}]
    return ChartSpec(columns, series, axes, scales, "Observations on the calibrated distributions", caption,
                     bands=bands, x_range=charts.category_range(n))  # fmt: skip


def target_label(m: dict, k: int) -> str:
    return f"target {k + 1} → mode {m['mode']}"


def frequency_chart(report: dict) -> ChartSpec:
    """Each target's frequency beside the model's initial and final frequency of its paired mode."""
    modes = report["modes"]
    xs = np.arange(len(modes), dtype=float)
    columns = [xs] + [np.array([float(m[k]) for m in modes]) for k in ("target_hz", "initial_hz", "final_hz")]
    series = [charts.x_series("target → paired mode"), charts.dots("target frequency", "#000000", size=11.0),
              charts.dots("initial model", "#7f7f7f", size=8.0), charts.dots("updated model", "#d62728", size=8.0)]  # fmt: skip
    labels = [target_label(m, k) for k, m in enumerate(modes)]
    axes = charts.axes("target", "frequency [Hz]", y_size=charts.y_axis_size(*columns[1:]),
                       x_axis=charts.categorical_axis("target", labels))  # fmt: skip
    worst = max(abs(m["final_hz"] / m["target_hz"] - 1.0) for m in modes)
    caption = (
        f"Target frequencies (black) and the paired model modes before (grey) and after (red) the update; "
        f"the largest remaining error is {100 * worst:.3g} %. "
        + ("Converged" if report.get("converged") else "⚠ NOT converged")
        + f" after {report.get('iterations')} evaluations; cost {_fmt(report.get('cost_initial'))} → "
        f"{_fmt(report.get('cost_final'))}."
    )
    return ChartSpec(columns, series, axes, charts.scales(), "Target against initial and final frequencies", caption,
                     x_range=charts.category_range(len(modes)))  # fmt: skip


def mac_chart(report: dict) -> ChartSpec | None:
    """MAC of each target shape with its paired mode, before and after (None: no target has a shape)."""
    shaped = [(k, m) for k, m in enumerate(report["modes"]) if m.get("mac_final") is not None]
    if not shaped:
        return None
    xs = np.arange(len(shaped), dtype=float)
    columns = [xs, np.array([float(m["mac_initial"]) for _, m in shaped]),
               np.array([float(m["mac_final"]) for _, m in shaped])]  # fmt: skip
    series = [charts.x_series("target → paired mode"), charts.dots("MAC, initial model", "#7f7f7f", size=8.0),
              charts.dots("MAC, updated model", "#d62728", size=8.0)]  # fmt: skip
    scales = charts.scales()
    scales["y"] = uplot.Scale(auto=False, range=(0.0, 1.02))
    axes = charts.axes("target", "MAC", y_size=50,
                       x_axis=charts.categorical_axis("target", [target_label(m, k) for k, m in shaped]))  # fmt: skip
    caption = "Modal assurance criterion of each target shape with its paired mode (1: the same shape)."
    return ChartSpec(columns, series, axes, scales, "Mode-shape correlation (MAC)", caption,
                     x_range=charts.category_range(len(shaped)))  # fmt: skip


# --- the tables ----------------------------------------------------------------------------------------

_TABLE = '<table style="font-size:0.8em;border-collapse:collapse;width:100%">'
_CELL = 'style="padding:1px 4px;text-align:right"'


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th {_CELL}>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td {_CELL}>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"{_TABLE}<tr>{head}</tr>{body}</table>"


def _interval_text(iv: dict) -> str:
    low = ("≤ " if iv.get("low_at_bound") else "") + _fmt(iv["low"])
    high = _fmt(iv["high"]) + (" (bound)" if iv.get("high_at_bound") else "")
    return f"[{low}, {high}]" + ("" if iv.get("contiguous", True) else " ⚠ hull")


def headline_method(p: dict) -> str:
    return "MCAP" if p.get("mcap") else "profile likelihood"


def calibration_summary(report: dict) -> str:
    rows = []
    for p in report["parameters"]:
        raw_estimate, raw_iv = p.get("estimate_profile", p["estimate"]), p.get("interval_profile", p["interval"])
        raw = f"{_fmt(raw_estimate)} {_interval_text(raw_iv)}" if p.get("mcap") else "(the headline)"
        rows.append([html.escape(p["path"]), f"<b>{_fmt(p['estimate'])}</b>", _interval_text(p["interval"]),
                     headline_method(p), raw, f"{_fmt(p['initial'])} [{_fmt(p['bounds'][0])}, {_fmt(p['bounds'][1])}]"])  # fmt: skip
    params = _table(["parameter", "estimate", "95 % interval", "by", "raw profile: estimate [95 %]",
                     "spec's value [bounds]"], rows)  # fmt: skip
    mcaps = [(p["path"], p["mcap"]) for p in report["parameters"] if p.get("mcap")]
    mcap_line = "".join(
        f" <i>MCAP</i> ({html.escape(path)}): δ = {m['delta']:.3g}, SE_stat = {_fmt(m['se_stat'])}, SE_mc = "
        f"{_fmt(m['se_mc'])}{' (log scale)' if m.get('scale') == 'log' else ''}, {m['points']} points "
        f"({m['quadratic_points']} in the quadratic); raw profile's log L = {_fmt(report.get('log_likelihood_profile'))}."
        for path, m in mcaps
    )  # fmt: skip
    obs = _table(
        ["observation", "value", "ens. P5", "median", "P95", "percentile"],
        [[html.escape(observation_label(o)), _fmt(o["value"]), _fmt(o["ensemble_p5"]), _fmt(o["ensemble_median"]),
          _fmt(o["ensemble_p95"]), f"{100 * o['percentile']:.1f} %"] for o in report["observations"]],
    )  # fmt: skip
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in report.get("notes") or [])
    return (
        f"{params}<div style='font-size:0.78em;margin:4px 0'>log L = {_fmt(report['log_likelihood'])} at the "
        f"estimate; {report.get('evaluations')} candidates × {report.get('rides_per_evaluation', report.get('realizations'))} "
        f"rides on common rails (seed {report.get('seed')}). <i>Estimator:</i> {html.escape(report.get('estimator', ''))}. "
        f"<i>Interval:</i> {html.escape(report.get('interval_method', ''))}.{mcap_line}</div>{obs}"
        + (f"<ul style='font-size:0.75em;margin:4px 0;padding-left:16px'>{notes}</ul>" if notes else "")
    )  # fmt: skip


def update_summary(report: dict) -> str:
    params = _table(
        ["parameter", "initial", "estimate", "factor"],
        [[html.escape(f"{p['card']} {p['id']} {p['field']}"), _fmt(p["initial"]), f"<b>{_fmt(p['estimate'])}</b>",
          f"{p['factor']:.5f}"] for p in report["parameters"]],
    )  # fmt: skip
    modes = _table(
        ["target", "target Hz", "initial Hz", "final Hz", "MAC initial", "MAC final"],
        [[target_label(m, k), _fmt(m["target_hz"]), _fmt(m["initial_hz"]), _fmt(m["final_hz"]), _fmt(m["mac_initial"]),
          _fmt(m["mac_final"])] for k, m in enumerate(report["modes"])],
    )  # fmt: skip
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in report.get("notes") or [])
    return params + "<div style='height:8px'></div>" + modes + (f"<ul style='font-size:0.75em;margin:4px 0;padding-left:16px'>{notes}</ul>" if notes else "")  # fmt: skip


def _caption(text: str) -> str:
    return f'<div style="font-size:0.78em;line-height:1.35;margin:2px 0">{text}</div>'


# --- the panel -----------------------------------------------------------------------------------------


class CalibrationPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.reader = Jobs(session.backend)
        self.entries: list[JobEntry] = []
        self.picker = gui.add_dropdown("Job", ("(loading…)",), hint="calibrations and model updates of the service")
        self.refresh_button = gui.add_button("Refresh", icon="refresh", hint="read the jobs and their progress again")
        self.status = gui.add_markdown("")
        self.summary = gui.add_html("")
        self.parameter = gui.add_dropdown("Parameter", ("(none)",), visible=False)
        self.first_caption = gui.add_html("")
        self.first = charts.Chart(gui, aspect=CHART_ASPECT)
        self.second_caption = gui.add_html("")
        self.second = charts.Chart(gui, aspect=CHART_ASPECT)
        self.deck_button = gui.add_button("Download the updated deck (.bdf)", icon="download", visible=False)
        self.report: dict | None = None
        self.deck: str | None = None
        self.entry: JobEntry | None = None
        self.choices.on_change(self.picker, lambda user: self.show())
        self.choices.on_change(self.parameter, lambda user: self._draw_objective())
        self.refresh_button.on_click(lambda _: self.refresh())
        self.deck_button.on_click(lambda _: self._download_deck())

    def start(self) -> None:
        self.refresh()

    def refresh(self) -> None:
        try:
            self.entries = self.reader.list()
        except BackendError as exc:
            self.say(f"⚠ {exc}")
            return
        if not self.entries:
            self.choices.refill(self.picker, ["(none)"])
            self.say("No calibrations or model updates yet: submit one to the service (`POST /api/v1/calibrations`, "
                     "`POST /api/v1/updates`; docs/service.md).")  # fmt: skip
            return
        keep = self.entry.label if self.entry else None
        kept = next((e.label for e in self.entries if self.entry and (e.kind, e.id) == (self.entry.kind, self.entry.id)), keep)  # fmt: skip
        self.choices.refill(self.picker, [e.label for e in self.entries], keep=kept)
        self.show()

    def show(self) -> None:
        entry = next((e for e in self.entries if e.label == self.picker.value), None)
        if entry is None:
            return
        self.entry = entry
        try:
            job, self.report, self.deck = self.reader.state(entry)
        except BackendError as exc:
            self.say(f"⚠ {exc}")
            return
        self.say(self._status_line(entry, job))
        with self.session.atomic():
            self.deck_button.visible = bool(self.deck)
            self.parameter.visible = entry.kind == "calibration" and self.report is not None
            if self.report is None:
                self.summary.content = self.first_caption.content = self.second_caption.content = ""
                self.first.visible = self.second.visible = False
                return
        if entry.kind == "calibration":
            self.summary.content = calibration_summary(self.report)
            self.choices.refill(self.parameter, [p["path"] for p in self.report["parameters"]])
            self._draw_objective()
            self._draw(self.second, self.second_caption, percentile_chart(self.report))
        else:
            self.summary.content = update_summary(self.report)
            self._draw(self.first, self.first_caption, frequency_chart(self.report))
            mac = mac_chart(self.report)
            if mac is None:
                self.second.visible = False
                self.second_caption.content = _caption("No target gave a mode shape: no MAC to show.")
            else:
                self._draw(self.second, self.second_caption, mac)

    def _status_line(self, entry: JobEntry, job: dict) -> str:
        status = job["status"]
        text = f"**{entry.kind.capitalize()} {entry.id}**" + (
            f" ({html.escape(job['name'])})" if job.get("name") else ""
        )
        text += f": {status}"
        progress = job.get("progress") or {}
        if status in ("queued", "running"):
            done = progress.get("evaluations")
            of = progress.get("max_evaluations")
            count = f", {done} evaluations" + (f" of at most {of}" if of else "") if done is not None else ""
            text += f" — {progress.get('stage', 'waiting for a worker')}{count}; press Refresh for news."
        error = job.get("error")
        if status == "failed" and error:
            where = error.get("where") or "?"
            text += f"\n\n⚠ failed while {html.escape(str(where))}: {html.escape(str(error.get('detail', '')))}"
        return text

    def _draw_objective(self) -> None:
        if self.report is None or self.entry is None or self.entry.kind != "calibration":
            return
        paths = [p["path"] for p in self.report["parameters"]]
        i = paths.index(self.parameter.value) if self.parameter.value in paths else 0
        self._draw(self.first, self.first_caption, objective_chart(self.report, i))

    def _draw(self, chart: charts.Chart, caption, spec: ChartSpec) -> None:
        with self.session.atomic():
            chart.draw(spec.columns, spec.series, title=spec.title, axes=spec.axes, scales=spec.scales,
                       bands=spec.bands, legend=uplot.Legend(show=True, live=True), x_range=spec.x_range)  # fmt: skip
        caption.content = _caption(spec.caption)

    def _download_deck(self) -> None:
        if self.deck and self.entry is not None:
            self.session.download(f"update-{self.entry.id}.bdf", self.deck.encode())
