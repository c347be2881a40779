"""``sledyne serve`` (issue 17): it says where the API and the viewer are, starts without a traceback,
refuses a port in use with a clear error (no silent move), and its viewer dies with it — even when
``serve`` itself is SIGKILLed."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from service_support import ROOT, free_port, wait_for

pytest.importorskip("viser")


def listening(port: int) -> bool:
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
        return True
    return False


def serve(tmp_path, api_port: int, viewer_port: int, log) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLEDYNE_")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    argv = [sys.executable, "-m", "cli", "serve", "--data", str(tmp_path / "data"), "--port", str(api_port),
            "--viewer-port", str(viewer_port)]  # fmt: skip
    return subprocess.Popen(argv, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True).stdout
    return bool(state.strip()) and not state.strip().startswith("Z")


def test_the_viewer_is_announced_and_dies_with_a_killed_serve(tmp_path):
    api_port, viewer_port = free_port(), free_port()
    log_path = tmp_path / "serve.log"
    with open(log_path, "w") as log:
        process = serve(tmp_path, api_port, viewer_port, log)
    viewers: list[int] = []
    try:
        wait_for(lambda: listening(api_port) and listening(viewer_port), 120, "the API and the viewer to listen")
        wait_for(lambda: "sledyne viewer at" in log_path.read_text(), 30, "the viewer to say where it is")
        text = log_path.read_text()
        assert f"viewer at http://127.0.0.1:{viewer_port}" in text
        assert f"API at http://127.0.0.1:{api_port}/api/v1" in text
        assert "Traceback" not in text and "taken" not in text
        viewers = children(process.pid)
        assert viewers
        process.send_signal(signal.SIGKILL)  # serve alone, not its process group
        process.wait(10)
        wait_for(lambda: not listening(viewer_port), 15, "the orphaned viewer to let its port go")
        wait_for(lambda: not any(alive(p) for p in viewers), 15, "the viewer process to end")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        for pid in viewers:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("which", ["viewer", "API"])
def test_a_port_in_use_is_a_clear_error(tmp_path, which):
    api_port, viewer_port = free_port(), free_port()
    with socket.socket() as taken:
        taken.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        taken.bind(("127.0.0.1", viewer_port if which == "viewer" else api_port))
        taken.listen()
        log_path = tmp_path / "serve.log"
        with open(log_path, "w") as log:
            process = serve(tmp_path, api_port, viewer_port, log)
        try:
            assert process.wait(60) != 0
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
        text = log_path.read_text()
        port = viewer_port if which == "viewer" else api_port
        assert f"{which} port {port} on 127.0.0.1 is in use" in text
        assert "Traceback" not in text
        time.sleep(0.2)
        assert not listening(api_port if which == "viewer" else viewer_port)  # nothing else was started
