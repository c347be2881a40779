"""Study panel: a sweep's summary tables, results against a swept parameter, and distributions.

The tables are the CLI's (``solver.study.tables``): Tables 2a/2b and 3a/3b as the thesis printed
them for a single-ride study, distributions (mean, std, percentiles, max, Gumbel return level)
for an ensemble. The first chart plots any per-realization result against any swept parameter,
one line per slipper (and per value of the other swept parameters): the median, with a band
from the 10th to the 90th percentile when a case has an ensemble. The second and third show one
case's ensemble: a histogram, and the exceedance curve — the value exceeded once in T
realizations, with the Gumbel fit beside the empirical points (the tail a design load comes from).
A study of the 3-D ride (``formulation: complete``) offers its own results: the resultant, vertical
and lateral peaks and their times, the signed lateral force, η̈ of its 3-D coordinates.
"""

from __future__ import annotations

import html
import itertools
import json
from dataclasses import dataclass

import numpy as np
import viser.uplot as uplot

from solver.study.tables import CaseData, summary_tables
from solver.study.tables import label as axis_label
from web import charts
from web.backend.base import StudyData, StudyEntry
from web.export import csv_bytes
from web.panels.pickers import StudyPicker, StudyView
from web.session import Session

CHART_ASPECT = 1.6  # width / height: the expanded chart (viser's modal, ~780 px wide) is as much taller
# The unit of a swept parameter, by its (first) dotted path into the ride spec: the unit system's
# attribute names, or a unit as written.
AXIS_UNITS = {
    "slippers.stiffness": "{force}/{length}", "slippers.gap": "{length}", "velocity": "{length}/s",
    "duration": "s", "start_position": "{length}", "profile.vmax": "{length}", "slippers.pad_width": "{length}",
    "slippers.damping.forward": "{force}·s/{length}", "slippers.damping.aft": "{force}·s/{length}",
    "slippers.damping.bounce_ratio": "ratio", "slippers.damping.pitch_ratio": "ratio", "modal_damping": "ratio",
    "slippers.lateral.stiffness": "{force}/{length}", "slippers.lateral.gap": "{length}",
    "slippers.lateral.damping": "{force}·s/{length}", "modes": "count", "realizations": "count",
    "integrator.steps_per_station": "steps/station", "profile.fra_class": "FRA class",
}  # fmt: skip
BAND = (10, 90)  # percentiles of the ensemble band
ALL = "all slippers"


def is_spatial(data: StudyData) -> bool:
    """A study of the 3-D ride (``formulation: complete``): its runs carry the lateral peaks."""
    return any("peak_lateral_force" in c.arrays for c in data.cases)


def _sources(data: StudyData) -> dict[str, tuple[str, str, bool]]:
    """Result name → (run array, unit, per slipper?), in the study's units; the 3-D ride's names say
    which direction they read."""
    from solver.units import unit_system

    u = unit_system(data.units)
    energy = f"{u.length}·{u.force}"
    if not is_spatial(data):
        out = {
            "peak slipper force": ("peak_force", u.force, True),
            "strain energy (Table 3)": ("strain_energy", energy, True),
            "time of the peak": ("peak_time", "s", True),
        }
        for d, dof in enumerate(data.dof_names):
            unit = "rad/s²" if dof == "theta" else u.acceleration
            out[f"{_dof_symbol(dof)} at the peak (Table 2)"] = (f"peak_accelerations:{d}", unit, True)
        out["impacts"] = ("impacts", "count", True)
        out["time in contact"] = ("contact_fraction", "fraction", True)
        out["largest mass-point acceleration"] = ("max_node_acceleration", "g", False)
        return out
    out = {
        "peak slipper force |F| (resultant)": ("peak_force", u.force, True),
        "peak vertical force |F_z|": ("peak_vertical_force", u.force, True),
        "peak lateral force |F_y|": ("peak_lateral_force", u.force, True),
        "lateral force at its peak F_y (+ toward +y)": ("lateral_force_at_peak", u.force, True),
        "strain energy (eq. 41, all directions)": ("strain_energy", energy, True),
        "time of the resultant peak": ("peak_time", "s", True),
        "time of the vertical peak": ("peak_vertical_time", "s", True),
        "time of the lateral peak": ("peak_lateral_time", "s", True),
    }
    for d, dof in enumerate(data.dof_names):
        rotation = dof.endswith(".rx") or dof in ("rigid rx", "rigid ry", "rigid rz")
        translation = "." in dof or dof.startswith("rigid")
        unit = "rad/s²" if rotation else u.acceleration if translation else f"{u.length}·mass^½/s²"
        out[f"η̈ {dof} at the resultant peak"] = (f"peak_accelerations:{d}", unit, True)
    out["impacts (vertical and lateral)"] = ("impacts", "count", True)
    out["time in vertical contact"] = ("contact_fraction", "fraction", True)
    out["largest grid acceleration at the peaks"] = ("max_node_acceleration", "g", False)
    return out


