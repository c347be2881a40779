"""Modes panel: the sled's modes on its slippers, and the selected one animated.

Lists every mode with its frequency, its kind (vertical bending, torsion, lateral (in-plane)…) and
its vertical participation — the fraction of its kinetic energy in z, which says whether the ride
can excite it (the thesis's in-plane modes 4 and 5 have none). The selected mode plays as a
fringe plot of its displacement magnitude over the undeformed model (grey), with amplitude,
play/pause and speed controls; frames are precomputed and toggled (``web.animation``). Line
elements are drawn as fringe-coloured ribbons (``web.surfaces.segment_fringe``: a line cannot show
the colour bar's colours exactly), panel outlines dark; each frame marks where |u| is largest and
smallest. Opening the tab, or picking a mode (the shown one too), shows the mode in the 3-D view.
"""

from __future__ import annotations

import numpy as np

from web import colormap
from web.animation import Player
from web.export import csv_bytes
from web.modal_view import DEFAULT_MODES, ModeSet, mode_set
from web.panels.base import Panel
from web.session import LoadedModel, Session
from web.surfaces import line_colors, nodal_fringe, segment_fringe, segment_points, unlit_glb

GHOST_COLOR = (185, 185, 185)
EDGE_COLOR = (50, 50, 50)
MARK_COLOR = (20, 20, 20)
RIBBON_WIDTH = 0.006  # × the model's size: line elements as ribbons this wide


class ModesPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.status = gui.add_markdown("Load a model in the **Model** tab.")
        self.count = gui.add_number("Modes to compute", DEFAULT_MODES, min=1, max=60, step=1)
        self.choice = gui.add_dropdown("Mode", ("(none)",), hint="pick a mode to animate it")
        self.table = gui.add_markdown("")
        with gui.add_folder("Animation"):
            self.play = gui.add_button("Play", icon="player-play", hint="shows the mode in the 3-D view, playing")
            self.amplitude = gui.add_slider(
                "Amplitude [%]", min=1.0, max=30.0, step=0.5, initial_value=8.0,
                hint="the largest modal displacement is drawn as this percentage of the model's size",
            )  # fmt: skip
            self.speed = gui.add_slider("Speed", min=0.1, max=3.0, step=0.1, initial_value=1.0)
            self.legend = gui.add_html("")
        self.export = gui.add_button("Download modes (CSV)", icon="download")
        # What the view shows: the loaded model's modes, and the animation frames of the selected one.
        self.loaded: LoadedModel | None = None
        self.modes: ModeSet | None = None
        self._frames: list = []
        self._generation = 0
        self._stale = True  # the frames on the browser are not those of the selected mode and amplitude
        self._wants_play = True  # the play/pause button's state (the player also pauses off the mode layer)
        self.player = Player(self._show_frame)
        session.on_close(self.player.stop)
        session.subscribe("model", self._on_model)
        session.subscribe("layer", self._on_layer)
        session.subscribe("tab", self._on_tab)
        session.on_repick(self.choice, lambda: self._select(user=True))
        self.count.on_update(lambda _: self._compute())
        self.choices.on_change(self.choice, lambda user: self._select(user=user))
        self.choices.on_change(self.amplitude, lambda user: self._changed(user=user))
        self.speed.on_update(lambda _: setattr(self.player, "speed", float(self.speed.value)))
        self.play.on_click(lambda _: self._toggle_play())
        self.export.on_click(lambda _: self._export())

    # ---- modes of the loaded model

    def _on_model(self, loaded: LoadedModel) -> None:
        self.loaded = loaded
        self._compute()

    def _compute(self) -> None:
        loaded = self.loaded
        if loaded is None:
            return
        self.status.content = "Computing modes …"
        try:
            modes = mode_set(loaded.model, loaded.slipper_grids, int(self.count.value), key=(loaded.entry.key, "modes"))
        except Exception as exc:  # a mechanism, a bad restraint: the solver's words, on the panel
            self.status.content = f"⚠ modes: {exc}"
            return
        if loaded is not self.loaded:
            return  # another model was picked meanwhile
        self.modes = modes
        self.status.content = f"{modes.n_modes} modes, {modes.restraint}."
        labels = [modes.label(j) for j in range(modes.n_modes)]
        self.choices.refill(self.choice, labels, keep=labels[0])
        self._select()

    def selected(self) -> int | None:
        if self.modes is None or self.choice.value not in self.choice.options:
            return None
        return list(self.choice.options).index(self.choice.value)

    def _select(self, *, user: bool = False) -> None:
        j = self.selected()
        if j is None:
            return
        self.table.content = modes_table(self.modes, j)
        self._changed(user=user)

    def _changed(self, *, user: bool) -> None:
        """The mode or amplitude changed: rebuild the frames now if they are on screen (or the
        engineer asked for them), else when the mode layer is next shown."""
        self._stale = True
        if user and self.session.layer_name != "Mode shape":
            self.session.show_layer("Mode shape")  # builds, through _on_layer
        elif self.session.layer_name == "Mode shape":
            self._build_frames()

    def _on_tab(self, title: str) -> None:
        """The engineer opened the Modes tab: show the selected mode."""
        if title == "Modes" and self.selected() is not None and self.session.layer_name != "Mode shape":
            self.session.show_layer("Mode shape")

    def _on_layer(self, layer: str) -> None:
        self._label_play()
        if layer != "Mode shape":
            self.player.pause()
            return
        if self._stale:
            self._build_frames()
        elif self._wants_play:
            self.player.play()

    def _label_play(self) -> None:
        """ "Pause" only while the mode plays in the 3-D view; otherwise "Play" (which shows it)."""
        playing = self._wants_play and self.session.layer_name == "Mode shape"
        label, icon = ("Pause", "player-pause") if playing else ("Play", "player-play")
        if self.play.label != label:
            self.play.label, self.play.icon = label, icon

    # ---- frames

    def _build_frames(self) -> None:
        j, modes, loaded = self.selected(), self.modes, self.loaded
        if j is None or loaded is None:
            return
        with self._lock:
            self._generation += 1
            generation = self._generation
        self.player.pause()
        g = loaded.geometry
        phi = modes.translations[j]
        magnitude = np.linalg.norm(phi, axis=1)
        rgb = colormap.colors(magnitude, 0.0, 1.0)
        amplitude = float(self.amplitude.value) / 100.0 * g.size
        triangles = g.all_triangles()
        lines = g.line_segments()
        edges = g.panel_edges if not g.dense else np.zeros((0, 2), dtype=np.int64)  # outlines unless too many
        highest, lowest = int(np.argmax(magnitude)), int(np.argmin(magnitude))
        scene = self.session.scene
        frames = []
        with self.session.atomic():
            scene.remove_by_name("/modes/shape")
            scene.remove_by_name("/modes/undeformed")
            ghost = g.wireframe()
            if len(ghost):
                scene.add_line_segments(
                    "/modes/undeformed",
                    segment_points(g.xyz, ghost),
                    GHOST_COLOR,
                    thickness=1.0,
                    thickness_units="screen",
                )
            scene.add_frame("/modes/shape", show_axes=False)
            for level, s in enumerate(self.player.levels):
                if generation != self._generation:
                    return  # a newer request (slider still moving) supersedes this one
                xyz = g.xyz + amplitude * s * phi
                name = f"/modes/shape/f{level:02d}"
                frame = scene.add_frame(name, show_axes=False, visible=False)
                if len(triangles):
                    scene.add_glb(f"{name}/surface", unlit_glb(nodal_fringe(xyz, triangles, rgb)))
                if len(lines):
                    # A line element's colour: the mean of its two ends' |u|.
                    line_rgb = colormap.colors(magnitude[lines].mean(axis=1), 0.0, 1.0)
                    ribbons = segment_fringe(segment_points(xyz, lines), line_rgb, RIBBON_WIDTH * g.size)
                    scene.add_glb(f"{name}/lines", unlit_glb(ribbons))
                if len(edges):
                    scene.add_line_segments(
                        f"{name}/edges", segment_points(xyz, edges), tuple(line_colors(EDGE_COLOR)),
                        thickness=1.0, thickness_units="screen",
                    )  # fmt: skip
                self._add_marks(name, xyz, g, magnitude, highest, lowest)
                frames.append(frame)
        self._frames = frames
        self._stale = False
        bar = colormap.ColorBar(
            f"mode {j + 1}: displacement magnitude |u| / max |u|", 0.0, 1.0, "",
            f"{modes.frequencies_hz[j]:.2f} Hz, drawn at max |u| = {self.amplitude.value:g} % of the model size "
            f"({amplitude:.3g} {_length(loaded)}); a mode's amplitude is arbitrary. Max |u| at grid "
            f"{g.grid_ids[highest]}, min ({magnitude[lowest]:.2g}) at grid {g.grid_ids[lowest]}.",
        )  # fmt: skip
        self.legend.content = bar.html()
        self.session.set_colorbar("Mode shape", bar)
        self.player.reset()
        if self._wants_play:
            self.player.play()

    def _add_marks(self, name: str, xyz: np.ndarray, g, magnitude: np.ndarray, highest: int, lowest: int) -> None:
        """Markers at the grids of the largest and smallest |u| (the smallest: a slipper, usually)."""
        scene = self.session.scene
        at = xyz[[highest, lowest]].astype(np.float32)
        scene.add_point_cloud(
            f"{name}/extremes", at, MARK_COLOR, point_size=0.02 * g.size, point_shape="diamond", precision="float32"
        )
        scene.add_label(
            f"{name}/max", f"▲ max |u| (grid {g.grid_ids[highest]})", position=tuple(at[0]), anchor="bottom-left"
        )
        scene.add_label(
            f"{name}/min", f"▼ min |u| {magnitude[lowest]:.2g}", position=tuple(at[1]),
            anchor="top-right",
        )  # fmt: skip

    def _show_frame(self, previous: int | None, current: int) -> None:
        frames = self._frames
        if current >= len(frames):
            return
        with self.session.atomic():
            frames[current].visible = True
            if previous is not None and previous < len(frames) and previous != current:
                frames[previous].visible = False

    def _toggle_play(self) -> None:
        if self.session.layer_name != "Mode shape":  # "Play" off the mode layer: show the mode, playing
            self._wants_play = True
            self.session.show_layer("Mode shape")
            return
        self._wants_play = not self._wants_play
        self._label_play()
        if self._wants_play:
            self.player.play()
        else:
            self.player.pause()

    def _export(self) -> None:
        modes = self.modes
        if modes is None or self.loaded is None:
            return
        rows = [
            (j + 1, float(modes.frequencies_hz[j]), modes.kinds[j], float(modes.vertical_participation[j]))
            for j in range(modes.n_modes)
        ]
        self.session.download(
            "modes.csv", csv_bytes(["mode", "frequency [Hz]", "kind", "vertical participation"], rows)
        )


def modes_table(modes: ModeSet, selected: int) -> str:
    lines = ["| mode | f [Hz] | kind | vertical |", "|---:|---:|---|---:|"]
    for j in range(modes.n_modes):
        mark = "▶ " if j == selected else ""
        lines.append(
            f"| {mark}{j + 1} | {modes.frequencies_hz[j]:.2f} | {modes.kinds[j]} | {modes.vertical_participation[j]:.0%} |"
        )
    return "\n".join(lines)


def _length(loaded: LoadedModel) -> str:
    from solver.units import unit_system

    return unit_system(loaded.model.units).length
