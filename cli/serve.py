"""``sledyne serve``: the HTTP API (uvicorn) and the browser viewer, on one machine.

The API is ``api.main:create_app`` under uvicorn; the viewer (``web.app.serve``, viser) runs in a
process of its own beside it, reading through the API. Workers are separate processes (``sledyne
worker``), here or on other machines, pointed at the same broker and archive through the same
``SLEDYNE_*`` variables (docs/service.md). Without Redis the API still serves the archive; studies it
accepts wait in the database until a worker and a broker are there.
"""

from __future__ import annotations

import os
import sys

from cli.main import UserError


def register(sub) -> None:
    p = sub.add_parser("serve", help="serve the HTTP API and the browser viewer")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=8000, help="API port (default 8000)")
    p.add_argument("--workers", type=int, default=1, help="API server processes (default 1)")
    p.add_argument(
        "--data", metavar="DIR", help="result archive directory (default: SLEDYNE_DATA_DIR or ./sledyne-data)"
    )
    p.add_argument("--viewer-port", type=int, default=8080, help="viewer port (default 8080)")
    p.add_argument("--no-viewer", action="store_true", help="serve the API alone")
    p.add_argument("--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"])
    p.set_defaults(run=run)


def _viewer_main(host: str, port: int, api_url: str, parent: int) -> None:
    """The viewer process: it dies with ``sledyne serve`` (even a SIGKILLed one), waits for the API to
    answer, serves on exactly ``port`` and says where; a failure is one line, not a traceback."""
    _die_with_parent(parent)
    try:
        _wait_for_api(api_url)
        from web.app import serve

        serve(host, port, data_dir=None, api_url=api_url, exact_port=True)
    except KeyboardInterrupt:
        pass
    except Exception as exc:  # a viewer that cannot start must not take the API down, nor spew
        print(f"sledyne serve: the viewer stopped: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        sys.exit(1)


def _die_with_parent(parent: int) -> None:
    """End this process when ``parent`` ends. On Linux the kernel sends SIGTERM (PR_SET_PDEATHSIG);
    elsewhere, and as a backstop, a thread notices that this process was reparented."""
    import signal
    import threading
    import time

    if sys.platform.startswith("linux"):
        import contextlib
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:  # it died before the line above took effect
        os._exit(0)

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="sledyne-serve-watch", daemon=True).start()


def _wait_for_api(api_url: str, timeout_s: float = 120.0) -> None:
    """Until the API accepts connections (uvicorn's server processes may start after the viewer)."""
    import socket
    import time
    from urllib.parse import urlsplit

    parts = urlsplit(api_url)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            socket.create_connection((parts.hostname, parts.port), timeout=1.0).close()
            return
        except OSError:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the API at {api_url} did not answer within {timeout_s:g} s") from None
            time.sleep(0.2)


def check_port_free(host: str, port: int, what: str) -> None:
    """A clear error now, rather than a traceback (or a silent move to another port) later."""
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn and viser bind
        try:
            s.bind((host, port))
        except OSError as exc:
            raise UserError(
                f"{what} port {port} on {host} is in use ({exc.strerror}): another `sledyne serve` or "
                f"`sledyne view`? Stop it, or choose another port"
                + (" (--viewer-port, or --no-viewer)" if what == "viewer" else " (--port)")
            ) from None


def start_viewer(host: str, port: int, api_url: str):
    """The viewer in a process of its own (viser runs its own event loop and must not share uvicorn's)
    that dies with this one; None, with a note, when this installation has no viewer."""
    import importlib.util
    import multiprocessing

    try:
        available = importlib.util.find_spec("web.app") is not None
    except ModuleNotFoundError:
        available = False
    if not available:
        print("sledyne serve: no viewer in this installation (web.app); serving the API alone", file=sys.stderr)
        return None
    process = multiprocessing.get_context("spawn").Process(
        target=_viewer_main, args=(host, port, api_url, os.getpid()), name="sledyne-viewer", daemon=True
    )
    process.start()
    return process


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def run(args) -> int:
    import uvicorn

    for name, value in (("--port", args.port), ("--viewer-port", args.viewer_port)):
        if not 0 < value <= 65535:
            raise UserError(f"{name} {value}: not a port number")
    if args.workers < 1:
        raise UserError("--workers must be at least 1")
    if args.data:
        os.environ["SLEDYNE_DATA_DIR"] = args.data  # the API's settings (and its server processes) read it
    if args.host not in ("0.0.0.0", "::", "127.0.0.1", "localhost", "::1"):
        # Bound to one address: the API answers to it by that address too (an IP literal, no DNS name an
        # attacker could re-point), unless the allowed hosts are set (docs/service.md).
        from api.settings import LOOPBACK_HOSTS

        os.environ.setdefault("SLEDYNE_ALLOWED_HOSTS", ",".join((*LOOPBACK_HOSTS, args.host)))
    check_port_free(args.host, args.port, "API")
    if not args.no_viewer:
        check_port_free(args.host, args.viewer_port, "viewer")
    viewer = None
    api_host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    api_url = f"http://{_url_host(api_host)}:{args.port}"
    print(f"sledyne serve: API at {api_url}/api/v1 (docs: {api_url}/api/v1/docs)", flush=True)
    if not args.no_viewer:
        viewer = start_viewer(args.host, args.viewer_port, api_url)
        if viewer is not None:
            print(f"sledyne serve: viewer at http://{_url_host(api_host)}:{args.viewer_port}", flush=True)
    try:
        uvicorn.run(
            "api.main:create_app",
            factory=True,
            host=args.host,
            port=args.port,
            workers=args.workers,
            log_level=args.log_level,
            proxy_headers=True,
        )
    finally:
        if viewer is not None and viewer.is_alive():
            viewer.terminate()
            viewer.join(5)
    return 0