def quantities(data: StudyData) -> dict[str, tuple[str, bool]]:
    """Result name → (unit, per slipper?), in the study's units."""
    return {name: (unit, per) for name, (_, unit, per) in _sources(data).items()}


def values(data: StudyData, arrays: dict, quantity: str, slipper: str | None) -> np.ndarray:
    """(R,) per-realization values of ``quantity`` (for ``slipper`` when it is per slipper); NaN
    where a case's runs lack the array."""
    from solver.units import unit_system

    source, _, per = _sources(data)[quantity]
    name, _, column = source.partition(":")
    if name not in arrays:
        return np.full(len(arrays.get("status", ())), np.nan)
    a = np.asarray(arrays[name], dtype=float)
    if not per:
        return a / unit_system(data.units).gravity if name == "max_node_acceleration" else a
    s = data.slippers.index(slipper) if slipper in data.slippers else 0
    return a[:, s, int(column)] if column else a[:, s]


def _dof_symbol(dof: str) -> str:
    return {"z": "z̈", "theta": "θ̈"}.get(dof, f"q̈{dof[1:]}" if dof.startswith("q") else f"{dof}dd")


class StudyPanel(StudyView):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.studies = StudyPicker(self, on_pick=self._show_study, empty="No studies yet.")
        self.status = gui.add_markdown("")
        self.quantity = gui.add_dropdown("Result", ("peak slipper force",), hint="what the table and the charts show")
        self.slipper = gui.add_dropdown("Slipper", (ALL, *charts.SLIPPER_ORDER))
        self.table = gui.add_html("")
        with gui.add_folder("Full tables, as `sledyne study` prints them", expand_by_default=False):
            self.tables = gui.add_html("")
        with gui.add_folder("Result against a swept parameter"):
            self.axis = gui.add_dropdown("Swept parameter", ("(none)",))
            self.sweep_caption = gui.add_html("")
            self.sweep = charts.Chart(gui, aspect=CHART_ASPECT)
            self.sweep_key = gui.add_html("")
        with gui.add_folder("Ensemble of one case"):
            self.case = gui.add_dropdown("Case", ("(none)",))
            self.distribution_note = gui.add_html("")
            self.histogram = charts.Chart(gui, aspect=CHART_ASPECT)
            self.exceedance = charts.Chart(gui, aspect=CHART_ASPECT)
        self.export = gui.add_button("Download per-realization results (CSV)", icon="download")
        for control in (self.quantity, self.slipper):
            self.choices.on_change(control, lambda user: self._draw_table())
        for control in (self.quantity, self.axis, self.slipper):
            self.choices.on_change(control, lambda user: self._draw_sweep())
        for control in (self.quantity, self.slipper, self.case):
            self.choices.on_change(control, lambda user: self._draw_distribution())
        self.export.on_click(lambda _: self._export())

    def _show_study(self, entry: StudyEntry, data: StudyData) -> None:
        done = sum(c.realizations for c in data.cases)
        failures = "".join(f"\n\n⚠ {html.escape(f, quote=False)}" for f in data.failures[:5])
        self.status.content = (
            f"**{html.escape(data.title)}**: {len(data.cases)} cases, {done} rides done "
            f"({entry.status}); units {data.units}; seed entropy {data.entropy}.{failures}"
        )
        cases = [CaseData(c.index, c.parameters, c.arrays) for c in data.cases if c.realizations]
        layout = data.spec.get("tables", "generic")
        text = summary_tables(cases, data.slippers, data.dof_names, data.units, layout) if cases else ""
        self.tables.content = (
            '<pre style="font-size:9.5px;line-height:1.25;overflow-x:auto;margin:0">' + html.escape(text) + "</pre>"
        )
        ensembles = [c for c in data.cases if c.realizations]
        self.choices.refill(self.quantity, list(quantities(data)))
        self.choices.refill(self.axis, data.axis_names or ["(no swept parameter)"])
        self.choices.refill(self.case, [c.label for c in ensembles] or ["(none)"])
        self._draw_table()
        self._draw_sweep()
        self._draw_distribution()

    def _draw_table(self) -> None:
        data = self.data
        if data is None or self.quantity.value not in quantities(data):
            return
        self.table.content = table_html(data, self.quantity.value, self._slippers())

    # ---- result against a swept parameter

    def _slippers(self) -> list[str | None]:
        data = self.data
        per_slipper = quantities(data).get(self.quantity.value, ("", True))[1]
        if not per_slipper:
            return [None]
        if self.slipper.value == ALL:
            return charts.slipper_order(data.slippers)
        return [self.slipper.value] if self.slipper.value in data.slippers else charts.slipper_order(data.slippers)

    def _draw_sweep(self) -> None:
        data = self.data
        if data is None or self.quantity.value not in quantities(data):
            return
        axis = self.axis.value if self.axis.value in data.axis_names else None
        chart = sweep_chart(data, self.quantity.value, axis, self._slippers())
        if chart is None:
            return
        with self.session.atomic():
            self.sweep.draw(
                chart.columns, chart.series, bands=chart.bands, legend=chart.legend, title=chart.title,
                axes=chart.axes, scales=chart.scales, x_range=chart.x_range,
            )  # fmt: skip
        self.sweep_caption.content = _caption(chart.caption)
        self.sweep_key.content = chart.key

    # ---- one case's ensemble

    def _draw_distribution(self) -> None:
        data = self.data
        if data is None or self.quantity.value not in quantities(data):
            return
        case = next((c for c in data.cases if c.label == self.case.value), None)
        if case is None or not case.realizations:
            return
        unit = quantities(data)[self.quantity.value][0]
        samples = {s: values(data, case.arrays, self.quantity.value, s) for s in self._slippers()}
        samples = {s: v[np.isfinite(v)] for s, v in samples.items()}
        most = max((v.size for v in samples.values()), default=0)
        if most < 2:
            # One ride (or one that did not diverge): no distribution to draw.
            with self.session.atomic():
                self.histogram.visible = False
                self.exceedance.visible = False
            self.distribution_note.content = _caption(
                f"<b>{html.escape(case.label)}</b> has {_rides(most)}: there is nothing to histogram and no "
                "exceedance curve (they need an ensemble: a study with realizations &gt; 1)."
            )
            return
        chart = histogram_chart(self.quantity.value, unit, samples)
        n = case.realizations
        self.distribution_note.content = _caption(
            f"<b>{html.escape(case.label)}</b>: {html.escape(self.quantity.value)} [{html.escape(unit)}] "
            f"over its {n} realizations."
        )
        with self.session.atomic():
            self.histogram.draw(
                chart.columns, chart.series, title=chart.title, axes=chart.axes, scales=chart.scales,
                legend=chart.legend,
            )  # fmt: skip
            exceedance = exceedance_chart(self.quantity.value, unit, samples)
            if exceedance is None:
                self.exceedance.visible = False
            else:
                self.exceedance.draw(
                    exceedance.columns, exceedance.series, title=exceedance.title, axes=exceedance.axes,
                    scales=exceedance.scales, legend=exceedance.legend,
                )  # fmt: skip

    def _export(self) -> None:
        data = self.data
        if data is None:
            return
        names = list(quantities(data))
        header = ["case", *[f"param.{a}" for a in data.axis_names], "realization", "status"]
        columns = []
        for q in names:
            unit, per = quantities(data)[q]
            for s in charts.slipper_order(data.slippers) if per else [None]:
                header.append(f"{s + ' ' if s else ''}{q} [{unit}]")
                columns.append((q, s))
        rows = []
        for c in data.cases:
            if not c.realizations:
                continue
            cols = [values(data, c.arrays, q, s) for q, s in columns]
            params = [
                json.dumps(v) if isinstance(v, dict | list) else v
                for v in (c.parameters.get(a) for a in data.axis_names)
            ]
            for r in range(c.realizations):
                status = "succeeded" if c.arrays["status"][r] == 0 else "diverged"
                rows.append([c.index, *params, int(c.arrays["realization"][r]), status, *(float(v[r]) for v in cols)])
        self.session.download(f"study{data.id}-results.csv", csv_bytes(header, rows))


