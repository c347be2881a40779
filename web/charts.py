"""uPlot chart pieces shared by the panels: slipper colours, series, axes, peak markers, histograms.

viser passes uPlot options through as JSON, so nothing here can be a JavaScript callback: a
peak is marked by drawing a series' points only at the peak samples (uPlot's ``points.filter``
takes a fixed index list), and a histogram is drawn as its staircase outline. uPlot cannot range
an axis over NaN (viser hands it Float64Arrays, where a gap can only be NaN, not null), so no
chart data here is ever NaN. Every chart zooms by dragging across it and opens larger with its
expand button.

A time chart can carry a *time cursor* (the instant the 3-D ride animation shows): a grey spike,
0 everywhere but 1 at the chart's sample nearest the cursor's time, on a scale of its own fixed
to [0, 1], so it reaches from the bottom of the plot to the top. Moving it sends the chart's data again, not its options,
which uPlot redraws in place (the engineer's zoom stays).
"""

from __future__ import annotations

import numpy as np
import viser.uplot as uplot

# The thesis's slipper order, one colour each, kept the same in every chart and table.
SLIPPER_ORDER = ("F1", "F2", "A1", "A2")
SLIPPER_COLORS = {"F1": "#d62728", "F2": "#1f77b4", "A1": "#2ca02c", "A2": "#ff7f0e"}
OTHER_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
# A group's colour when it is the only line per group (one slipper, or a result of the whole sled):
# the categorical palette, ten hues, none repeated before the tenth group.
GROUP_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
                "#7f7f7f")  # fmt: skip
# A group's dash (on, off, … in px): solid, then patterns a reader tells apart at a glance.
GROUP_DASHES = (None, (8, 4), (2, 3), (10, 3, 2, 3), (4, 4), (12, 3, 2, 3, 2, 3), (1, 5), (16, 5))
# The shade of a slipper's colour per group when every slipper is drawn (its hue stays the slipper's).
GROUP_SHADES = (0.0, -0.35, 0.45, -0.6, 0.25, -0.15, 0.6, -0.45)
CURSOR_SCALE = "cursor"
CURSOR_LABEL = "▏ time of the 3-D view"
CURSOR_COLOR = "#555555"
CURSOR = uplot.Cursor(drag=uplot.Cursor_Drag(x=True, y=False), focus=uplot.Cursor_Focus(prox=16))


def slipper_order(names) -> list[str]:
    names = list(names)
    return [n for n in SLIPPER_ORDER if n in names] + [n for n in names if n not in SLIPPER_ORDER]


def color(name: str, i: int = 0) -> str:
    return SLIPPER_COLORS.get(name, OTHER_COLORS[i % len(OTHER_COLORS)])


def shade(hex_color: str, amount: float) -> str:
    """``hex_color`` mixed toward white (amount > 0) or black (amount < 0) by |amount|."""
    h = hex_color.lstrip("#")
    rgb = np.array([int(h[i : i + 2], 16) for i in (0, 2, 4)], dtype=float)
    target = 255.0 if amount > 0 else 0.0
    out = np.round(rgb + abs(amount) * (target - rgb)).astype(int)
    return "#" + "".join(f"{int(c):02x}" for c in out)


def group_style(group: int, slipper: str | None, *, slippers: int) -> tuple[str, tuple | None]:
    """(stroke, dash) of group ``group``'s line for ``slipper``: no two groups share both. With one
    line per group (``slippers`` ≤ 1) a group's colour comes from ``GROUP_COLORS``; with several
    slippers the slipper's colour, shaded per group. The dash is ``GROUP_DASHES[group]`` (cycled with
    the shade past their length, so a (colour, dash) pair repeats only after 8 × 10 or 8 × 8 groups)."""
    dash = GROUP_DASHES[group % len(GROUP_DASHES)]
    if slippers <= 1:
        return GROUP_COLORS[group % len(GROUP_COLORS)], dash
    base = color(slipper or "", 0)
    turn = group // len(GROUP_DASHES)  # the dashes ran out: shift the shades by one
    return shade(base, GROUP_SHADES[(group + turn) % len(GROUP_SHADES)]), dash


def label_width(text: str, *, px_per_char: float = 7.0) -> float:
    """The width in px of a tick label in uPlot's axis font (12 px system-ui on the canvas: a digit
    is ~6.7 px), generously."""
    return px_per_char * len(text)


