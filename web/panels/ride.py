"""Ride panel: one realization of one study case, ridden again with its time histories.

Shows what SLEDYNE printed and what an engineer looks for in it: the slipper forces with each
slipper's peak marked (Table 2's peak times), the contact state and rail height under a slipper
against its own travel, the rigid-body accelerations z̈ (in g) and θ̈, the modal accelerations q̈_j,
and the acceleration of any mass point in g (eq. 4) — by default the one that saw the largest.
Publishes the ride as "ride" (the deformation panel draws its inertial load cases).

A 3-D ride (``formulation: complete``) shows its own charts (``web.panels.ride_spatial``: vertical
and lateral forces, both contacts of a slipper, the cg's sway, heave, roll, pitch and yaw) and
plays in the 3-D view (``web.ride_animation``), with the view's instant as a cursor on every chart.
"""

from __future__ import annotations

import numpy as np

from solver.ride.decimate import envelope
from web import charts
from web.backend.base import StudyData, StudyEntry
from web.export import csv_bytes
from web.history_charts import history_words, thinned, with_comparison
from web.panels import ride_spatial
from web.panels.pickers import StudyPicker, StudyView
from web.replay import Replay, replay
from web.ride_animation import RideAnimation
from web.session import Session
from web.structure import build_geometry

CHART_HEIGHT = 210
NO_CASE = "(no other case)"
RIDE_TIME = "ride-time"  # the ride's time charts share their hover cursor (uPlot cursor sync by t)
CONTACT_WINDOW_S = 0.02  # the contact chart opens on ±20 ms around the slipper's peak: the impacts read there
STATE_WORDS = "−1 on top of the railhead · 0 free in the gap · +1 lip under the railhead"