def _transparent(hex_color: str, alpha: float = 0.15) -> str:
    h = hex_color.lstrip("#")
    r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    return f"rgba({r},{g},{b},{alpha})"


def sweep_key(slippers, group_labels: list[str], ensemble: bool, *, categorical: bool = False) -> str:
    """The sweep chart's key, whole (every slipper and every group, wrapping): each line drawn as
    the chart draws it. With several slippers and groups: a row per group, a swatch per slipper."""
    rows = []
    for gi, group in enumerate(group_labels or [""]):
        items = []
        for s in slippers:
            stroke, dash = charts.group_style(gi, s, slippers=len(slippers))
            name = s or ("value" if not group else "")
            items.append(
                f'<span style="white-space:nowrap">{_swatch(stroke, dash, points=categorical)} '
                f"{html.escape(name)}</span>"
            )
        head = f"<b>{html.escape(group)}</b>: " if group else ""
        rows.append(head + " &nbsp; ".join(items))
    if ensemble:
        rows.append(
            f"points: median; small points: p{BAND[0]} and p{BAND[1]} of the realizations"
            if categorical
            else f"shaded: p{BAND[0]}–p{BAND[1]} of the realizations, line: median"
        )
    return '<div style="font-size:0.78em;line-height:1.6">' + "<br>".join(rows) + "</div>"


