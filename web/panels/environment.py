"""Environment panel: the payload environment of a study case at chosen grids, and a test record on it.

What a test engineer takes from a ride: the shock response spectrum and the PSD at the payload's
mounting points, with the ensemble's P50, P95/50 and maximum over the case's realizations
(``solver.ride.environments``; log-log charts), the overall and 1/3-octave g rms, and a measured
accelerometer record (CSV: time and channels) processed the same way and overlaid, with its
per-band margin over P95/50 in dB. The realizations are ridden again at every step when
"Compute" is pressed (``web.environment``).
"""

from __future__ import annotations

import csv
import html
import io
import tempfile
from pathlib import Path

import numpy as np

from solver.environment.psd import WelchSettings
from web import charts
from web.backend.base import StudyData, StudyEntry
from web.environment import MAX_RIDES, case_environment
from web.export import csv_bytes
from web.panels.pickers import StudyPicker, StudyView
from web.session import Session

CHART_HEIGHT = 260
LEVEL_STYLE = (("p50", "P50", "#1f77b4", None, 2.0), ("p95_50", "P95/50", "#d62728", (6, 3), 2.0),
               ("maximum", "max", "#2ca02c", None, 1.0))  # fmt: skip
TEST_COLOR = "#000000"
NO_CASE = "(no other case)"
OTHER_STYLE = (("p50", "P50", "#ff7f0e", None, 1.5), ("p95_50", "P95/50", "#9467bd", (6, 3), 1.5))


# "Download charts (PNG)": the page composes each uPlot chart of this tab (title, plot canvas,
# legend with its colours, the x entry left out) on a white canvas and saves it; the server never
# sees the pixels.
_PNG_JS = """(function (button) {
  var panel = button.closest('[role=tabpanel]') || document;
  var charts = panel.querySelectorAll('.uplot');
  charts.forEach(function (chart, k) {
    var plot = chart.querySelector('canvas');
    if (!plot) return;
    var title = (chart.querySelector('.u-title') || {}).textContent || 'chart';
    var items = Array.prototype.slice.call(chart.querySelectorAll('.u-legend .u-series')).slice(1);
    var ratio = plot.width / plot.clientWidth || 1, pad = 28 * ratio, row = 18 * ratio;
    var out = document.createElement('canvas');
    out.width = plot.width; out.height = plot.height + pad + row * (items.length + 1);
    var g = out.getContext('2d');
    g.fillStyle = '#ffffff'; g.fillRect(0, 0, out.width, out.height);
    g.fillStyle = '#222222'; g.font = (14 * ratio) + 'px sans-serif'; g.fillText(title, 8 * ratio, 19 * ratio);
    g.drawImage(plot, 0, pad);
    g.font = (12 * ratio) + 'px sans-serif';
    items.forEach(function (item, i) {
      var marker = item.querySelector('.u-marker'), label = item.querySelector('.u-label');
      var y = plot.height + pad + row * (i + 1);
      if (marker) { g.fillStyle = getComputedStyle(marker).borderColor || '#000'; g.fillRect(8 * ratio, y - 10 * ratio, 12 * ratio, 10 * ratio); }
      g.fillStyle = '#222222'; g.fillText(label ? label.textContent : '', 26 * ratio, y);
    });
    var a = document.createElement('a');
    a.download = title.replace(/[^A-Za-z0-9.]+/g, '_').slice(0, 60) + '.png';
    a.href = out.toDataURL('image/png');
    document.body.appendChild(a); a.click(); a.remove();
  });
})(this)"""
PNG_BUTTON = (
    '<button type="button" class="sledyne-png" style="width:100%;padding:6px;border:1px solid #1c7ed6;'
    'border-radius:4px;background:#fff;color:#1c7ed6;cursor:pointer" onclick="'
    + html.escape(" ".join(_PNG_JS.split()))
    + '">Download charts (PNG)</button>'
)


