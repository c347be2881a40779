"""Helpers for the service tests (not tests, not fixtures): an API app on a fresh archive with a
recording stand-in for the broker, a real ``redis-server`` on a free port, real Celery worker
processes and a real ``sledyne serve``, each started and stopped by the test that needs it."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml
from study_support import EXAMPLES, small_study

ROOT = Path(__file__).resolve().parents[1]
DECK = EXAMPLES / "mx_forebody_a.bdf"
SLIPPER_GRIDS = {"F1": 61, "F2": 63, "A1": 11, "A2": 13}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- the API in process, with the broker recorded ------------------------------------------------


@dataclass
class SentTask:
    name: str
    args: tuple
    task_id: str


@dataclass
class RecordingBroker:
    """Stands in for the Celery client in API tests that need no queue: it records what is published."""

    settings: object
    sent: list[SentTask] = field(default_factory=list)

    @property
    def conf(self):
        return type("Conf", (), {"sledyne": self.settings})()

    def send_task(self, name, args=(), task_id=None, queue=None, **_):
        self.sent.append(SentTask(name, tuple(args), task_id))


def api_settings(data_dir: Path, **kw):
    from api.settings import ApiSettings

    # TestClient's requests name the host "testserver": allowed beside the loopback names.
    kw.setdefault("allowed_hosts", ["127.0.0.1", "localhost", "::1", "testserver"])
    return ApiSettings(data_dir=data_dir, broker_url="redis://127.0.0.1:9/0", **kw)


@contextlib.contextmanager
def api_client(data_dir: Path, **settings):
    """(TestClient, write key, read-only key) on a fresh archive; published tasks in ``app.state.celery.sent``."""
    from fastapi.testclient import TestClient

    from api.keys import create_key
    from api.main import create_app

    app = create_app(api_settings(data_dir, **settings))
    app.state.celery = RecordingBroker(app.state.settings)
    write, _ = create_key(app.state.archive.engine, "alice")
    read, _ = create_key(app.state.archive.engine, "reader", "read")
    with TestClient(app) as client:
        yield client, write, read


def upload_deck(client, key: str) -> dict:
    r = client.post(
        "/api/v1/models", content=DECK.read_bytes(), headers={"X-API-Key": key, "Content-Type": "text/plain"}
    )
    assert r.status_code in (200, 201), r.text
    return r.json()


def http_study(ref: str, **kw) -> dict:
    """The small study of the study tests, its model named by archive reference."""
    doc = small_study(**kw)
    doc["base"]["model"] = ref
    return doc


def thesis_study(model: str, duration: float = 0.05) -> dict:
    """The thesis study (examples/thesis_study.yaml) with a short ride, the model as given."""
    doc = yaml.safe_load((EXAMPLES / "thesis_study.yaml").read_text())
    doc["base"]["model"] = model
    doc["base"]["duration"] = duration
    return doc


# --- real services ----------------------------------------------------------------------------------


@dataclass
class RedisServer:
    port: int
    process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        exe = shutil.which("redis-server")
        # No persistence: a restart loses every message, the worst case the recovery must handle.
        self.process = subprocess.Popen(
            [exe, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no",
             "--maxmemory-policy", "noeviction"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        wait_for(self.ping, 10, "redis-server to answer")

    def ping(self) -> bool:
        import redis

        try:
            return bool(redis.Redis(port=self.port, socket_timeout=0.5).ping())
        except redis.RedisError:
            return False

    def stop(self) -> None:
        if self.process is not None:
            self.process.terminate()
            self.process.wait(10)
            self.process = None


def redis_or_skip() -> None:
    if shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed (.ci/run installs it)")


def wait_for(condition, timeout: float, what: str, interval: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def service_env(data_dir: Path, broker_url: str, queue: str, **extra: str) -> dict[str, str]:
    """The environment that points a worker or an API process at this archive and broker, with the
    short heartbeat, staleness and recovery intervals that let fault tests finish in seconds."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLEDYNE_")}
    env.update(
        SLEDYNE_DATA_DIR=str(data_dir),
        SLEDYNE_BROKER_URL=broker_url,
        SLEDYNE_QUEUE=queue,
        SLEDYNE_HEARTBEAT_S="0.5",
        SLEDYNE_STALE_AFTER_S="3",
        SLEDYNE_RECOVERY_INTERVAL_S="1",
        PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]),
    )
    env.update(extra)
    return env


class Processes:
    """Started service processes, each in a process group of its own (so one SIGKILL takes a Celery
    worker with its pool children), all stopped at the end."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.running: dict[str, subprocess.Popen] = {}

    def start(self, name: str, argv: list[str], env: dict[str, str]) -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        process = subprocess.Popen(
            argv, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, cwd=ROOT
        )
        self.running[name] = process
        return process

    def worker(self, name: str, env: dict[str, str]) -> subprocess.Popen:
        argv = [sys.executable, "-m", "celery", "-A", "worker.celery_app", "worker", "--pool=prefork", "--concurrency=1",
                f"--hostname={name}@%h", f"--queues={env['SLEDYNE_QUEUE']}", "--loglevel=warning",
                "--without-mingle", "--without-gossip"]  # fmt: skip
        return self.start(name, argv, env)

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        process = self.running.pop(name)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, sig)
        process.wait(30)

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def stop_all(self) -> None:
        for name in list(self.running):
            with contextlib.suppress(ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(self.running[name].pid, signal.SIGTERM)
                self.running[name].wait(15)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.running[name].pid, signal.SIGKILL)
            self.running.pop(name)