def table_html(data: StudyData, quantity: str, slippers: list[str | None]) -> str:
    """Cases down, slippers across (Table 3's layout); an ensemble's cells are mean and p99."""
    unit, _ = quantities(data)[quantity]
    axes = data.axis_names
    cases = [c for c in data.cases if c.realizations]
    ensemble = any(c.realizations > 1 for c in cases)
    head = "".join(f"<th>{html.escape(a)}</th>" for a in axes) + "".join(
        f"<th>{html.escape(s or quantity)}</th>" for s in slippers
    )
    rows = []
    for c in cases:
        cells = "".join(f"<td>{html.escape(axis_label(c.parameters.get(a)))}</td>" for a in axes)
        for s in slippers:
            v = values(data, c.arrays, quantity, s)
            v = v[np.isfinite(v)]
            if not v.size:
                cells += "<td>—</td>"
            elif ensemble:
                cells += f"<td>{_fmt(v.mean())} <span style='color:#777'>({_fmt(np.percentile(v, 99))})</span></td>"
            else:
                cells += f"<td>{_fmt(v[0])}</td>"
        rows.append(f"<tr>{cells}</tr>")
    note = "mean (p99) over the realizations" if ensemble else "one ride per case"
    return (
        f'<div style="font-size:0.78em"><b>{html.escape(quantity)}</b> [{html.escape(unit)}], {note}'
        '<table style="border-collapse:collapse;width:100%;text-align:right" cellpadding="2">'
        f'<tr style="border-bottom:1px solid #ccc">{head}</tr>{"".join(rows)}</table></div>'
    )


