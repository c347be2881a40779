"""Deformation panel: each slipper's inertial load case, deformed over the undeformed sled.

For the ride the Ride panel picked, each slipper's peak gives the acceleration vector η̈ of
Table 2's row; eq. (41) turns it into d'Alembert loads at the mass points and the static solve
of the full FE model, supported at the slippers, into displacements and element strain
energies — the thesis's Figs. 11–16 and its Table 3. The deformed shape is drawn exaggerated
(slider) and coloured by strain-energy density (element energy / element volume), with the total
strain energy stated beside it.

A 3-D ride's load case (``formulation: complete``) is eq. (41) in every direction: −M T η̈ at
the slipper's resultant peak, six components at every grid (``web.replay.SpatialLoadCase``); it
deforms the sled sideways and twists it as well, and the panel states its net force by component.

Line elements (rods, shear-panel outlines) are fringe-coloured ribbons, as in the Modes panel; the
elements of the highest and lowest density are marked; the colour bar is drawn over the 3-D view
too. Opening the tab, or picking a load case (the shown one too), shows the deformed shape.
"""

from __future__ import annotations

import numpy as np

from web import charts, colormap
from web.export import csv_bytes
from web.panels.base import Panel
from web.panels.pickers import StudyPicker
from web.replay import Replay, replay
from web.session import LoadedModel, Session
from web.structure import StructureGeometry, build_geometry, element_volumes
from web.surfaces import element_fringe, line_colors, segment_fringe, segment_points, unlit_glb

GHOST_COLOR = (175, 175, 175)
SCALE_PERCENTILE = 95
EDGE_COLOR = (40, 40, 40)
MARK_COLOR = (20, 20, 20)
RIBBON_WIDTH = 0.006  # × the model's size


class DeformationPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.replay: Replay | None = None
        self.cases: dict = {}
        self.geometry: StructureGeometry | None = None
        self.volumes: dict[int, float] = {}
        self._ghost_of: StructureGeometry | None = None  # the geometry the undeformed lines show
        self.fringe: tuple[np.ndarray, np.ndarray] | None = None  # drawn triangles (T, 3, 3), their colours (T, 3)
        self.studies = StudyPicker(self, on_pick=self._show_study, ridden_only=True,
                                   empty="No studies in the archive yet: submit one in **New study**.")  # fmt: skip
        self.ride_case = gui.add_dropdown("Case", ("(none)",), hint="the study case whose ride is loaded")
        self.realization = gui.add_number("Realization", 0, min=0, max=0, step=1)
        self.load = gui.add_button("Load this ride's peaks", icon="player-play", hint="ride it again here")
        self.status = gui.add_markdown("Pick a ride here or in the **Ride** tab: its slipper peaks are the load cases.")
        self.case = gui.add_dropdown("Load case", ("(none)",), hint="the inertial loads at this slipper's peak")
        self.exaggeration = gui.add_slider(
            "Exaggeration [%]", min=0.5, max=30.0, step=0.5, initial_value=6.0,
            hint="the largest displacement is drawn as this percentage of the model's size",
        )  # fmt: skip
        self.undeformed = gui.add_checkbox("Show undeformed", True)
        self.energy = gui.add_markdown("")
        self.legend = gui.add_html("")
        self.table = gui.add_markdown("")
        self.export = gui.add_button("Download displacements and energies (CSV)", icon="download")
        self.choices.on_change(self.case, lambda user: self._draw(user=user))
        self.choices.on_change(self.exaggeration, lambda user: self._draw(user=user))
        self.undeformed.on_update(lambda _: self._toggle_undeformed())
        self.export.on_click(lambda _: self._export())
        self.choices.on_change(self.ride_case, lambda user: self._pick_ride_case())
        self.load.on_click(lambda _: self._ride_here())
        session.subscribe("ride", self._follow_ride)
        session.subscribe("tab", self._on_tab)
        session.on_repick(self.case, lambda: self._draw(user=True))

    def start(self) -> None:
        self.studies.refresh()

    # ---- its own ride: a study case and realization, or the Ride tab's

    def _show_study(self, entry, data) -> None:
        cases = [c for c in data.cases if c.realizations]
        self.choices.refill(self.ride_case, [c.label for c in cases] or ["(none)"])
        self._pick_ride_case()

    def _ride_case(self):
        data = self.studies.data
        return None if data is None else next((c for c in data.cases if c.label == self.ride_case.value), None)

    def _pick_ride_case(self) -> None:
        case = self._ride_case()
        if case is not None:
            with self.choices.quiet(self.realization):
                self.realization.max = max(case.realizations - 1, 0)
                self.realization.value = min(int(self.realization.value), case.realizations - 1)

    def _ride_here(self) -> None:
        """Ride the picked case and realization again (the Ride tab keeps its own)."""
        case, data = self._ride_case(), self.studies.data
        if case is None or data is None:
            return
        self.status.content = f"Riding case {case.index}, realization {int(self.realization.value)} again …"
        try:
            rp = replay(self.session.backend.ride_inputs(data.id, case.index, int(self.realization.value)))
        except Exception as exc:  # the backend's or the solver's words
            self.status.content = f"⚠ {exc}"
            return
        self._on_ride(rp)

    def _follow_ride(self, rp: Replay) -> None:
        """The Ride tab rode one: show it, and put this tab's pickers on it."""
        data = self.studies.data
        if data is not None and data.id == rp.inputs.study_id:
            label = next((c.label for c in data.cases if c.index == rp.inputs.case), None)
            if label in self.ride_case.options:
                with self.choices.quiet(self.ride_case, self.realization):
                    self.ride_case.value = label
                    self._pick_ride_case()
                    self.realization.value = rp.inputs.realization
        self._on_ride(rp)

    def _on_tab(self, title: str) -> None:
        """The engineer opened the Deformation tab: show the deformed shape, once there is one."""
        if title == "Deformation" and self.session.scene.get_handle_by_name("/deformation/shape") is not None:
            self.session.show_layer("Deformed shape")

    def _on_ride(self, rp: Replay) -> None:
        model = rp.prepared.structural_model
        if model is None:
            self.status.content = "This ride used a modal model without an FE model: no static analysis to draw."
            return
        self.status.content = "Static analysis of the slippers' inertial load cases …"
        try:
            cases = rp.inertial_cases()
        except Exception as exc:  # the static solver's words
            self.status.content = f"⚠ inertial load cases: {exc}"
            return
        with self._lock:
            self.replay, self.cases = rp, cases
            loaded: LoadedModel | None = self.session.current("model")
            same = loaded is not None and loaded.model.grid_index.keys() == model.grid_index.keys()
            self.geometry = loaded.geometry if same else build_geometry(model, rp.prepared.slipper_grids)
            self.volumes = element_volumes(model)
        u = rp.units
        i = rp.inputs
        where = (
            "resultant peak, −M T η̈ at every grid in all six components (3-D ride)"
            if rp.spatial
            else "peak, at the mass points (planar ride)"
        )
        self.status.content = (
            f"Study {i.study_id}, case {i.case}, realization {i.realization}: eq. (41) loads at each slipper's "
            f"{where}; static solution supported at the slippers."
        )
        self.table.content = cases_markdown(cases, u)
        labels = [case_title(cases[n]) for n in charts.slipper_order(cases)]
        self.choices.refill(self.case, labels, keep=labels[0])
        self._draw()

    def selected(self):
        return next((c for c in self.cases.values() if case_title(c) == self.case.value), None)

    def _draw(self, *, user: bool = False) -> None:
        case, g, rp = self.selected(), self.geometry, self.replay
        if case is None or g is None or case.displacements is None:
            return
        if user:
            self.session.show_layer("Deformed shape")
        u = rp.units
        disp = case.displacements[:, :3]
        magnitude = np.linalg.norm(disp, axis=1)
        peak = largest_displacement(case.displacements)  # the table's max |u| too
        scale = (float(self.exaggeration.value) / 100.0 * g.size / peak) if peak > 0 else 0.0
        deformed = g.xyz + scale * disp
        density = energy_density(case.element_energy, self.volumes)
        # The scale tops out at the 95th percentile: a few small, stiff rods reach densities far
        # above every panel, and a scale up to them would paint the whole sled one colour.
        spread = np.array([d for d in density.values() if d > 0])
        top = float(np.percentile(spread, SCALE_PERCENTILE)) if spread.size else 0.0
        highest = float(spread.max()) if spread.size else 0.0
        scene = self.session.scene
        with self.session.atomic():
            scene.remove_by_name("/deformation/shape")
            scene.add_frame("/deformation/shape", show_axes=False)
            if self._ghost_of is not g:
                self._draw_undeformed(g)
            triangles = g.all_triangles()
            if len(triangles):
                ids = np.concatenate([p.element_ids for p in g.panels])
                rgb = colormap.colors(np.array([density.get(int(e), 0.0) for e in ids]), 0.0, top)
                self.fringe = (deformed[triangles], rgb)
                scene.add_glb("/deformation/shape/panels", unlit_glb(element_fringe(deformed, triangles, rgb)))
                if len(g.panel_edges) and not g.dense:
                    scene.add_line_segments(
                        "/deformation/shape/edges", segment_points(deformed, g.panel_edges),
                        tuple(line_colors(EDGE_COLOR)), thickness=0.75, thickness_units="screen",
                    )  # fmt: skip
            for line in g.lines:
                rgb = colormap.colors(np.array([density.get(int(e), 0.0) for e in line.element_ids]), 0.0, top)
                ribbons = segment_fringe(segment_points(deformed, line.segments), rgb, RIBBON_WIDTH * g.size)
                scene.add_glb(f"/deformation/shape/{line.family.replace(' ', '_')}", unlit_glb(ribbons))
            marks = extremes(g, deformed, density)
            for tag, (_element, value, at) in marks.items():
                scene.add_point_cloud(
                    f"/deformation/shape/{tag}_mark", at[None].astype(np.float32), MARK_COLOR,
                    point_size=0.02 * g.size, point_shape="diamond", precision="float32",
                )  # fmt: skip
                scene.add_label(
                    f"/deformation/shape/{tag}", f"{'▲' if tag == 'max' else '▼'} {tag} {value:.3g}", position=tuple(at),
                    anchor="bottom-left" if tag == "max" else "top-right",
                )  # fmt: skip
        at = int(np.argmax(magnitude))
        self.energy.content = (
            f"**Peak at {case.slipper}, t = {case.time:.4f} s.** Total strain energy "
            f"**U = {case.strain_energy:.6g} {u.length}·{u.force}** "
            + ("(eq. 41 in every direction). " if rp.spatial else "(Table 3). ")
            + f"Largest displacement {peak:.4g} {u.length} at grid {g.grid_ids[at]}, drawn ×{scale:.0f}. "
            + net_load(case, u.force)
        )
        where = "; ".join(f"{tag} {v:.3g} at element {e}" for tag, (e, v, _) in marks.items())
        bar = colormap.ColorBar(
            f"strain-energy density (element energy / volume), peak at {case.slipper}", 0.0, top,
            f"{u.length}·{u.force}/{u.length}³",
            f"red: ≥ {top:.3g} (the {SCALE_PERCENTILE}th percentile of the elements; the highest is {highest:.3g}). "
            f"{where}.",
        )  # fmt: skip
        self.legend.content = bar.html()
        self.session.set_colorbar("Deformed shape", bar)

    def _draw_undeformed(self, g: StructureGeometry) -> None:
        self.session.scene.remove_by_name("/deformation/undeformed")
        self._ghost_of = g
        segments = g.wireframe()
        if len(segments):
            self.session.scene.add_line_segments(
                "/deformation/undeformed", segment_points(g.xyz, segments), GHOST_COLOR,
                thickness=1.0, thickness_units="screen", visible=self.undeformed.value,
            )  # fmt: skip

    def _toggle_undeformed(self) -> None:
        handle = self.session.scene.get_handle_by_name("/deformation/undeformed")
        if handle is not None:
            handle.visible = self.undeformed.value

    def _export(self) -> None:
        case, g, rp = self.selected(), self.geometry, self.replay
        if case is None or g is None:
            return
        u = rp.units
        L = u.length
        rows = [(int(gid), *map(float, d[:3])) for gid, d in zip(g.grid_ids, case.displacements, strict=True)]
        density = energy_density(case.element_energy, self.volumes)
        rows_e = [
            (family, int(e), float(en), self.volumes.get(int(e), 0.0), density.get(int(e), 0.0))
            for family, (ids, energies) in case.element_energy.items()
            for e, en in zip(ids, energies, strict=True)
        ]
        i = rp.inputs
        stem = f"study{i.study_id}-case{i.case}-r{i.realization}-peak{case.slipper}"
        self.session.download(
            f"{stem}-displacements.csv", csv_bytes(["grid", f"ux [{L}]", f"uy [{L}]", f"uz [{L}]"], rows)
        )
        self.session.download(
            f"{stem}-element-energy.csv",
            csv_bytes(["family", "element", f"energy [{L}*{u.force}]", f"volume [{L}^3]", "energy density"], rows_e),
        )