class EnvironmentPanel(StudyView):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.env = None
        self.other_env = None  # the compared case's, on the same channels and settings
        self.notes: list[str] = []
        self.test = None  # (label, solver.ride.environments.TestComparison)
        self._record: bytes | None = None
        self.studies = StudyPicker(
            self, on_pick=self._show_study, ridden_only=True,
            empty="No studies in the archive yet: submit one in **New study**.",
        )  # fmt: skip
        self.case = gui.add_dropdown("Case", ("(none)",))
        self.grids = gui.add_text("Grids", "", hint="comma-separated grid ids (a planar ride: its mass points)")
        self.direction = gui.add_dropdown("Direction", ("z", "y", "x"), hint="basic direction of the accelerometers")
        self.rides = gui.add_number("Realizations", 8, min=1, max=MAX_RIDES, step=1, hint="the case's first N")
        self.q = gui.add_number("SRS Q", 10.0, min=1.0, max=100.0, step=0.5, hint="amplification, ζ = 1/(2Q)")
        self.other = gui.add_dropdown("Compare with", (NO_CASE,), hint="another case of the study, overlaid")
        self.compute = gui.add_button("Compute environment", icon="player-play")
        self.status = gui.add_markdown("")
        self.channel = gui.add_dropdown("Channel", ("(none)",), hint="the channel the charts show")
        self.srs_chart = charts.Chart(gui, height=CHART_HEIGHT)
        self.psd_chart = charts.Chart(gui, height=CHART_HEIGHT)
        self.table = gui.add_markdown("")
        self.upload = gui.add_upload_button("Test record (CSV)", icon="upload", hint="time [s] and channel columns")
        self.test_column = gui.add_dropdown("Test channel", ("(none)",), hint="the record's column to overlay, in g")
        self.export = gui.add_button("Download levels (CSV)", icon="download")
        self.png = gui.add_html(PNG_BUTTON)  # drawn and saved by the browser: the charts are its canvases
        self.choices.on_change(self.case, lambda user: self._pick_case())
        self.compute.on_click(lambda _: self.run())
        self.choices.on_change(self.channel, lambda user: self._draw())
        self.upload.on_upload(lambda event: self._uploaded(event.target.value))
        self.choices.on_change(self.test_column, lambda user: self._compare())
        self.export.on_click(lambda _: self._export())

    # ---- choosing

    def _show_study(self, entry: StudyEntry, data: StudyData) -> None:
        cases = [c for c in data.cases if c.realizations]
        if not cases:
            self.status.content = f"Study {entry.id} has no finished realizations yet ({entry.status})."
            return
        self.choices.refill(self.case, [c.label for c in cases])
        self.choices.refill(self.other, [NO_CASE] + [c.label for c in cases])
        self._pick_case()

    def _case(self):
        if self.data is None:
            return None
        return next((c for c in self.data.cases if c.label == self.case.value), None)

    def _pick_case(self) -> None:
        case = self._case()
        if case is None:
            return
        self.rides.max = min(case.realizations, MAX_RIDES)
        self.rides.value = min(int(self.rides.value), int(self.rides.max))
        if not self.grids.value:  # the slippers' grids to start with: where the rails come in
            grids = ((self.data.spec.get("base") or {}).get("slippers") or {}).get("grids") or {}
            self.grids.value = ",".join(str(g) for g in grids.values())
        self.status.content = f"Case {case.index}: {case.realizations} realizations. Pick grids and press Compute."

    # ---- computing

    def run(self) -> None:
        from solver.ride.environments import Channel, EnvironmentSettings

        case = self._case()
        if case is None:
            return
        try:
            grids = [int(g) for g in self.grids.value.split(",") if g.strip()]
        except ValueError:
            self.status.content = f"⚠ Grids: comma-separated grid ids, not {self.grids.value!r}."
            return
        channels = [Channel(g, self.direction.value) for g in grids]
        rides = int(self.rides.value)
        self.status.content = f"Riding {rides} realizations of case {case.index} again at every step …"
        settings = EnvironmentSettings(WelchSettings(), q=float(self.q.value))
        try:
            self.env, self.notes = case_environment(self.session.backend, self.data.id, case, channels, settings, rides)
        except Exception as exc:  # the solver's or the backend's words (a grid not in the model …), on the panel
            self.status.content = f"⚠ {exc}"
            return
        self.settings = settings
        self.other_env = None
        other = next((c for c in self.data.cases if c.label == self.other.value and c is not case), None)
        if other is not None:
            try:
                self.other_env, _ = case_environment(self.session.backend, self.data.id, other, channels, settings,
                                                     min(rides, other.realizations))  # fmt: skip
            except Exception as exc:
                self.status.content = f"⚠ {other.label}: {exc}"
                return
        env = self.env
        self.status.content = (
            f"Study {self.data.id}, case {case.index}: {len(env.realizations)} realizations at f_s = "
            f"{env.sample_rate:,.0f} Hz (every step), Q = {settings.q:g}, PSD Δf = "
            f"{env.spectra.settings['psd']['resolution_hz']:.3g} Hz. Accelerations in g, gravity's 1 g not included."
            + "".join(f"\n\n_{n}_" for n in env.notes)
        )
        self.choices.refill(self.channel, [c.name for c in env.channels])
        self._compare()

    def _uploaded(self, file) -> None:
        self._record = bytes(file.content)
        header = next(csv.reader(io.StringIO(self._record.decode(errors="replace"))), [])
        self.choices.refill(self.test_column, header[1:] or ["(none)"])
        self._compare()

    def _compare(self) -> None:
        """The test record against the chosen channel's P95/50 (when both exist), then redraw."""
        from solver.environment.records import read_record
        from solver.ride.environments import compare_record

        self.test = None
        if self.env is not None and self._record and self.test_column.value in self.test_column.options:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "record.csv"
                path.write_bytes(self._record)
                try:
                    record = read_record(path, self.test_column.value, "g")
                    self.test = (self.test_column.value, compare_record(self.env, self.channel.value, record,
                                                                        self.settings))  # fmt: skip
                except Exception as exc:
                    self.status.content += f"\n\n⚠ test record: {exc}"
        self._draw()

    # ---- drawing

    def _draw(self) -> None:
        env = self.env
        if env is None or self.channel.value not in [c.name for c in env.channels]:
            return
        name = self.channel.value
        several = len(env.realizations) > 1
        for quantity, chart, unit, title in (
            ("srs", self.srs_chart, "SRS maximax [g]",
             f"Shock response spectrum at {name}, absolute acceleration, Q = {self.settings.q:g}"),
            ("psd", self.psd_chart, "PSD [g²/Hz]", f"Acceleration PSD at {name} (Welch, one-sided)"),
        ):  # fmt: skip
            f, lines = self._levels(quantity, name, several)
            data, series = [f], [charts.x_series("f [Hz]")]
            for label, values, color, dash, width in lines:
                data.append(values)
                series.append(charts.line(label, color, width=width, dash=dash))
            with self.session.atomic():
                chart.draw(data, series, title=title, axes=charts.axes("f [Hz], log scale", f"{unit}, log scale"),
                           scales=charts.scales(x_log=True, y_log=True))  # fmt: skip
        self.table.content = band_table(env, name, self.test)

    def _levels(self, quantity: str, name: str, several: bool):
        env, s = self.env, self.env.spectra
        c = [ch.name for ch in env.channels].index(name)
        lines = []
        if several:
            lv = env.levels(quantity)[name]
            keep = lv.frequency > 0  # log axes: no 0 Hz line
            f = lv.frequency[keep]
            for attr, label, color, dash, width in LEVEL_STYLE:
                lines.append((f"{label} of {len(env.realizations)}", getattr(lv, attr)[keep], color, dash, width))
        else:
            f, values = (s.srs_frequency, s.srs_maximax[0, c]) if quantity == "srs" else (s.psd_frequency, s.psd[0, c])
            keep = f > 0
            f = f[keep]
            lines.append((f"realization {env.realizations[0]}", values[keep], "#1f77b4", None, 2.0))
        if self.other_env is not None and len(self.other_env.realizations) > 1:
            lo = self.other_env.levels(quantity)[name]
            ok = lo.frequency > 0
            case = self.other.value.split(":")[0]
            for attr, label, color, dash, width in OTHER_STYLE:
                # on this case's lines (log-log interpolation where the two grids differ)
                values = np.exp(np.interp(np.log(f), np.log(lo.frequency[ok]), np.log(getattr(lo, attr)[ok])))
                lines.append((f"{case} {label} of {len(self.other_env.realizations)}", values, color, dash, width))
        if self.test is not None:
            label, cmp = self.test
            ts = cmp.spectra
            tf, tv = (ts.srs_frequency, ts.srs_maximax) if quantity == "srs" else (ts.psd_frequency, ts.psd)
            ok = (tf > 0) & (tv > 0)
            test = np.exp(np.interp(np.log(f), np.log(tf[ok]), np.log(tv[ok])))
            lines.append((f"test: {label}", test, TEST_COLOR, None, 1.5))
        return f, lines

    def _export(self) -> None:
        if self.env is None:
            return
        name = self.channel.value
        several = len(self.env.realizations) > 1
        header, columns = [], []
        for quantity, unit in (("srs", "g"), ("psd", "g^2/Hz")):
            f, lines = self._levels(quantity, name, several)
            header += [f"{quantity} f [Hz]"] + [f"{quantity} {label} [{unit}]" for label, *_ in lines]
            columns.append(np.column_stack([f] + [v for _, v, *_ in lines]))
        rows = max(len(c) for c in columns)
        body = np.full((rows, sum(c.shape[1] for c in columns)), np.nan)
        at = 0
        for c in columns:
            body[: len(c), at : at + c.shape[1]] = c
            at += c.shape[1]
        self.session.download(f"study{self.data.id}-{self.case.value.split(':')[0]}-{name}-environment.csv",
                              csv_bytes(header, body))  # fmt: skip