def tick_text(v: float) -> str:
    """A number as uPlot's numeric axis writes it (thousands grouped, up to 3 decimals)."""
    v = float(v)
    text = f"{v:,.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def y_axis_size(*columns, log: bool = False) -> int:
    """The px a y axis needs for its ticks and tick labels (uPlot's ``size``; the rotated axis label
    gets its ``labelSize`` beyond it, so a ``size`` narrower than the labels puts them under it)."""
    finite = [np.asarray(c, float)[np.isfinite(c)] for c in columns]
    finite = [c for c in finite if c.size]
    if not finite:
        return 60
    lo, hi = min(float(c.min()) for c in finite), max(float(c.max()) for c in finite)
    if log:
        labels = [tick_text(v) for v in (lo, hi)]
    else:
        # Ticks are multiples of a step of about a quarter of the range, with its decimals.
        span = hi - lo or abs(hi) or 1.0
        step = 10.0 ** np.floor(np.log10(span / 4.0))
        decimals = int(np.clip(-np.floor(np.log10(step)), 0, 3))
        labels = [f"{v:,.{decimals}f}" for v in (lo - step, hi + step)]
    widest = max(label_width(t) for t in labels)
    return max(40, int(np.ceil(widest + 10 + 5 + 8)))  # tick 10 and gap 5 (uPlot's), 8 to spare


def x_space(values) -> int:
    """uPlot's ``space`` (the least px between x ticks) for ticks as wide as these values' labels."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if not values.size:
        return 50
    widest = max(label_width(tick_text(v)) for v in (values.min(), values.max()))
    return int(np.ceil(widest + 16))


def categorical_axis(label: str, categories: list[str]) -> uplot.Axis:
    """An x axis whose ticks are the categories, one at each of 0, 1, … (evenly spaced)."""
    axis = uplot.Axis(label=label, space=10)
    axis["splits"] = tuple(float(i) for i in range(len(categories)))
    axis["values"] = tuple(categories)
    return axis


def category_range(n: int) -> tuple[float, float]:
    """The x range that centres n categories at 0 … n−1 with half a step of room either side."""
    return -0.5, n - 0.5


def x_series(label: str) -> uplot.Series:
    return uplot.Series(label=label)


def line(label: str, stroke: str, *, scale: str = "y", width: float = 1.25, dash=None) -> uplot.Series:
    # Points off: uPlot would draw one on every sample of a sparse line (a histogram's corners).
    s = uplot.Series(label=label, stroke=stroke, width=width, scale=scale, points=uplot.Series_Points(show=False))
    if dash:
        s["dash"] = tuple(dash)
    return s


def marked(series: uplot.Series, indices, *, size: float = 9.0) -> uplot.Series:
    """``series`` with points drawn at ``indices`` only (e.g. the samples of its peaks)."""
    stroke = series.get("stroke", "#000000")
    out = dict(series)
    out["points"] = uplot.Series_Points(
        show=True, size=size, width=2, stroke=stroke, fill="#ffffff", filter=tuple(int(i) for i in indices)
    )
    return uplot.Series(**out)


def dots(label: str, stroke: str, *, size: float = 5.0, scale: str = "y") -> uplot.Series:
    """Points without a line (an empirical distribution, categories): the line is fully transparent
    and 0 wide, so the legend's swatch is the points' colour (uPlot takes the points' stroke for the
    marker of a series of width 0)."""
    return uplot.Series(
        label=label,
        stroke="rgba(0,0,0,0)",
        width=0,
        scale=scale,
        points=uplot.Series_Points(show=True, size=size, width=1.5, stroke=stroke, fill=stroke, space=0),
    )


def axes(
    x_label: str, y_label: str, y2_label: str | None = None, y2_scale: str = "y2", *, y_size: int = 60, x_axis=None
) -> tuple[uplot.Axis, ...]:
    """``y_size``: the px of the y axis (``y_axis_size`` of the data: its label clears its ticks);
    ``x_axis``: an x axis of one's own (``categorical_axis``; its label then is its own)."""
    x = x_axis if x_axis is not None else uplot.Axis(label=x_label)
    out = [x, uplot.Axis(label=y_label, scale="y", size=int(y_size))]
    if y2_label:
        out.append(uplot.Axis(label=y2_label, scale=y2_scale, side=1, size=50, grid=uplot.Axis_Grid(show=False)))
    return tuple(out)