def extremes(
    g: StructureGeometry, xyz: np.ndarray, density: dict[int, float]
) -> dict[str, tuple[int, float, np.ndarray]]:
    """ "max"/"min" → (element, density, where it is drawn: its centre on ``xyz``) over the elements the
    drawing has (panels and line elements) that have a volume."""
    centres: dict[int, list] = {}
    for p in g.panels:
        for tri, e in zip(p.triangles, p.element_ids, strict=True):
            centres.setdefault(int(e), []).append(xyz[tri].mean(axis=0))
    for line in g.lines:
        for seg, e in zip(line.segments, line.element_ids, strict=True):
            centres.setdefault(int(e), []).append(xyz[seg].mean(axis=0))
    known = [(density[e], e) for e in centres if e in density]
    if not known:
        return {}
    (vmax, emax), (vmin, emin) = max(known), min(known)
    return {
        "max": (emax, vmax, np.mean(centres[emax], axis=0)),
        "min": (emin, vmin, np.mean(centres[emin], axis=0)),
    }


def energy_density(element_energy: dict, volumes: dict[int, float]) -> dict[int, float]:
    """Element id → strain energy per unit volume (0 for elements without a volume, e.g. springs)."""
    out = {}
    for ids, energies in element_energy.values():
        for e, en in zip(ids, energies, strict=True):
            v = volumes.get(int(e), 0.0)
            out[int(e)] = float(en) / v if v > 0 else 0.0
    return out