class RidePanel(StudyView):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.replay: Replay | None = None
        self.studies = StudyPicker(
            self, on_pick=self._show_study, ridden_only=True,
            empty="No studies in the archive yet: submit one in **New study**.",
        )  # fmt: skip
        self.case = gui.add_dropdown("Case", ("(none)",))
        self.realization = gui.add_number("Realization", 0, min=0, max=0, step=1)
        self.compare = gui.add_dropdown(
            "Compare with", (NO_CASE,), hint="another case's same realization, dashed in the force charts"
        )
        self.refresh_button = gui.add_button("Refresh study list", icon="refresh")
        self.status = gui.add_markdown("")
        self.peaks = gui.add_markdown("")
        self.animation = RideAnimation(session, gui, on_time=self._on_time)  # a 3-D ride's only
        self.forces = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)
        self.lateral = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)  # 3-D ride only
        self.slipper = gui.add_dropdown("Slipper", charts.SLIPPER_ORDER, hint="the slipper the next chart follows")
        self.contact = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)
        self.contact_lateral = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)  # 3-D ride only
        self.rigid = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)
        self.rotations = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)  # 3-D ride only
        self.modal = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)
        self.node = gui.add_dropdown("Mass point", ("(none)",), hint="grid and station of the mass point charted below")
        self.node_chart = charts.Chart(gui, height=CHART_HEIGHT, sync=RIDE_TIME)
        self.export = gui.add_button("Download histories (CSV)", icon="download")
        self.choices.on_change(self.case, lambda user: self._pick_case())
        self.choices.on_change(self.realization, lambda user: self._ride())
        self.choices.on_change(self.compare, lambda user: self._ride())
        session.subscribe("url", self._restore)
        self.refresh_button.on_click(lambda _: self.studies.refresh())
        self.choices.on_change(self.slipper, lambda user: self._draw_contact())
        self.choices.on_change(self.node, lambda user: self._draw_node())
        self.export.on_click(lambda _: self._export())

    # ---- choosing a study, case and realization

    def _show_study(self, entry: StudyEntry, data: StudyData) -> None:
        cases = [c for c in data.cases if c.realizations]
        if not cases:
            self.status.content = f"Study {entry.id} has no finished realizations yet ({entry.status})."
            return
        self.choices.refill(self.case, [c.label for c in cases])
        self.choices.refill(self.compare, [NO_CASE] + [c.label for c in cases], keep=NO_CASE)
        self._pick_case()

    def _case(self):
        if self.data is None:
            return None
        return next((c for c in self.data.cases if c.label == self.case.value), None)

    def _restore(self, state: dict) -> None:
        """Open the study, case and realization a reloaded page's URL names (what is not there is ignored)."""
        try:
            study, case, r = int(state["study"]), int(state.get("case", 0)), int(state.get("realization", 0))
        except (KeyError, ValueError):
            return
        entry = next((e for e in self.studies.entries if e.id == study), None)
        if entry is None:
            return
        with self.choices.quiet(self.studies.dropdown):
            self.studies.dropdown.value = entry.label
        self.studies.pick()
        label = (
            next((c.label for c in self.data.cases if c.index == case and c.realizations), None) if self.data else None
        )
        if label is None:
            return
        with self.choices.quiet(self.case, self.realization):
            self.case.value = label
            self.realization.max = max(self._case().realizations - 1, 0)
            self.realization.value = min(max(r, 0), int(self.realization.max))
        self._ride()

    def _pick_case(self) -> None:
        case = self._case()
        if case is None:
            return
        with self.choices.quiet(self.realization):
            self.realization.max = max(case.realizations - 1, 0)
            if self.realization.value > case.realizations - 1:
                self.realization.value = 0
        self._ride()

    def _ride(self) -> None:
        case = self._case()
        if case is None or self.data is None:
            return
        r = int(self.realization.value)
        self.status.content = f"Riding case {case.index}, realization {r} again …"
        try:
            inputs = self.session.backend.ride_inputs(self.data.id, case.index, r)
            ridden = replay(inputs)
        except Exception as exc:  # the backend's or the solver's words, on the panel
            self.status.content = f"⚠ {exc}"
            return
        self.replay = ridden
        self.session.set_url(study=self.data.id, case=case.index, realization=r)
        if ridden.spatial:
            self._ride_spatial(case, r)
            return
        for chart in (self.lateral, self.contact_lateral, self.rotations):
            chart.visible = False
        self.animation.hide()
        res = ridden.result
        archived = case.arrays["peak_force"][r]
        check = max(abs(res.peaks[s].force - archived[i]) for i, s in enumerate(self.data.slippers))
        self.status.content = (
            f"Study {self.data.id}, {self.case.value}, realization {r}: {history_words(len(ridden.history))}, "
            f"h = {res.integration.step:.3g} s ({res.integration.method}). "
            + ("Peaks match the archive." if check == 0 else f"⚠ peaks differ from the archive by {check:.3g}.")
        )
        self.peaks.content = peaks_markdown(ridden)
        self._draw_forces()
        self._draw_contact()
        self._draw_rigid()
        self._draw_modal()
        self._fill_nodes()
        self.session.publish("ride", ridden)

    # ---- a 3-D ride

    def _ride_spatial(self, case, r: int) -> None:
        rp = self.replay
        check = ride_spatial.archive_difference(rp, case.arrays, self.data.slippers, r)
        self.status.content = (
            f"Study {self.data.id}, {self.case.value}, realization {r}: {ride_spatial.status_words(rp)}. "
            + ("Peaks match the archive." if check == 0 else f"⚠ peaks differ from the archive by {check:.3g}.")
        )
        self.peaks.content = ride_spatial.peaks_markdown(rp)
        instants = ride_spatial.instants(rp)
        start = next(iter(instants.values()))  # the largest peak
        loaded = self.session.current("model")
        model = rp.prepared.structural_model
        same = loaded is not None and loaded.model.grid_index.keys() == model.grid_index.keys()
        geometry = loaded.geometry if same else build_geometry(model, rp.prepared.slipper_grids)
        self.animation.load(rp, geometry, instants, start)
        cursor = self.animation.time_now
        ride_spatial.draw_forces(self, rp, cursor)
        ride_spatial.draw_contact(self, rp, cursor)
        ride_spatial.draw_rigid(self, rp, cursor)
        ride_spatial.draw_modal(self, rp, cursor)
        labels = ride_spatial.grid_labels(rp)
        self.choices.refill(self.node, labels, keep=labels[ride_spatial.largest_grid(rp)])
        self._draw_node()
        self.session.publish("ride", rp)

    def _on_time(self, t: float, settled: bool) -> None:
        """The 3-D view moved to ride time ``t``: the time cursor of every chart follows."""
        if self.replay is None or not self.replay.spatial:
            return
        with self.session.atomic():
            for chart in self.time_charts:
                if chart.visible:
                    chart.move_cursor(t)

    @property
    def time_charts(self) -> list:
        return [self.forces, self.lateral, self.contact, self.contact_lateral, self.rigid, self.rotations,
                self.modal, self.node_chart]  # fmt: skip

    # ---- charts

    def compared(self) -> tuple[str, Replay] | None:
        """(its case label, the replay) of the case picked in "Compare with", same realization; or None."""
        other = next((c for c in self.data.cases if c.label == self.compare.value), None) if self.data else None
        if other is None or self.replay is None or other.index == self.replay.inputs.case:
            return None
        r = min(self.replay.inputs.realization, other.realizations - 1)
        rp = replay(self.session.backend.ride_inputs(self.data.id, other.index, r))
        return (f"case {other.index}, r{r}", rp) if rp.spatial == self.replay.spatial else None

    def _draw_forces(self) -> None:
        rp = self.replay
        h, sysm = rp.history, rp.system
        names = [s.name for s in sysm.slippers]
        order = charts.slipper_order(names)
        force = sysm.units.force
        data, series = [h.t], [charts.x_series("t [s]")]
        for name in order:
            peak = rp.result.peaks[name]
            data.append(h.total[:, names.index(name)])
            label = f"{name} (peak {peak.force:,.0f} at {peak.time:.3f} s)"
            series.append(charts.marked(charts.line(label, charts.color(name)), [charts.nearest_index(h.t, peak.time)]))
        other = self.compared()
        if other is not None:
            label, o = other
            columns = [o.history.total[:, [s.name for s in o.system.slippers].index(n)] for n in order]
            with_comparison(data, series, h.t, o.history.t, columns, order, label)
        self._set(self.forces, data, series, f"Slipper forces F = spring − damper [{force}], peaks marked",
                  charts.axes("t [s]", f"F [{force}]"), charts.scales())  # fmt: skip

    def _draw_contact(self) -> None:
        rp = self.replay
        if rp is None:
            return
        if rp.spatial:
            ride_spatial.draw_contact(self, rp, self.animation.time_now)
            return
        h, sysm = rp.history, rp.system
        names = [s.name for s in sysm.slippers]
        name = self.slipper.value if self.slipper.value in names else names[0]
        s = names.index(name)
        slip = sysm.slippers[s]
        length = sysm.units.length
        travel = h.eta[:, 0] + slip.lever * h.eta[:, 1]  # eq. (4) at the slipper station
        half_gap = 0.5 * slip.gap
        data = [
            h.t,
            h.rail[:, s],
            h.rail[:, s] + half_gap,
            h.rail[:, s] - half_gap,
            travel,
            h.state[:, s].astype(float),
        ]
        series = [
            charts.x_series("t [s]"),
            charts.line(f"rail height Y under {name}", "#555555"),
            charts.line("Y + ε/2", "#aaaaaa", width=1.0, dash=(4, 3)),
            charts.line("Y − ε/2", "#aaaaaa", width=1.0, dash=(4, 3)),
            charts.line(f"slipper travel u = z + ℓθ ({name})", charts.color(name)),
            charts.line("contact state (right axis)", "#333333", scale="state", width=1.0, dash=(3, 2)),
        ]
        t_peak = rp.result.peaks[name].time
        window = (max(t_peak - CONTACT_WINDOW_S, float(h.t[0])), min(t_peak + CONTACT_WINDOW_S, float(h.t[-1])))
        self._set(self.contact, data, series,
                  f"{name} around its peak (double-click: whole ride): rail, gap and slipper travel [{length}]; "
                  f"contact: {STATE_WORDS}",
                  charts.axes("t [s]", f"[{length}]", "state", "state"), charts.scales("state"), x_range=window)  # fmt: skip

    def _draw_rigid(self) -> None:
        rp = self.replay
        h, g = rp.history, rp.gravity
        peaks = [charts.nearest_index(h.t, p.time) for p in rp.result.peaks.values()]
        data = [h.t, h.eta_ddot[:, 0] / g, h.eta_ddot[:, 1]]
        series = [
            charts.x_series("t [s]"),
            charts.marked(charts.line("z̈ [g]", "#1f77b4"), peaks, size=7),
            charts.marked(charts.line("θ̈ [rad/s²] (right axis)", "#9467bd", scale="theta"), peaks, size=7),
        ]
        self._set(self.rigid, data, series, "Bounce z̈ [g] and pitch θ̈ [rad/s²]; the four slipper peak times marked",
                  charts.axes("t [s]", "z̈ [g]", "θ̈ [rad/s²]", "theta"), charts.scales("theta"))  # fmt: skip

    def _draw_modal(self) -> None:
        rp = self.replay
        h, sysm = rp.history, rp.system
        acc = sysm.units.acceleration
        data, series = [h.t], [charts.x_series("t [s]")]
        silent = []
        scale = float(np.abs(h.eta_ddot[:, 2:]).max()) if sysm.n_modes else 0.0
        for j, number in enumerate(sysm.mode_numbers):
            q = h.eta_ddot[:, 2 + j]
            if np.abs(q).max() <= 1e-9 * scale:
                silent.append(str(number))  # a mode the ride cannot excite (no vertical coupling)
                continue
            data.append(q)
            series.append(charts.line(f"q̈{number}", charts.OTHER_COLORS[j % len(charts.OTHER_COLORS)]))
        note = f" (modes {', '.join(silent)}: q̈ = 0, no coupling to bounce or pitch)" if silent else ""
        if len(data) == 1:
            data.append(np.zeros_like(h.t))
            series.append(charts.line("no mode excited", "#999999"))
        self._set(self.modal, data, series, f"Modal accelerations q̈_j [{acc}]{note}",
                  charts.axes("t [s]", f"q̈ [{acc}]"), charts.scales())  # fmt: skip

    def _fill_nodes(self) -> None:
        rp = self.replay
        modal, sysm = rp.prepared.modal, rp.system
        grids = modal.grids or list(range(1, len(sysm.stations) + 1))
        length = sysm.units.length
        labels = [f"grid {g} at x = {x:.4g} {length}" for g, x in zip(grids, sysm.stations, strict=True)]
        self.choices.refill(self.node, labels, keep=labels[int(rp.result.node_max["node"])])
        self._draw_node()

    def _draw_node(self) -> None:
        rp = self.replay
        if rp is None or self.node.value not in self.node.options:
            return
        i = list(self.node.options).index(self.node.value)
        if rp.spatial:
            ride_spatial.draw_node(self, rp, i, self.animation.time_now)
            return
        h = rp.history
        a = rp.node_accelerations[:, i] / rp.gravity
        nm = rp.result.node_max
        if i == int(nm["node"]):  # the ride's own figure: the observer tracks the largest |a| at every step
            k = charts.nearest_index(h.t, nm["time"])
            label = f"a [g] (largest |a| of the ride {nm['in_g']:.4g} g at {nm['time']:.4f} s)"
        else:
            k = int(np.argmax(np.abs(a)))
            label = f"a [g] (largest |a| {abs(a[k]):.4g} g at {h.t[k]:.4f} s)"
        data = [h.t, a]
        series = [charts.x_series("t [s]"), charts.marked(charts.line(label, "#d62728"), [k])]
        self._set(self.node_chart, data, series, "Mass-point vertical acceleration [g] (eq. 4)",
                  charts.axes("t [s]", "a [g]"), charts.scales())  # fmt: skip

    def _set(self, chart, data, series, title, axes, scales, x_range=None, cursor=None) -> None:
        data, series = thinned(data, series, x_range=x_range)
        with self.session.atomic():
            chart.draw(data, series, title=title, axes=axes, scales=scales, x_range=x_range, cursor=cursor)

    def _export(self) -> None:
        rp = self.replay
        if rp is None:
            return
        from solver.ride.history_csv import columns, table

        if rp.spatial:
            header, body = ride_spatial.export_table(rp)
        else:
            header = columns(rp.system) + [f"a_grid{g} [g]" for g in (rp.prepared.modal.grids or [])]
            body = np.column_stack([table(rp.system, rp.history), rp.node_accelerations / rp.gravity])
        body = envelope(body, rp.prepared.spec.history.every)  # the spec's decimation, as `sledyne ride --history`
        inputs = rp.inputs
        self.session.download(
            f"study{inputs.study_id}-case{inputs.case}-r{inputs.realization}-history.csv", csv_bytes(header, body)
        )


def peaks_markdown(rp: Replay) -> str:
    """Table 2's rows for the ride: per slipper its peak force, time, contact then, and z̈, θ̈ then."""
    from solver.ride.results import STATE_NAMES

    u = rp.system.units
    g = rp.gravity
    res = rp.result
    lines = [
        f"| slipper | peak F [{u.force}] | at t [s] | contact | z̈ [g] | θ̈ [rad/s²] | impacts |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
    for name in charts.slipper_order(res.peaks):
        p = res.peaks[name]
        lines.append(
            f"| {name} | {p.force:,.0f} | {p.time:.4f} | {STATE_NAMES.get(p.state, p.state)} | "
            f"{p.accelerations[0] / g:.4g} | {p.accelerations[1]:.4g} | {res.impacts[name]} |"
        )
    nm = res.node_max
    grids = rp.prepared.modal.grids
    where = f"grid {grids[nm['node']]}" if grids else f"mass point {nm['node']}"
    lines += [
        "",
        f"Largest mass-point acceleration: **{nm['in_g']:.4g} g** at {where} (x = {nm['station']:.4g} {u.length}), t = {nm['time']:.4f} s.",
    ]
    return "\n".join(lines)
