"""Model panel: the sled in 3-D, its slippers and rails, and its mass properties.

Picks the model (a bundled example, an archived or uploaded deck) and its slipper grids, draws
it (panels shaded by property, bars/rods/shear panels as lines, CONM2 masses as points, the
slippers on their two rails), and states what an engineer checks first: units, element counts,
mass, centre of gravity and the inertias about it (from the assembled mass matrix, as NASTRAN's
weight generator reports them). Publishes the loaded sled as "model"; opening the tab shows it in
the 3-D view.
"""

from __future__ import annotations

import html

import numpy as np

from web.backend.base import BackendError, ModelEntry
from web.export import csv_bytes
from web.panels.base import Panel
from web.panels.pickers import model_picker
from web.session import LoadedModel, Session
from web.slipper_grids import format_slippers, parse_slippers
from web.structure import build_geometry
from web.surfaces import segment_points

# Muted, distinguishable property colours (the surfaces are shaded on top of them).
PROPERTY_COLORS = [
    (150, 170, 200),
    (200, 175, 140),
    (150, 195, 160),
    (205, 150, 150),
    (175, 160, 205),
    (190, 195, 140),
    (140, 190, 200),
    (210, 170, 190),
]
LINE_COLORS = {"bar": (30, 60, 150), "rod": (120, 70, 20), "shear panel": (120, 40, 140)}
MASS_COLOR = (235, 120, 20)
SLIPPER_COLOR = (200, 30, 30)
RAIL_COLOR = (90, 90, 90)
MAX_GRID_LABELS = 600  # beyond this, grid-id labels would hide the model (and flood the browser)


class ModelPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.models = model_picker(
            self, hint="bundled examples and archived decks", on_refill=self._refilled,
            on_empty=lambda: self.say("No models yet: upload a deck in **New study**."),
        )  # fmt: skip
        self.slippers = gui.add_text(
            "Slipper grids", "", hint="name=grid pairs, e.g. F1=61 F2=63 A1=11 A2=13 (blank: none)"
        )
        self.apply = gui.add_button("Apply slipper grids", icon="refresh")
        with gui.add_folder("Show"):
            self.show_edges = gui.add_checkbox("Element outlines", True)
            self.show_masses = gui.add_checkbox("Concentrated masses", True)
            self.show_slipper_labels = gui.add_checkbox("Slipper and rail labels", True)
            self.show_grid_labels = gui.add_checkbox("Grid ids", False)
        self.status = gui.add_markdown("")
        self.summary = gui.add_markdown("")
        self.legend = gui.add_html("")
        self.export = gui.add_button("Download grids and masses (CSV)", icon="download")
        self.loaded: LoadedModel | None = None
        self.choices.on_change(self.models.dropdown, lambda user: self._load_selected(use_known_slippers=True))
        self.apply.on_click(lambda _: self._load_selected(use_known_slippers=False))
        self.choices.on_change(
            self.show_edges, lambda user: self._draw_edges(self.loaded.geometry if self.loaded else None)
        )
        self.show_masses.on_update(lambda _: self._toggle("/model/masses", self.show_masses.value))
        self.show_slipper_labels.on_update(lambda _: self._toggle("/supports/labels", self.show_slipper_labels.value))
        self.show_grid_labels.on_update(lambda _: self._draw_grid_labels())
        self.export.on_click(lambda _: self._export())
        # Opening the tab, or picking the model shown again, shows the model (not a mode or a shape).
        session.subscribe("tab", lambda title: title == "Model" and session.show_layer("Model"))
        session.on_repick(self.models.dropdown, lambda: session.show_layer("Model"))

    def start(self) -> None:
        self.models.refresh()

    # ---- choosing

    def _refilled(self, changed: bool) -> None:
        """The model list was read again: load the pick if it moved, or if nothing is loaded yet."""
        if changed or self.loaded is None:
            self._load_selected(use_known_slippers=True)

    def _load_selected(self, *, use_known_slippers: bool) -> None:
        entry = self.models.selected()
        if entry is None:
            return
        if use_known_slippers:
            self.slippers.value = format_slippers(entry.slipper_grids)
        try:
            grids = parse_slippers(self.slippers.value)
        except ValueError as exc:
            self.status.content = f"⚠ {exc}"
            return
        with self._lock:
            self.status.content = f"Reading {html.escape(entry.title)} …"
            try:
                model = self.session.backend.load_model(entry.key)
                missing = [f"{n} = {g}" for n, g in (grids or {}).items() if g not in model.grid_index]
                if missing:
                    raise BackendError(f"slipper grids not in the model: {', '.join(missing)}")
                geometry = build_geometry(model, grids)
                self._draw(geometry)
            except (BackendError, ValueError) as exc:
                self.status.content = f"⚠ {exc}"
                return
            self.loaded = LoadedModel(entry, model, geometry, grids)
            self.summary.content = summary_markdown(self.loaded)
            self.legend.content = legend_html(geometry)
            self.status.content = ""
        self.session.look_at(geometry)
        self.session.publish("model", self.loaded)

    # ---- drawing

    def _draw(self, g) -> None:
        scene = self.session.scene
        with self.session.atomic():
            scene.remove_by_name("/model/structure")
            scene.remove_by_name("/model/edges")
            scene.remove_by_name("/model/masses")
            scene.remove_by_name("/supports")
            scene.add_frame("/model/structure", show_axes=False)
            for i, panel in enumerate(g.panels):
                scene.add_mesh_simple(
                    f"/model/structure/property_{panel.property_id}",
                    g.xyz.astype(np.float32),
                    panel.triangles.astype(np.uint32),
                    color=PROPERTY_COLORS[i % len(PROPERTY_COLORS)],
                    flat_shading=True,
                    side="double",
                )
            for line in g.lines:
                scene.add_line_segments(
                    f"/model/structure/{line.family.replace(' ', '_')}",
                    segment_points(g.xyz, line.segments),
                    LINE_COLORS.get(line.family, (40, 40, 40)),
                    thickness=2.5,
                    thickness_units="screen",
                )
            with self.choices.quiet(self.show_edges):
                self.show_edges.value = not g.dense  # a dense mesh draws its outlines on request only
            self._draw_edges(g)
            if len(g.mass_positions):
                scene.add_point_cloud(
                    "/model/masses",
                    g.mass_positions.astype(np.float32),
                    MASS_COLOR,
                    point_size=0.025 * g.size,
                    point_shape="circle",
                    precision="float32",
                    visible=self.show_masses.value,
                )
            self._draw_supports(g)
        self._draw_grid_labels()

    def _draw_edges(self, g) -> None:
        """Element outlines on the panels (drawn when asked for: on a dense mesh they are costly)."""
        scene = self.session.scene
        scene.remove_by_name("/model/edges")
        if g is None or not self.show_edges.value or not len(g.panel_edges):
            return
        scene.add_line_segments(
            "/model/edges", segment_points(g.xyz, g.panel_edges), (60, 60, 60), thickness=1.0, thickness_units="screen"
        )
        if g.dense:
            self.status.content = f"{len(g.panel_edges)} element outlines drawn: turning the view may be slow."

    def _draw_supports(self, g) -> None:
        """Slippers and rails: outside the layers, so the deformed and mode views keep them."""
        scene = self.session.scene
        scene.add_frame("/supports", show_axes=False)
        box = 0.025 * g.size
        for s in g.slippers:
            scene.add_box(
                f"/supports/slipper_{s.name}",
                color=SLIPPER_COLOR,
                dimensions=(2 * box, box, 0.5 * box),
                position=tuple(s.position - np.array([0.0, 0.0, 0.4 * box])),
            )
        for i, (_, ends) in enumerate(g.rails()):
            scene.add_line_segments(
                f"/supports/rail_{i}",
                ends[None].astype(np.float32),
                RAIL_COLOR,
                thickness=5.0,
                thickness_units="screen",
            )
        scene.add_frame("/supports/labels", show_axes=False, visible=self.show_slipper_labels.value)
        for s in g.slippers:
            scene.add_label(
                f"/supports/labels/{s.name}",
                f"{s.name} (grid {s.grid})",
                position=tuple(s.position - np.array([0.0, 0.0, 1.5 * box])),
                anchor="top-center",
            )
        for i, (label, ends) in enumerate(g.rails()):
            scene.add_label(f"/supports/labels/rail_{i}", label, position=tuple(ends[0]), anchor="bottom-left")
        if not g.slippers:
            scene.add_label("/supports/labels/none", "no slipper grids given", position=tuple(g.center))

    def _draw_grid_labels(self) -> None:
        scene = self.session.scene
        scene.remove_by_name("/model/grid_labels")
        if not self.show_grid_labels.value or self.loaded is None:
            return
        g = self.loaded.geometry
        if len(g.grid_ids) > MAX_GRID_LABELS:
            self.status.content = f"{len(g.grid_ids)} grids: too many to label (at most {MAX_GRID_LABELS})."
            return
        with self.session.atomic():
            scene.add_frame("/model/grid_labels", show_axes=False)
            for gid, p in zip(g.grid_ids, g.xyz, strict=True):
                scene.add_label(f"/model/grid_labels/g{gid}", str(gid), position=tuple(p), font_screen_scale=0.7)

    def _toggle(self, name: str, visible: bool) -> None:
        handle = self.session.scene.get_handle_by_name(name)
        if handle is not None:
            handle.visible = visible

    def _export(self) -> None:
        if self.loaded is None:
            return
        from solver.fe.assembly import assemble

        model = self.loaded.model
        m = assemble(model, lumped_mass=True).mass_diagonal_basic.reshape(-1, 6)[:, 2]
        u = model.units
        rows = [(g.id, *g.xyz, mz) for g, mz in zip(model.grids, m, strict=True)]
        self.session.download(
            f"{_stem(self.loaded.entry)}-grids.csv",
            csv_bytes(["grid", f"x [{_length(u)}]", f"y [{_length(u)}]", f"z [{_length(u)}]", "lumped mass"], rows),
        )