def scales(*extra: str, x_log: bool = False, y_log: bool = False) -> dict[str, uplot.Scale]:
    out = {"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)}
    if x_log:
        out["x"]["distr"] = 3
    if y_log:
        out["y"] = uplot.Scale(auto=True, distr=3)
    for name in extra:
        out[name] = uplot.Scale(auto=True)
    return out


def staircase(edges: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outline of a histogram from 0 up each bin and back to 0: x runs over the bin edges, each
    twice, the second a millionth of the range past the first so x stays strictly increasing (uPlot's
    requirement) and never below the first edge (an edge at 0 would read "-0"), y the counts."""
    edges = np.asarray(edges, dtype=float)
    eps = 1e-6 * (edges[-1] - edges[0] or 1.0)
    x = np.empty(2 * len(edges))
    x[0::2] = edges
    x[1::2] = edges + eps
    y = np.zeros_like(x)
    c = np.asarray(counts, dtype=float)
    y[1:-1:2] = c
    y[2:-1:2] = c
    return x, y


def nearest_index(t: np.ndarray, time: float) -> int:
    return int(np.clip(np.searchsorted(t, time), 0, len(t) - 1))


class Chart:
    """A uPlot chart that is replaced, not updated, when its content changes.

    viser's client keeps a chart's zoom across data updates by carrying the relative x range
    over; when the new data spans a different range (another quantity, another case) that
    carries a stale window over with it. A fresh chart starts at its data's full range — or at
    ``x_range`` when given (a window the engineer can zoom out of by double-clicking). Each chart
    sits in a borderless folder of its own, so a replacement takes the old one's place.
    """

    def __init__(self, gui, *, height: int | None = None, aspect: float | None = None, sync: str | None = None):
        """``height`` in px, or ``aspect`` (width / height): a chart of an aspect grows with its
        width, so the expanded one is as much taller as it is wider. ``sync``: charts of one key
        share their hover cursor by x value (uPlot's cursor sync: the ride's charts, all in time)."""
        self.gui = gui
        self.height = height
        self.aspect = aspect
        self.cursor_options = (
            CURSOR if sync is None else uplot.Cursor(**CURSOR, sync=uplot.Cursor_Sync(key=sync, scales=("x", None)))
        )
        self.folder = gui.add_folder(None, visible=False)
        self.handle = None
        self._data: tuple[np.ndarray, ...] | None = None  # without the cursor column
        self.cursor: int | None = None  # the sample of the time cursor, when the chart has one

    def draw(
        self, data, series, *, title: str, axes, scales, bands=None, legend=None, x_range=None, cursor=None
    ) -> None:
        """Call inside the session's ``atomic()`` so the old chart and the new swap in one step.
        ``cursor``: the time (x) of a time cursor to draw (None: the chart has none)."""
        scales = dict(scales)
        series = list(series)
        if x_range is not None:
            scales["x"] = uplot.Scale(time=False, auto=True, range=(float(x_range[0]), float(x_range[1])))
        data = tuple(_signless_zero(_gapless(np.asarray(d, dtype=np.float64))) for d in data)
        self._data = data
        self.cursor = None if cursor is None else nearest_index(data[0], float(cursor))
        if cursor is not None:
            scales[CURSOR_SCALE] = uplot.Scale(auto=False, range=(0.0, 1.0))
            series.append(line(CURSOR_LABEL, CURSOR_COLOR, scale=CURSOR_SCALE, width=1.5))
        with self.folder:
            new = self.gui.add_uplot(
                data + self._cursor_column(),
                tuple(series),
                title=title,
                axes=axes,
                scales=scales,
                bands=tuple(bands) if bands else None,
                legend=legend,
                cursor=self.cursor_options,
                **({"height": self.height} if self.aspect is None else {"aspect": self.aspect}),
            )
        if self.handle is not None:
            self.handle.remove()
        self.handle = new
        self.folder.visible = True

    def move_cursor(self, t: float) -> None:
        """Put the time cursor at the sample nearest ``t`` (a chart without a cursor ignores it)."""
        if self.handle is None or self.cursor is None or self._data is None:
            return
        index = int(np.argmin(np.abs(self._data[0] - float(t))))
        if index == self.cursor:
            return
        self.cursor = index
        self.handle.data = self._data + self._cursor_column()

    def _cursor_column(self) -> tuple[np.ndarray, ...]:
        if self.cursor is None or self._data is None:
            return ()
        spike = np.zeros(len(self._data[0]))
        spike[int(np.clip(self.cursor, 0, len(spike) - 1))] = 1.0
        return (spike,)

    @property
    def visible(self) -> bool:
        return self.folder.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.folder.visible = value


def _signless_zero(y: np.ndarray) -> np.ndarray:
    """-0.0 as 0.0, and a value within 1e-9 of the column's largest magnitude of 0 as 0 (rounding
    noise): uPlot's hover value of either reads "-0"."""
    if not y.size:
        return y
    top = float(np.max(np.abs(y)))
    out = np.where(np.abs(y) <= 1e-9 * top, 0.0, y)
    return out + 0.0


def _gapless(y: np.ndarray) -> np.ndarray:
    """NaN samples filled by linear interpolation between their finite neighbours (all-NaN: 0)."""
    bad = ~np.isfinite(y)
    if not bad.any():
        return y
    good = np.flatnonzero(~bad)
    if not good.size:
        return np.zeros_like(y)
    out = y.copy()
    out[bad] = np.interp(np.flatnonzero(bad), good, y[good])
    return out
