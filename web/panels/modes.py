"""Modes panel: the sled's modes on its slippers, and the selected one animated.

Lists every mode with its frequency, its kind (vertical bending, torsion, lateral (in-plane)…) and
its vertical participation — the fraction of its kinetic energy in z, which says whether the ride
can excite it (the thesis's in-plane modes 4 and 5 have none). The selected mode plays as a
fringe plot of its displacement magnitude over the undeformed model (grey), with amplitude,
play/pause and speed controls; frames are precomputed and toggled (``web.animation``).
"""

from __future__ import annotations

import numpy as np

from web import colormap
from web.animation import Player
from web.export import csv_bytes
from web.modal_view import DEFAULT_MODES, ModeSet, mode_set
from web.panels.base import Panel
from web.session import LoadedModel, Session
from web.surfaces import nodal_fringe, segment_points, unlit_glb

GHOST_COLOR = (185, 185, 185)


class ModesPanel(Panel):
    def __init__(self, session: Session):
        super().__init__(session)
        gui = self.gui
        self.status = gui.add_markdown("Load a model in the **Model** tab.")
        self.count = gui.add_number("Modes to compute", DEFAULT_MODES, min=1, max=60, step=1)
        self.choice = gui.add_dropdown("Mode", ("(none)",), hint="pick a mode to animate it")
        self.table = gui.add_markdown("")
        with gui.add_folder("Animation"):
            self.play = gui.add_button("Pause", icon="player-pause")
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

    def _on_layer(self, layer: str) -> None:
        if layer != "Mode shape":
            self.player.pause()
            return
        if self._stale:
            self._build_frames()
        elif self._wants_play:
            self.player.play()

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
        segments = g.line_segments() if g.dense else g.wireframe()  # outlines ride along unless too many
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
                if len(segments):
                    scene.add_line_segments(
                        f"{name}/lines",
                        segment_points(xyz, segments),
                        rgb[segments].astype(np.uint8),
                        thickness=2.0,
                        thickness_units="screen",
                    )
                frames.append(frame)
        self._frames = frames
        self._stale = False
        self.legend.content = colormap.legend_html(f"mode {j + 1}: displacement magnitude |u| / max |u|", 0.0, 1.0) + (
            f'<div style="font-size:0.75em">{modes.frequencies_hz[j]:.2f} Hz, drawn at max |u| = '
            f"{self.amplitude.value:g} % of the model size ({amplitude:.3g} {_length(loaded)}); "
            "a mode's amplitude is arbitrary.</div>"
        )
        self.player.reset()
        if self._wants_play:
            self.player.play()

    def _show_frame(self, previous: int | None, current: int) -> None:
        frames = self._frames
        if current >= len(frames):
            return
        with self.session.atomic():
            frames[current].visible = True
            if previous is not None and previous < len(frames) and previous != current:
                frames[previous].visible = False

    def _toggle_play(self) -> None:
        self._wants_play = not self._wants_play
        self.play.label, self.play.icon = ("Pause", "player-pause") if self._wants_play else ("Play", "player-play")
        if not self._wants_play:
            self.player.pause()
        elif self.session.layer_name == "Mode shape":
            self.player.play()
        else:
            self.session.show_layer("Mode shape")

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