def net_load(case, force: str) -> str:
    """The load case's resultant force in words: vertical for the planar ride, by component in 3-D."""
    loads = np.asarray(case.loads)
    if loads.ndim == 1:
        return f"Net inertial load {loads.sum():,.0f} {force} (reacted at the slippers)."
    fx, fy, fz = (f"{v:,.0f}" if abs(v) >= 0.5 else "0" for v in loads[:, :3].sum(axis=0))  # no "-0"
    return (
        f"Net inertial load F_x = {fx}, F_y = {fy}, F_z = {fz} {force} "
        "(six components at every grid; reacted at the slippers)."
    )


def largest_displacement(displacements) -> float:
    """max |u| over the grids, |u| the length of the grid's translation (ux, uy, uz): the one figure
    the note ("Largest displacement") and the table ("max |u|") both give."""
    if displacements is None:
        return float("nan")
    return float(np.linalg.norm(np.asarray(displacements)[:, :3], axis=1).max())


def case_title(case) -> str:
    return f"peak at {case.slipper} (t = {case.time:.4f} s)"


def cases_markdown(cases: dict, units) -> str:
    lines = [
        f"| load case | t [s] | U [{units.length}·{units.force}] | max \\|u\\| [{units.length}] |",
        "|---|---:|---:|---:|",
    ]
    for name in charts.slipper_order(cases):
        c = cases[name]
        top = largest_displacement(c.displacements)
        lines.append(f"| peak at {name} | {c.time:.4f} | {c.strain_energy:.6g} | {top:.4g} |")
    return "\n".join(lines)