def _fmt(x: float) -> str:
    x = float(x)
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.4g}"


# ---- the sweep chart, built without a GUI (tests read it as it is sent)


@dataclass
class SweepChart:
    columns: list[np.ndarray]
    series: list
    bands: list
    axes: tuple
    scales: dict
    title: str
    caption: str
    key: str
    legend: object
    x_range: tuple[float, float] | None = None
    categories: list[str] | None = None  # the x axis's category labels (None: numeric)


def axis_unit(data: StudyData, axis: str | None) -> str:
    """The unit of swept parameter ``axis`` in the study's units, from its path ("" when it has none:
    a category such as the profile, or a path of no known unit)."""
    from solver.units import unit_system

    if axis is None:
        return ""
    spec_axes = list(data.spec.get("grid") or []) + [a for g in data.spec.get("zip") or [] for a in g]
    path = axis
    for a in spec_axes:
        paths = [a["path"]] if isinstance(a.get("path"), str) else list(a.get("path") or [])
        if a.get("name", paths[0] if paths else None) == axis and paths:
            path = paths[0]
            break
    template = AXIS_UNITS.get(path)
    if template is None:
        return ""
    u = unit_system(data.units)
    return template.format(force=u.force, length=u.length, mass=u.mass)


def category_labels(values: list) -> list[str]:
    """A label per category: a profile by its kind, and by what else tells it from the others when
    two share a kind (``montecarlo, correlation=rail``)."""
    base = [axis_label(v) for v in values]
    labels = list(base)
    for i, v in enumerate(values):
        twins = [w for j, w in enumerate(values) if j != i and base[j] == base[i]]
        if not isinstance(v, dict) or not twins or not all(isinstance(w, dict) for w in twins):
            continue
        # What tells it apart: the keys both have with other values, else any key that differs.
        differ = [k for k in v if k != "kind" and all(k in w and w[k] != v[k] for w in twins)]
        differ = differ or [k for k in v if k != "kind" and any(w.get(k) != v[k] for w in twins)]
        labels[i] = ", ".join([base[i], *(f"{k}={axis_label(v[k])}" for k in differ)])
    return labels


def short_name(quantity: str) -> str:
    """A result's name without its parenthesis (the title and the y axis say this much)."""
    return quantity.split(" (")[0]


def _finite_indices(y: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.flatnonzero(np.isfinite(y)))


