"""One browser's viewer: its tabs, its part of the scene, and what it has picked.

Everything a browser sees is built through its own ``ClientHandle`` (``client.gui``,
``client.scene``), so each engineer picks their own model, mode and case; a reload is a new
client and ``web.app`` builds a new session for it, with the app's list of tabs. The session is
the panels' message bus and imports none of them: a panel that picks something *publishes* it
here ("model", "ride", "study") and the panels that show it *subscribe* — the model panel
publishes the loaded sled, the modes and deformation panels draw it.

The 3-D view shows one layer at a time — the model, the animated mode, the deformed shape, or a
3-D ride in motion — chosen in the "3-D view" dropdown or by the panel the engineer is working in
(opening the Model, Modes or Deformation tab shows its layer); the slippers, rails and the axis triad
stay in every layer. A layer that is a fringe plot registers its colour bar (``set_colorbar``): it
is drawn over the 3-D view while that layer shows, and into the PNG the view is saved as.

The view's state lives in the page's URL query (``?tab=Ride&study=3&case=1&realization=2``): the page
opens the URL's tab and reports the rest ("url"), the Ride panel rides that realization and puts
what it shows back in the URL (``set_url``), so a reload opens the same view.

viser tells the server nothing about which tab a browser shows, nor about a dropdown's option
picked again (its client drops a pick equal to the current value). A small script in the page
(``_HOOK_JS``, run by an ``<img onerror>`` in a GUI HTML element: viser inserts that HTML as it
is) reports both through a hidden text input, via ``window.__viserMutable.sendMessage`` — which viser
exposes for its end-to-end tests and debugging, not as an API: where it is missing, the script does
nothing and the viewer works as before, with tabs that leave the 3-D view alone.
"""

from __future__ import annotations

import html
import io
import json
import threading
import traceback
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs

import numpy as np

from solver.fe.model import StructuralModel
from web import camera as views
from web import colormap
from web.backend.base import Backend, ModelEntry
from web.structure import StructureGeometry

LAYERS = {"Model": "/model", "Mode shape": "/modes", "Deformed shape": "/deformation", "Ride (3-D)": "/ride"}
PANEL_WIDTH = 560  # px: room for the six tabs in a row and a time-history chart beside the 3-D view
TRIAD_COLORS = ((220, 40, 40), (40, 160, 40), (40, 80, 220))
OVERLAY_STYLE = (
    "position:fixed;left:16px;bottom:16px;z-index:10;width:330px;pointer-events:none;"
    "background:rgba(255,255,255,0.88);border:1px solid #ccc;border-radius:4px;padding:4px 8px;color:#222"
)
# The page-side hook (see the module's docstring): reports the tab shown and a dropdown option picked
# again, as JSON in the hidden input's value (a counter keeps each report a change).
_HOOK_JS = """(function () {
  var w = window, uuid = '%s';
  if (w.__sledyneHook) { w.__sledyneHook.uuid = uuid; w.__sledyneHook.tab = null; w.__sledyneHook.report(); return; }
  var hook = w.__sledyneHook = {uuid: uuid, n: 0, tab: null};
  function send(kind, value) {
    var m = w.__viserMutable;
    if (!m || !m.sendMessage) return;
    hook.n += 1;
    m.sendMessage({type: 'GuiUpdateMessage', uuid: hook.uuid,
                   updates: {value: JSON.stringify({kind: kind, value: value, n: hook.n})}});
  }
  hook.report = function () {
    var el = document.querySelector('[role=tab][aria-selected=true]');
    var label = el ? el.textContent.trim() : null;
    if (label && label !== hook.tab) { hook.tab = label; hook.setTab(label); send('tab', label); }
  };
  new MutationObserver(hook.report).observe(document.body, {subtree: true, attributes: true,
                                                           attributeFilter: ['aria-selected']});
  /* The view's state in the URL's query (?tab=…&study=…&case=…&realization=…; a fragment would break
     viser's websocket URL): on load, open its tab and tell the server the rest; on a tab change, keep
     the URL's tab. (No line comments here: the attribute may arrive on one line.) */
  hook.params = function () { return new URLSearchParams(w.location.search); };
  hook.setTab = function (label) {
    var p = hook.params(); p.set('tab', label); w.history.replaceState(null, '', '?' + p.toString());
  };
  var wanted = hook.params().get('tab'), tabTries = 0, hashTries = 0;
  (function openTab() {
    if (!wanted) return;
    var tabs = Array.prototype.slice.call(document.querySelectorAll('[role=tab]'));
    var tab = tabs.filter(function (t) { return t.textContent.trim() === wanted; })[0];
    if (tab && tab.getAttribute('aria-selected') === 'true') return;  /* opened: the engineer takes over */
    if (tab) {
      ['pointerdown', 'mousedown', 'pointerup', 'mouseup', 'click'].forEach(function (kind) {
        var E = kind.indexOf('pointer') === 0 ? w.PointerEvent : w.MouseEvent;
        tab.dispatchEvent(new E(kind, {bubbles: true, cancelable: true, view: w, button: 0, isPrimary: true}));
      });  /* a bare click() does not switch the tab: it listens to the pointer */
    }
    if (++tabTries < 160) setTimeout(openTab, 250);  /* a slow page builds its tabs late */
  })();
  (function sendHash() {
    if (!w.location.search) return;
    if (w.__viserMutable && w.__viserMutable.sendMessage) { send('url', w.location.search); return; }
    if (++hashTries < 200) setTimeout(sendHash, 100);
  })();
  document.addEventListener('click', function (e) {
    var option = e.target && e.target.closest ? e.target.closest('[role=option]') : null;
    var input = document.activeElement;
    if (option && input && input.id && option.textContent.trim() === String(input.value || '').trim()) {
      send('repick', input.id);
    }
  }, true);
})();"""


