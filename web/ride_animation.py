"""The 3-D ride played back: the sled's structure moved by its rigid motion and its modes, u = T η.

A 3-D ride (``formulation: complete``) keeps η, the Craig–Bampton coordinates, at every history
sample, and the reduction's basis T gives every grid's motion from them. Each frame is the
structure drawing of the Model tab at one sample, displaced by u = T η times one exaggeration for
the whole ride (so a frame's motion is to scale against every other frame's), coloured by the
elastic deflection |u − u_rigid| — what is left of u after the cg's rigid motion (sway, heave,
roll, pitch, yaw: the ride's own least-squares summary) — in the model's length, not exaggerated.
Each slipper is a dot at its displaced grid, red while any of its contacts bears (on the
railhead, under it or on a side face), grey while it floats in its gaps.

As for the modes (``web.animation``), the frames go to the browser once as hidden scene nodes and
playing flips ``visible`` flags; a long ride is shown at ``MAX_FRAMES`` evenly spaced samples. The
time slider, the "go to" instants and the player all move one time cursor, which the Ride panel's
charts draw (``on_time``); while playing, the charts follow a few times a second.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from solver.ride.kernel import W_STATE
from web import colormap
from web.animation import Player
from web.camera import RIDE_VIEW
from web.controls import Choices
from web.structure import StructureGeometry
from web.surfaces import nodal_fringe, segment_points, unlit_glb

LAYER = "Ride (3-D)"
ROOT = "/ride"
MAX_FRAMES = 240
FRAME_VERTEX_BUDGET = 2_000_000  # grids × frames sent to the browser at most (a large model gets fewer frames)
RIDE_SECONDS = 8.0  # the whole ride's playback at speed 1
CURSOR_EVERY_S = 0.25  # while playing, the charts' time cursor follows this often
GHOST_COLOR = (185, 185, 185)
RAIL_COLOR = (90, 90, 90)
BEARING_COLOR = (214, 39, 40)
FREE_COLOR = (120, 120, 120)
CHOOSE = "(pick an instant)"


def frame_samples(n_samples: int, n_grids: int) -> np.ndarray:
    """The history samples the frames show: all, or evenly spaced ones within the budgets."""
    n = min(n_samples, MAX_FRAMES, max(24, FRAME_VERTEX_BUDGET // max(n_grids, 1)))
    return np.unique(np.round(np.linspace(0, n_samples - 1, n)).astype(int))


def ride_motion(rp, grid_ids) -> tuple[np.ndarray, np.ndarray]:
    """(samples, n_grids, 3) u = T η and the rigid part of it, for the grids ``grid_ids`` in order."""
    system, h = rp.system, rp.history
    where = {int(g): i for i, g in enumerate(system.grids)}
    rows = np.array([where[int(g)] for g in grid_ids])
    basis = system.basis.reshape(len(system.grids), 6, -1)[rows, :3, :]  # (n, 3, n_eta)
    u = np.einsum("gcj,sj->sgc", basis, h.eta)
    rigid_eta = rp.result.rigid_history() @ system.rigid_coordinates[:, 1:].T  # (samples, n_eta)
    return u, np.einsum("gcj,sj->sgc", basis, rigid_eta)


def bearing(rp) -> np.ndarray:
    """(samples, S) True while any contact of the slipper bears (its state is not 0, free)."""
    system, h = rp.system, rp.history
    names = [s.name for s in system.slippers]
    out = np.zeros((len(h.t), len(names)), dtype=bool)
    for c, contact in enumerate(system.contacts):
        out[:, names.index(contact.slipper)] |= h.contacts[:, c, W_STATE] != 0
    return out


class RideAnimation:
    def __init__(self, session, gui, on_time: Callable[[float, bool], None]):
        """``on_time(t, settled)``: the time cursor moved to ride time ``t`` (a history sample's);
        ``settled`` is False while playing."""
        self.session = session
        self.on_time = on_time
        self.choices = Choices()
        self._lock = threading.Lock()
        self.folder = gui.add_folder("3-D ride: the structure in motion, u = T η", visible=False)
        with self.folder:
            self.help = gui.add_markdown("")
            self.play = gui.add_button("Play", icon="player-play")
            self.time = gui.add_slider("Ride time t [s]", min=0.0, max=1.0, step=1e-4, initial_value=0.0,
                                       hint="the instant the 3-D view shows; the charts' grey line")  # fmt: skip
            self.go_to = gui.add_dropdown("Go to", (CHOOSE,), hint="jump to a slipper's peak")
            self.exaggeration = gui.add_slider(
                "Exaggeration [%]", min=0.5, max=30.0, step=0.5, initial_value=8.0,
                hint="the largest displacement of the ride is drawn as this percentage of the sled's size",
            )  # fmt: skip
            self.speed = gui.add_slider("Speed", min=0.1, max=3.0, step=0.1, initial_value=1.0,
                                        hint=f"1: the whole ride in {RIDE_SECONDS:g} s")  # fmt: skip
            self.legend = gui.add_html("")
        self.rp = None
        self.geometry: StructureGeometry | None = None
        self.samples = np.zeros(0, dtype=int)
        self.scale = 0.0
        self._frames: list = []
        self._instants: dict[str, float] = {}
        self._stale = True
        self._wants_play = False
        self._last_cursor = 0.0
        self._framed: StructureGeometry | None = None  # the geometry the camera was last pointed at
        self.player = Player(self._show_frame, cycle_seconds=RIDE_SECONDS)
        session.on_close(self.player.stop)
        session.subscribe("layer", self._on_layer)
        self.play.on_click(lambda _: self._toggle_play())
        self.choices.on_change(self.time, lambda user: self.seek_time(float(self.time.value), user=user))
        self.choices.on_change(self.go_to, lambda user: self._go_to(user))
        self.choices.on_change(self.exaggeration, lambda user: self._changed(user))
        self.speed.on_update(lambda _: setattr(self.player, "speed", float(self.speed.value)))

    # ---- the ride to show

    def load(self, rp, geometry: StructureGeometry, instants: dict[str, float], start: float) -> None:
        """Show ``rp`` (a 3-D replay) on ``geometry``; ``instants``: label → time for "go to";
        ``start``: the time shown first (paused there)."""
        self.player.pause()
        self._wants_play = False
        self._set_play_label()
        h = rp.history
        samples = frame_samples(len(h.t), len(geometry.grid_ids))
        u, rigid = ride_motion(rp, geometry.grid_ids)
        with self._lock:
            self.rp, self.geometry, self.samples = rp, geometry, samples
            self.u, self.elastic = u[samples], np.linalg.norm((u - rigid)[samples], axis=2)
            self.bearing = bearing(rp)[samples]
            self._instants = dict(instants)
            self._stale = True
        self.player.set_sequence(np.arange(len(samples)))
        t = h.t[samples]
        spacing = float(t[1] - t[0]) if len(t) > 1 else 1.0
        step = 10.0 ** np.floor(np.log10(spacing))  # a round step the number box shows digits of
        with self.choices.quiet(self.time):
            self.time.min, self.time.max, self.time.step = float(t[0]), float(t[-1]), step
            self.time.precision = max(0, round(-float(np.log10(step))))
            self.time.value = round(float(t[self.frame_at(start)]) / step) * step
        self.choices.refill(self.go_to, [CHOOSE, *instants], keep=CHOOSE)
        self.folder.visible = True
        self.player._step = self.frame_at(start)
        self._frames = []
        if self.session.layer_name == LAYER:
            self._on_layer(LAYER)

    def hide(self) -> None:
        """A planar ride: no 3-D motion to show."""
        self.player.pause()
        with self._lock:
            self.rp = None
            self._frames = []
        self.folder.visible = False
        for part in ("shape", "undeformed", "rails"):
            self.session.scene.remove_by_name(f"{ROOT}/{part}")

    def frame_at(self, t: float) -> int:
        """The frame nearest time ``t``."""
        times = self.rp.history.t[self.samples]
        return int(np.argmin(np.abs(times - t)))

    @property
    def sample(self) -> int:
        """The history sample on screen."""
        return int(self.samples[self.player.step]) if len(self.samples) else 0

    @property
    def time_now(self) -> float:
        """The ride time on screen."""
        return float(self.rp.history.t[self.sample]) if self.rp is not None else 0.0

    # ---- controls

    def seek_time(self, t: float, *, user: bool = False) -> None:
        if self.rp is None:
            return
        self.player.pause()
        if self._wants_play:
            self._wants_play = False
            self._set_play_label()
        if user and self.session.layer_name != LAYER:
            self.session.show_layer(LAYER)  # builds, through _on_layer
        self.player.seek(self.frame_at(t))
        self.on_time(self.time_now, True)

    def _go_to(self, user: bool) -> None:
        t = self._instants.get(self.go_to.value)
        if t is not None:
            self.seek_time(t, user=user)

    def _changed(self, user: bool) -> None:
        self._stale = True
        if user and self.session.layer_name != LAYER:
            self.session.show_layer(LAYER)
        elif self.session.layer_name == LAYER:
            self._build()

    def _toggle_play(self) -> None:
        if self.rp is None:
            return
        self._wants_play = not self._wants_play
        self._set_play_label()
        if not self._wants_play:
            self.player.pause()
            self.on_time(self.time_now, True)
        elif self.session.layer_name == LAYER:
            self.player.play()
        else:
            self.session.show_layer(LAYER)

    def _set_play_label(self) -> None:
        self.play.label, self.play.icon = ("Pause", "player-pause") if self._wants_play else ("Play", "player-play")

    def _on_layer(self, layer: str) -> None:
        # The Model tab's slippers and rails belong to the model it shows, which need not be the
        # ride's: the ride layer draws the ride's own rails and slippers instead.
        supports = self.session.scene.get_handle_by_name("/supports")
        if supports is not None:
            supports.visible = layer != LAYER or self.rp is None
        if layer != LAYER:
            self.player.pause()
            return
        if self.rp is None:
            return
        if self._stale or not self._frames:
            self._build()
            if self._framed is not self.geometry:
                self._framed = self.geometry
                self.session.look_at(self.geometry, RIDE_VIEW)  # both rails and every slipper in sight
        if self._wants_play:
            self.player.play()

    # ---- frames

    def _build(self) -> None:
        rp, g = self.rp, self.geometry
        if rp is None or g is None:
            return
        self.player.pause()
        peak = float(np.linalg.norm(self.u, axis=2).max())
        self.scale = scale = float(self.exaggeration.value) / 100.0 * g.size / peak if peak > 0 else 0.0
        top = float(self.elastic.max()) or 1.0
        triangles = g.all_triangles()
        segments = g.line_segments() if g.dense else g.wireframe()
        slipper_rows = np.array([s.index for s in g.slippers], dtype=int)
        names = [s.name for s in rp.system.slippers]
        order = [names.index(s.name) for s in g.slippers]
        t = rp.history.t[self.samples]
        marker = 0.03 * g.size
        above = g.center + np.array([0.0, 0.0, 0.5 * float(np.ptp(g.xyz[:, 2])) + 0.08 * g.size])
        scene = self.session.scene
        frames = []
        with self.session.atomic():
            scene.remove_by_name(f"{ROOT}/shape")
            scene.remove_by_name(f"{ROOT}/undeformed")
            scene.remove_by_name(f"{ROOT}/rails")
            ghost = g.wireframe()
            if len(ghost):
                scene.add_line_segments(f"{ROOT}/undeformed", segment_points(g.xyz, ghost), GHOST_COLOR,
                                        thickness=1.0, thickness_units="screen")  # fmt: skip
            for i, (label, ends) in enumerate(g.rails()):
                scene.add_line_segments(f"{ROOT}/rails/rail_{i}", ends[None], RAIL_COLOR, thickness=4.0,
                                        thickness_units="screen")  # fmt: skip
                scene.add_label(f"{ROOT}/rails/label_{i}", label, position=tuple(ends[0]), anchor="bottom-left")
            scene.add_frame(f"{ROOT}/shape", show_axes=False)
            for k in range(len(self.samples)):
                xyz = g.xyz + scale * self.u[k]
                rgb = colormap.colors(self.elastic[k], 0.0, top)
                name = f"{ROOT}/shape/f{k:03d}"
                frame = scene.add_frame(name, show_axes=False, visible=False)
                if len(triangles):
                    scene.add_glb(f"{name}/surface", unlit_glb(nodal_fringe(xyz, triangles, rgb)))
                if len(segments):
                    scene.add_line_segments(f"{name}/lines", segment_points(xyz, segments),
                                            rgb[segments].astype(np.uint8), thickness=2.0,
                                            thickness_units="screen")  # fmt: skip
                if len(slipper_rows):
                    on = self.bearing[k][order]
                    colors = np.where(on[:, None], BEARING_COLOR, FREE_COLOR).astype(np.uint8)
                    scene.add_point_cloud(f"{name}/slippers", xyz[slipper_rows], colors, point_size=marker,
                                          point_shape="circle")  # fmt: skip
                scene.add_label(f"{name}/time", f"t = {t[k]:.4f} s", position=tuple(above), anchor="bottom-center")
                frames.append(frame)
        self._frames = frames
        self._stale = False
        L = rp.units.length
        self.legend.content = colormap.legend_html("elastic deflection |u − u_rigid| (true size)", 0.0, top, L) + (
            f'<div style="font-size:0.75em">Drawn ×{scale:,.0f}: the ride\'s largest |u| = {peak:.4g} {L} '
            f"shows as {self.exaggeration.value:g} % of the sled's size. Grey lines: the sled at rest. Dots: "
            '<span style="color:#d62728">●</span> slipper bearing on a face, '
            '<span style="color:#787878">●</span> free in its gaps.</div>'
        )
        self.player.reset()
        self.on_time(self.time_now, True)
        if self._wants_play:
            self.player.play()

    def _slider_time(self, frame: int) -> float:
        """Frame ``frame``'s time on the slider's grid (the slider rounds to its step)."""
        step = float(self.time.step)
        return round(float(self.rp.history.t[self.samples[frame]]) / step) * step

    def _show_frame(self, previous: int | None, current: int) -> None:
        frames = self._frames
        if current >= len(frames):
            return
        with self.session.atomic():
            frames[current].visible = True
            if previous is not None and previous < len(frames) and previous != current:
                frames[previous].visible = False
        t = self._slider_time(current)
        if self.time.value != t:
            with self.choices.quiet(self.time):
                self.time.value = t
        if self.player.playing:
            now = time.monotonic()
            if now - self._last_cursor >= CURSOR_EVERY_S:
                self._last_cursor = now
                self.on_time(float(self.rp.history.t[self.samples[current]]), False)