def sweep_chart(data: StudyData, quantity: str, axis: str | None, slippers: list[str | None]) -> SweepChart | None:
    """The result-against-a-swept-parameter chart: one line per slipper and per value of the other
    swept parameters ("group"), no two groups of one colour and dash; a numeric axis as numbers
    (tick labels spaced to fit), a categorical one (a profile, say) as evenly spaced points labelled
    by category, not joined; every axis labelled with its unit; the legend live (hover values)."""
    unit = quantities(data)[quantity][0]
    cases = [c for c in data.cases if c.realizations]
    if not cases:
        return None
    raw = [c.parameters.get(axis) if axis else c.index for c in cases]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    keys = list(dict.fromkeys(json.dumps(v, sort_keys=True) for v in raw))
    categories = None if numeric else category_labels([json.loads(k) for k in keys])

    def x_of(v) -> float:
        return float(v) if numeric else float(keys.index(json.dumps(v, sort_keys=True)))

    others = [a for a in data.axis_names if a != axis]
    groups: dict[tuple, list] = {}
    for c in cases:
        key = tuple(json.dumps(c.parameters.get(a), sort_keys=True) for a in others)
        groups.setdefault(key, []).append(c)
    xs = np.array(sorted({x_of(v) for v in raw}))
    x_name = axis or "case"
    x_unit = axis_unit(data, axis)
    x_label = f"{x_name} [{x_unit}]" if x_unit else x_name
    columns, series, bands = [xs], [charts.x_series(x_label)], []
    ensemble = any(c.realizations > 1 for c in cases)
    group_labels = [
        ", ".join(f"{a} = {axis_label(json.loads(k))}" for a, k in zip(others, key, strict=True)) for key in groups
    ]
    for (gi, members), slipper in itertools.product(enumerate(groups.values()), slippers):
        name = " · ".join(p for p in (slipper, group_labels[gi]) if p) or short_name(quantity)
        stroke, dash = charts.group_style(gi, slipper, slippers=len(slippers))
        med, lo, hi = (np.full(len(xs), np.nan) for _ in range(3))
        for c in members:
            v = values(data, c.arrays, quantity, slipper)
            v = v[np.isfinite(v)]
            if not v.size:
                continue
            i = int(np.searchsorted(xs, x_of(c.parameters.get(axis) if axis else c.index)))
            med[i] = np.median(v)
            lo[i], hi[i] = np.percentile(v, BAND)
        real = _finite_indices(med)  # points only where the group has a case (the rest is filled in)
        label = f"{name} (median)" if ensemble else name
        if numeric:
            s = charts.line(label, stroke, width=2.0, dash=dash)
            s["points"] = uplot.Series_Points(show=True, size=6, stroke=stroke, fill=stroke, filter=real)
        else:
            s = charts.dots(label, stroke, size=8.0)
            s["points"]["filter"] = real
        columns.append(med)
        series.append(s)
        if ensemble:
            columns += [hi, lo]
            if numeric:
                series += [
                    charts.line(f"{name} p{BAND[1]}", stroke, width=0.5, dash=(2, 2)),
                    charts.line(f"{name} p{BAND[0]}", stroke, width=0.5, dash=(2, 2)),
                ]
                bands.append({"series": (len(series) - 2, len(series) - 1), "fill": _transparent(stroke)})
            else:  # a category's spread: its p10 and p90 as small points above and below the median
                for p in (BAND[1], BAND[0]):
                    series.append(charts.dots(f"{name} p{p}", stroke, size=4.0))
                    series[-1]["points"]["filter"] = real
    y_cols = columns[1:]
    if categories:
        x_axis = charts.categorical_axis(x_label, categories)
    else:
        x_axis = uplot.Axis(label=x_label, space=charts.x_space(xs))
    axes = charts.axes(x_label, f"{short_name(quantity)} [{unit}]", y_size=charts.y_axis_size(*y_cols),
                       x_axis=x_axis)  # fmt: skip
    title = f"{short_name(quantity)} against {x_name}"
    band_words = f" Shaded: p{BAND[0]}–p{BAND[1]} over the realizations; line: median." if ensemble else ""
    if categories:
        band_words = f" Big points: median; small: p{BAND[0]} and p{BAND[1]} over the realizations." if ensemble else ""
    caption = (
        f"<b>{html.escape(quantity)}</b> [{html.escape(unit)}] against <b>{html.escape(x_name)}</b>"
        + (f" [{html.escape(x_unit)}]" if x_unit else "")
        + (" (categories, evenly spaced)" if categories else "")
        + f".{band_words} Hover for values."
    )
    return SweepChart(
        columns=columns, series=series, bands=bands, axes=axes, scales=charts.scales(), title=title,
        caption=caption, key=sweep_key(slippers, group_labels, ensemble, categorical=bool(categories)),
        legend=uplot.Legend(show=True, live=True),
        x_range=charts.category_range(len(categories)) if categories else None, categories=categories,
    )  # fmt: skip


def _rides(n: int) -> str:
    return "no ride that succeeded" if n == 0 else "one realization" if n == 1 else f"{n} realizations"