def summary_markdown(loaded: LoadedModel) -> str:
    from solver.units import unit_system
    from web.mass_properties import mass_properties
    from web.modal_view import assembled

    model = loaded.model
    u = unit_system(model.units)
    mp = mass_properties(assembled(model))
    counts = [
        (len(model.grids), "grids"),
        (len(model.shells), "shell/membrane panels"),
        (len(model.shear_panels), "shear panels"),
        (len(model.bars), "bars"),
        (len(model.rods), "rods"),
        (len(model.masses), "CONM2 masses"),
    ]
    declared = "" if model.units_declared else " (assumed: the deck does not declare them)"
    lines = [
        f"**{html.escape(model.title or loaded.entry.title)}**",
        "",
        f"Units **{u.name}**{declared}: length {u.length}, force {u.force}, mass {u.mass}, time {u.time}.",
        "",
        ", ".join(f"{n} {what}" for n, what in counts if n),
        "",
        "| mass | weight | cg x | cg y | cg z |",
        "|---|---|---|---|---|",
        f"| {mp.mass:.5g} {u.mass} | {mp.mass * u.gravity:.5g} {u.force} | {mp.cg[0]:.4g} | {mp.cg[1]:.4g} | {mp.cg[2]:.4g} {u.length} |",
        "",
        f"| about the cg [{u.mass}·{u.length}²] | I_xx (roll) | I_yy (pitch) | I_zz (yaw) |",
        "|---|---|---|---|",
        f"| | {mp.inertia[0, 0]:.5g} | {mp.inertia[1, 1]:.5g} | {mp.inertia[2, 2]:.5g} |",
    ]
    if loaded.slipper_grids:
        g = loaded.geometry
        lines += [
            "",
            "Slippers: " + ", ".join(f"{s.name} grid {s.grid} at x = {s.position[0]:.4g}" for s in g.slippers),
        ]
    return "\n".join(lines)


def legend_html(g) -> str:
    items = []
    for i, p in enumerate(g.panels):
        r, gr, b = PROPERTY_COLORS[i % len(PROPERTY_COLORS)]
        items.append((f"rgb({r},{gr},{b})", f"{html.escape(p.label)} ({len(np.unique(p.element_ids))} panels)", "■"))
    for line in g.lines:
        r, gr, b = LINE_COLORS.get(line.family, (40, 40, 40))
        n = len(np.unique(line.element_ids))
        items.append((f"rgb({r},{gr},{b})", f"{line.family}s ({n})", "━"))
    if len(g.mass_positions):
        items.append(("rgb(235,120,20)", f"CONM2 masses ({len(g.mass_positions)})", "●"))
    if g.slippers:
        items.append(("rgb(200,30,30)", "slippers, on the rails (grey)", "▬"))
    rows = "".join(f'<div><span style="color:{c};font-size:1.1em">{sym}</span> {text}</div>' for c, text, sym in items)
    return f'<div style="font-size:0.8em;line-height:1.4">{rows}</div>'


def _length(units: str) -> str:
    from solver.units import unit_system

    return unit_system(units).length


def _stem(entry: ModelEntry) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in entry.title.split(" ")[0]).rsplit(".", 1)[0]
