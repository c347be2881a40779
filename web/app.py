"""The viewer server: one viser server, one session per browser, the tabs each session shows.

``serve`` is what ``sledyne view`` and ``sledyne serve`` run; ``Viewer`` is the same server as an
object, for the tests and the benchmark. The app picks the backend (``open_backend``) and owns the
list of tabs (``TABS``), which it hands to every session. Bound to 127.0.0.1 unless told otherwise
— viser has no authentication, so anything wider belongs behind a proxy that has it — and the share
button (a tunnel to viser's public relay) is off.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
import traceback
from pathlib import Path

import viser

# The panels are imported here, not at the first browser's connection: trimesh and the archive's
# SQLAlchemy and Arrow take seconds to import, which the first engineer would otherwise wait for.
from web.backend.base import Backend, BackendError
from web.panels.calibration import CalibrationPanel
from web.panels.deformation import DeformationPanel
from web.panels.environment import EnvironmentPanel
from web.panels.model import ModelPanel
from web.panels.modes import ModesPanel
from web.panels.ride import RidePanel
from web.panels.study import StudyPanel
from web.panels.submit import SubmitPanel
from web.session import PANEL_WIDTH, Session, Tab

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
BRAND_COLOR = (30, 70, 140)
TABS = (
    Tab("Model", "box", ModelPanel),
    Tab("Modes", "wave-sine", ModesPanel),
    Tab("Ride", "chart-line", RidePanel),
    Tab("Deformation", "vector-triangle", DeformationPanel),
    Tab("Environment", "wave-square", EnvironmentPanel),
    Tab("Study", "table", StudyPanel),
    Tab("New study", "player-play", SubmitPanel),
    Tab("Calibration", "target", CalibrationPanel),
)


class Viewer:
    def __init__(self, backend: Backend, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, verbose: bool = True):
        self.backend = backend
        self.server = viser.ViserServer(host=host, port=port, label="SLEDYNE", verbose=verbose)
        self.server.gui.configure_theme(
            show_share_button=False, show_logo=False, control_width="large", brand_color=BRAND_COLOR
        )
        # Fringe colours must read as colours: a dim environment, no shadows across the panels.
        self.server.scene.configure_environment_map("warehouse", environment_intensity=0.35)
        self.server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        self.server.gui.main_panel.dock_right()
        self.server.gui.main_panel.set_width(PANEL_WIDTH)
        # Open the archive and read the model list now, and the model every browser opens first (with
        # its modes) in the background, so the first engineer does not wait for them.
        try:
            models = backend.list_models()
        except BackendError as exc:  # said again, on the page, to whoever connects
            print(f"sledyne view: ⚠ {exc}", file=sys.stderr, flush=True)
            models = []
        except Exception:  # reported again, on the panel, to whoever connects
            traceback.print_exc()
            models = []
        self.prepared = threading.Event()  # set once the read-ahead is done (the benchmark waits for it)
        if models:
            threading.Thread(
                target=_prepare, args=(backend, models[0], self.prepared), name="read-ahead", daemon=True
            ).start()
        else:
            self.prepared.set()
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}"

    def _connect(self, client: viser.ClientHandle) -> None:
        session = Session(client, self.backend, TABS)
        with self._lock:
            self.sessions[client.client_id] = session
        try:
            session.build()
        except Exception:  # one browser's failure must not take the server down; say why in the log
            traceback.print_exc()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        self.server.stop()
        self.backend.close()


def _prepare(backend: Backend, entry, done: threading.Event) -> None:
    from web.modal_view import DEFAULT_MODES, mode_set

    try:
        model = backend.load_model(entry.key)
        mode_set(model, entry.slipper_grids, DEFAULT_MODES, key=(entry.key, "modes"))
    except Exception:  # the panel that needs it reports the same failure to its engineer
        pass
    finally:
        done.set()


def open_backend(*, data_dir: str | None = None, api_url: str | None = None) -> Backend:
    """The HTTP API's backend when given its URL, else the archive in ``data_dir`` (./sledyne-data)."""
    if data_dir and api_url:
        raise ValueError("give a data directory or an API URL, not both")
    if api_url:
        from web.backend.http import ApiBackend

        return ApiBackend(api_url)
    from web.backend.local import LocalBackend

    return LocalBackend(Path(data_dir or "./sledyne-data"))


class _NoHandshakeFailures(logging.Filter):
    """A connection that closes before its request (a port probe, a health check, a browser's
    preconnect) is no error: websockets logs it with a traceback; viser filters that only after its
    first HTTP request, so a probe at start printed one."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.getMessage() not in ("opening handshake failed", "connection rejected (200 OK)")


def _quiet_handshake_failures() -> None:
    server = logging.getLogger("websockets.server")
    if not any(isinstance(f, _NoHandshakeFailures) for f in server.filters):
        server.addFilter(_NoHandshakeFailures())


def serve(
    host: str, port: int, *, data_dir: str | None = None, api_url: str | None = None, exact_port: bool = False
) -> None:
    """Serve the viewer until interrupted (blocking). viser moves to the next free port when ``port`` is
    taken: said so here, or refused with ``exact_port`` (``sledyne serve``, which printed the address)."""
    _quiet_handshake_failures()
    viewer = Viewer(open_backend(data_dir=data_dir, api_url=api_url), host=host, port=port, verbose=False)
    if viewer.port != port and port != 0:
        if exact_port:
            viewer.stop()
            raise OSError(f"viewer port {port} is in use (viser found {viewer.port} free); choose another")
        print(f"sledyne view: port {port} is taken; serving on {viewer.port} instead", flush=True)
    print(f"sledyne viewer at {viewer.url} ({viewer.backend.describe()}); Ctrl-C stops it", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