def histogram_chart(quantity: str, unit: str, samples: dict) -> SweepChart:
    """One case's histogram per slipper, as staircase outlines on shared bins."""
    pooled = np.concatenate([v for v in samples.values() if v.size] or [np.zeros(1)])
    bins = int(np.clip(np.ceil(np.sqrt(pooled.size)), 5, 40))
    lo, hi = float(pooled.min()), float(pooled.max())
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, bins + 1)
    x_label = f"{short_name(quantity)} [{unit}]"
    columns, series = [], [charts.x_series(x_label)]
    for i, (s, v) in enumerate(samples.items()):
        counts, _ = np.histogram(v, edges)
        x, y = charts.staircase(edges, counts)
        if not columns:
            columns.append(x)
        columns.append(y)
        series.append(charts.line(s or short_name(quantity), charts.color(s or "", i), width=1.5))
    axes = charts.axes(x_label, "rides per bin [count]", y_size=charts.y_axis_size(*columns[1:]))
    axes[0]["space"] = charts.x_space(edges)
    return SweepChart(
        columns=columns, series=series, bands=[], axes=axes, scales=charts.scales(),
        title=f"Histogram of {short_name(quantity)}", caption="", key="", legend=uplot.Legend(show=True, live=True),
    )  # fmt: skip


def exceedance_chart(quantity: str, unit: str, samples: dict) -> SweepChart | None:
    """The value exceeded once in T realizations per slipper: observed points and the Gumbel fit."""
    from solver.study.statistics import ensemble_statistics

    curves = {}
    for s, v in samples.items():
        if v.size >= 2:
            st = ensemble_statistics(v)
            curves[s] = (1.0 / st.exceedance_probabilities, st.exceedance_values, st.gumbel)
    if not curves:
        return None
    # One T axis for all slippers: theirs coincide unless some rides diverged (then fewer values);
    # a shorter sample is read off its own curve (log T) at the longest one's return periods.
    T = max((c[0] for c in curves.values()), key=len)
    cols, series = [T], [charts.x_series("T [realizations]")]
    for i, (s, (t, x, gumbel)) in enumerate(curves.items()):
        stroke = charts.color(s or "", i)
        name = s or short_name(quantity)
        cols.append(x if len(t) == len(T) else np.interp(np.log(T), np.log(t), x))
        series.append(charts.dots(f"{name} observed", stroke))
        if np.isfinite(gumbel.location) and np.isfinite(gumbel.scale):
            cols.append(np.array([gumbel.return_level(tt) for tt in T]))
            series.append(charts.line(f"{name} Gumbel fit", stroke, dash=(5, 3)))
    y_label = f"{short_name(quantity)} [{unit}]"
    axes = charts.axes("return period T [realizations], log scale", y_label, y_size=charts.y_axis_size(*cols[1:]))
    return SweepChart(
        columns=cols, series=series, bands=[], axes=axes, scales=charts.scales(x_log=True),
        title="Value exceeded once in T realizations", caption="", key="",
        legend=uplot.Legend(show=True, live=True),
    )  # fmt: skip


def _caption(text: str) -> str:
    return f'<div style="font-size:0.78em;line-height:1.35;margin:2px 0">{text}</div>'


def _swatch(stroke: str, dash, *, points: bool = False) -> str:
    """An inline line (or point) drawn as the chart draws it: its colour and its dash."""
    if points:
        return (
            '<svg width="26" height="10" style="vertical-align:middle">'
            f'<circle cx="13" cy="5" r="3.5" fill="{stroke}"/></svg>'
        )
    pattern = f' stroke-dasharray="{" ".join(str(d) for d in dash)}"' if dash else ""
    return (
        '<svg width="34" height="10" style="vertical-align:middle">'
        f'<line x1="1" y1="5" x2="33" y2="5" stroke="{stroke}" stroke-width="2"{pattern}/></svg>'
    )