def band_table(env, name: str, test) -> str:
    """1/3-octave g rms per band (P50 and P95/50, or the one realization) and the test's margin."""
    s = env.spectra
    c = [ch.name for ch in env.channels].index(name)
    several = len(env.realizations) > 1
    rms = s.rms[:, c]
    lines = [f"Overall g rms at {name}: " + (f"median {np.median(rms):.4g}, max {rms.max():.4g}" if several else
                                              f"{rms[0]:.4g}") + f"; peak |a| max {s.peak[:, c].max():.4g} g.", ""]  # fmt: skip
    head = "| band [Hz] | " + ("P50 g rms | P95/50 g rms |" if several else "g rms |")
    if test is not None:
        head += " test SRS − P95/50 [dB] |"
    lines += [head, "|---|" + "---:|" * (head.count("|") - 2)]
    levels = env.levels("band_rms")[name] if several else None
    centres = [b.centre for b in s.bands]
    for j, b in enumerate(s.bands):
        cells = [f"{b.lo:.4g}–{b.hi:.4g}"]
        if several:
            k = int(np.argmin(np.abs(levels.frequency - centres[j]))) if len(levels.frequency) else None
            cells += [f"{levels.p50[k]:.3g}", f"{levels.p95_50[k]:.3g}"] if k is not None else ["—", "—"]
        else:
            cells.append(f"{s.band_rms[0, c, j]:.3g}")
        if test is not None:
            m = test[1].srs_margins[j]
            cells.append("—" if m.points == 0 else f"{m.max_db:+.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