def _view_shape(camera) -> tuple[float, float]:
    """(vertical field of view, width/height) of a browser's 3-D view, as it last reported them;
    viser's defaults before it has (or with no browser: the server's initial camera)."""
    fov = float(getattr(camera, "fov", 0.0) or views.FOV)
    width, height = (int(getattr(camera, k, 0) or 0) for k in ("image_width", "image_height"))
    return fov, (width / height if width and height else views.ASPECT)


def url_state(query: str) -> dict[str, str]:
    """The URL query's ``key=value`` pairs (``?study=3&case=1&realization=2``)."""
    return {k: v[-1] for k, v in parse_qs(query.lstrip("?")).items()}


@dataclass(frozen=True)
class LoadedModel:
    """The sled the session looks at: its entry, the model, the drawable geometry, its slippers."""

    entry: ModelEntry
    model: StructuralModel
    geometry: StructureGeometry
    slipper_grids: dict[str, int] | None


@dataclass(frozen=True)
class Tab:
    """One tab of the panel column: its title, its icon (tabler), and what builds its panel."""

    title: str
    icon: str
    panel: Callable[[Session], Any]


class Session:
    def __init__(self, target, backend: Backend, tabs: Sequence[Tab]):
        """``target``: a viser ``ClientHandle`` (a browser) — or the ``ViserServer`` itself, which
        has the same ``scene``/``gui`` and lets the tests drive a session without a browser."""
        self.target = target
        self.scene = target.scene
        self.gui = target.gui
        self.backend = backend
        self.tabs = tuple(tabs)
        self._subscribers: dict[str, list[Callable[[Any], None]]] = defaultdict(list)
        self._current: dict[str, Any] = {}
        self._closers: list[Callable[[], None]] = []
        self._lock = threading.RLock()
        self.panels: dict[str, Any] = {}
        self.layer = None  # the "3-D view" dropdown
        self.layer_name = "Model"
        self.tab = None  # the tab the browser shows, once its page has said so
        self.colorbars: dict[str, colormap.ColorBar] = {}  # layer → the colour bar drawn while it shows
        self.overlay = None  # the colour bar over the 3-D view (an HTML element fixed to the window)
        self._events = None  # the hidden input the page hook reports through
        self._repick: dict[str, list[Callable[[], None]]] = defaultdict(list)
        self.geometry: StructureGeometry | None = None  # what the view buttons frame

    # ---- publish / subscribe

    def subscribe(self, topic: str, callback: Callable[[Any], None]) -> None:
        self._subscribers[topic].append(callback)

    def publish(self, topic: str, value: Any) -> None:
        with self._lock:
            self._current[topic] = value
            callbacks = list(self._subscribers[topic])
        for cb in callbacks:
            cb(value)

    def current(self, topic: str, default=None):
        return self._current.get(topic, default)

    def on_close(self, callback: Callable[[], None]) -> None:
        self._closers.append(callback)

    def close(self) -> None:
        for cb in self._closers:
            try:
                cb()
            except Exception:  # closing a half-gone client must not stop the other closers
                traceback.print_exc()

    # ---- what every panel needs from the browser

    def atomic(self):
        return self.target.atomic()

    def download(self, filename: str, content: bytes) -> None:
        """Send a file to this browser (CSV, PNG): it appears as a download link."""
        self.target.send_file_download(filename, content, save_immediately=True)

    def screenshot_png(self) -> bytes:
        """The 3-D view as this browser renders it now, as PNG (viser renders it client-side)."""
        from PIL import Image

        if not hasattr(self.target, "get_render"):
            raise RuntimeError("no browser to render the view")
        camera = self.target.camera
        height = max(240, min(int(camera.image_height or 720), 1440))
        width = max(320, min(int(camera.image_width or 1280), 2560))
        image = Image.fromarray(np.asarray(self.target.get_render(height, width, transport_format="png", timeout=20.0)))
        if image.mode == "RGBA":  # the canvas's background is transparent: white, as the page shows it
            image = Image.alpha_composite(Image.new("RGBA", image.size, (255, 255, 255, 255)), image)
        bar = self.colorbars.get(self.layer_name)
        if bar is not None:
            image = colormap.stamp(image, bar)
        buffer = io.BytesIO()
        image.save(buffer, format="PNG")
        return buffer.getvalue()

    def show_layer(self, layer: str) -> None:
        """Make ``layer`` (a key of LAYERS) the one the 3-D view shows."""
        if layer not in LAYERS:
            raise ValueError(f"no layer {layer!r}")
        with self.atomic():
            for name, root in LAYERS.items():
                handle = self.scene.get_handle_by_name(root)
                if handle is not None:
                    handle.visible = name == layer
        changed = layer != self.layer_name
        self.layer_name = layer
        if self.layer is not None and self.layer.value != layer:
            self.layer.value = layer
        self._draw_overlay()
        if changed:
            self.publish("layer", layer)

    def set_colorbar(self, layer: str, bar: colormap.ColorBar | None) -> None:
        """The colour bar of ``layer``'s fringe plot (None: it has none); drawn while it shows."""
        if bar is None:
            self.colorbars.pop(layer, None)
        else:
            self.colorbars[layer] = bar
        if layer == self.layer_name:
            self._draw_overlay()

    def _draw_overlay(self) -> None:
        if self.overlay is None:
            return
        bar = self.colorbars.get(self.layer_name)
        content = "" if bar is None else f'<div style="{OVERLAY_STYLE}">{bar.html()}</div>'
        if self.overlay.content != content:
            self.overlay.content = content

    def on_repick(self, dropdown, callback: Callable[[], None]) -> None:
        """Call ``callback()`` when the engineer picks the option ``dropdown`` already shows (viser
        sends no update for it; the page hook reports it)."""
        uuid = getattr(getattr(dropdown, "_impl", None), "uuid", None)
        if uuid is not None:
            self._repick[uuid].append(callback)

    def _on_page_event(self, text: str) -> None:
        try:
            event = json.loads(text)
            kind, value = event["kind"], event["value"]
        except (ValueError, KeyError, TypeError):
            return
        if kind == "tab" and isinstance(value, str):
            self.tab = value
            self.publish("tab", value)
        elif kind == "url" and isinstance(value, str):
            self.publish("url", url_state(value))
        elif kind == "repick":
            for cb in list(self._repick.get(value, ())):
                cb()

    def set_url(self, **state) -> None:
        """Put ``state`` (with the tab shown) in the browser's URL, so a reload opens the same view."""
        pairs = {k: str(v) for k, v in ({"tab": self.tab} | state).items() if v is not None}
        # merged into the page's own query (viser's ?websocket=… stays)
        script = ("var p = new URLSearchParams(window.location.search);"
                  + "".join(f"p.set({json.dumps(k)}, {json.dumps(v)});" for k, v in pairs.items())
                  + "window.history.replaceState(null, '', '?' + p.toString());")  # fmt: skip
        self._url.content = f'<img src="data:," alt="" style="display:none" onerror="{html.escape(script)}">'

    def look_at(self, geometry: StructureGeometry, view: str = "3/4") -> None:
        """Frame the sled from a ``web.camera.VIEWS`` direction: by default from its right side, nose to
        the right, a little from above (the 3-D ride opens on ``web.camera.RIDE_VIEW``)."""
        self.geometry = geometry
        self._draw_triad(geometry)
        lo, hi = geometry.bounds()
        camera = getattr(self.target, "camera", None)
        fov, aspect = _view_shape(camera)
        slippers = views.marker_points([s.position for s in geometry.slippers], geometry.size)
        position, center = views.pose(
            lo, hi, view, size=geometry.size, fov=fov, aspect=aspect,
            triangles=geometry.xyz[geometry.all_triangles()], slippers=slippers,
        )  # fmt: skip
        if camera is not None:
            # viser moves look_at along with the position: set the position first, then look_at.
            camera.position = tuple(position)
            camera.look_at = tuple(center)
            camera.up_direction = (0.0, 0.0, 1.0)
        else:
            self.target.initial_camera.position = tuple(position)
            self.target.initial_camera.look_at = tuple(center)

    def _draw_triad(self, g: StructureGeometry) -> None:
        """The basic x, y, z axes by the rear of the right rail, on the camera's side of it and clear of
        the rails' labels, outside the layers (always shown)."""
        length = 0.12 * g.size
        lo = g.xyz.min(axis=0)
        origin = np.array([lo[0], lo[1] - 0.3 * g.size, lo[2]])
        with self.atomic():
            self.scene.add_frame("/triad", show_axes=False, position=tuple(origin))
            for i, name in enumerate("xyz"):
                tip = np.zeros(3)
                tip[i] = length
                self.scene.add_line_segments(
                    f"/triad/{name}", np.array([[np.zeros(3), tip]], dtype=np.float32), TRIAD_COLORS[i],
                    thickness=3.0, thickness_units="screen",
                )  # fmt: skip
                self.scene.add_label(f"/triad/{name}_label", name, position=tuple(1.15 * tip), anchor="center-center")

    def set_view(self, view: str) -> None:
        """Point the camera along one of ``web.camera.VIEWS`` at the loaded model."""
        if self.geometry is not None:
            self.look_at(self.geometry, view)

    # ---- building

    def build(self) -> None:
        self.scene.set_up_direction("+z")
        for root in LAYERS.values():
            self.scene.add_frame(root, show_axes=False)
        self.gui.add_markdown(f"**SLEDYNE viewer** · {self.backend.describe()}")
        self.layer = self.gui.add_dropdown(
            "3-D view", tuple(LAYERS), initial_value="Model", hint="which shape the 3-D view shows"
        )
        self.layer.on_update(lambda _: self.show_layer(self.layer.value))
        buttons = self.gui.add_button_group(
            "View from", tuple(views.VIEWS), hint="point the camera at the model from here"
        )
        buttons.on_click(lambda event: self.set_view(event.target.value))
        snapshot = self.gui.add_button(
            "Save view as PNG", icon="camera", hint="the 3-D view as this browser draws it, with its colour bar"
        )
        snapshot.on_click(lambda _: self._save_png())
        self.overlay = self.gui.add_html("")
        self._events = self.gui.add_text("page events", "", visible=False)
        self._events.on_update(lambda _: self._on_page_event(self._events.value))
        self._url = self.gui.add_html("")  # set_url's script
        uuid = getattr(self._events._impl, "uuid", "")
        self.gui.add_html(f'<img src="data:," alt="" style="display:none" onerror="{html.escape(_HOOK_JS % uuid)}">')
        group = self.gui.add_tab_group()
        for tab in self.tabs:
            with group.add_tab(tab.title, tab.icon):
                self.panels[tab.title] = tab.panel(self)
        self.show_layer("Model")
        # Each panel fills itself from the backend: the first model, the newest study, its first ride.
        # Only an engineer's own choices switch the 3-D view; filling in leaves it on the model.
        for panel in self.panels.values():
            panel.start()
        state = self.current("url")
        if state:  # the page's URL arrived while the panels filled in (each with its newest): it wins
            self.publish("url", state)

    def _save_png(self) -> None:
        try:
            self.download("sledyne-view.png", self.screenshot_png())
        except Exception as exc:
            self.notify("PNG export failed", str(exc))

    def notify(self, title: str, body: str) -> None:
        add = getattr(self.target, "add_notification", None)
        if add is not None:
            add(title, body, auto_close_seconds=8.0, color="red")
