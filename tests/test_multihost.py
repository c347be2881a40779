"""Workers on several hosts, one of them cut off mid-study (issue 18, docs/service.md "Past one machine").

Each "host" is a network namespace of its own (``ip netns``), joined to this machine's root namespace
by a veth pair with a private /30 (10.x.y.1 on the root side, 10.x.y.2 inside; no default route, so a
host reaches nothing but its peer address). Nothing leaves the machine: the pairs are point-to-point
links, and the root namespace does not forward. In the root namespace run the cluster's shared
services, reachable from the hosts only at the veth addresses:

* a private ``redis-server`` (the broker) bound to 127.0.0.1 and the root side of every pair, its
  protected mode off (which otherwise refuses clients from outside the loopback interface when no
  password is set: these pairs are private to this machine; a real deployment sets a password);
* the PostgreSQL server the archive's tests use (tests/archive_backends.py; .ci/postgres in CI) —
  it listens on 127.0.0.1 only, and the machine's server is not reconfigured for a test: a TCP relay
  of this test listens on each pair's root-side address and connects to it, so to the hosts it is a
  database server at their peer address. A fresh schema per test, dropped afterwards.

The array and table store is this machine's file system, which every namespace sees: the shared
file system a real deployment mounts on every host.

Three hosts each run ``ip netns exec HOST celery … worker`` (one process). A study of 24 chunks is
submitted from the root namespace (the API's submit and dispatch); once the doomed host is computing a
chunk and others have finished some, its link is taken down and then its processes are SIGKILLed: a
host lost to the network, its TCP peers left with half-open connections. The survivors' recovery
pass reaps the lost chunk once its heartbeat is stale and re-dispatches; the study finishes. Then:
every run succeeded exactly once (one result, one array file per run), the lost chunk redone once by
another host, the work spread over several hosts, and every run's arrays, the collected per-case
arrays and the study's tables bit-identical to the same study worked off by one process.

Skipped, saying why, where namespaces cannot be made (not root, no ``ip``, a kernel or container
that refuses), or where redis-server or PostgreSQL is missing. The namespaces are deleted however
the test ends; names carry the test process's id, and leftovers of a killed earlier run (its process
gone) are deleted at the next run's start.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
import pytest
import yaml
from archive_backends import POSTGRES_URL, _admin, postgres_unavailable
from service_support import Processes, free_port, redis_or_skip, service_env, wait_for
from study_support import small_study

from cli.study import pid_alive

pytestmark = pytest.mark.integration

PREFIX = "sledyne-mh-"  # namespace names: PREFIX + "<pid>-<host>"
HOSTS = 3
# Short rides in small chunks: enough chunks (24) that the cut falls mid-study, short enough for the
# whole test, worker start-up included, to stay within about a minute on a loaded 2-core machine.
STUDY = dict(realizations=24, chunk=2, duration=0.2)
# Sessions a cut-off host leaves open in a transaction are ended by the server after this long
# (idle_in_transaction_session_timeout): PostgreSQL would otherwise hold their row locks until TCP
# keepalive noticed the lost peer — two hours by default (docs/service.md, "Past one machine").
IDLE_IN_TRANSACTION_MS = 10_000


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


def namespaces_unavailable() -> str | None:
    """Why this machine cannot make network namespaces for the test, or None."""
    if not sys.platform.startswith("linux"):
        return "network namespaces are Linux's"
    if os.geteuid() != 0:
        return "creating network namespaces needs root (ip netns add)"
    if shutil.which("ip") is None:
        return "no `ip` command (Debian package iproute2)"
    probe = f"{PREFIX}probe-{os.getpid()}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def remove_leftovers() -> None:
    """Namespaces of earlier runs whose test process is gone (a SIGKILLed pytest skips its cleanup)."""
    listing = _ip("netns", "list", check=False).stdout
    for name in re.findall(rf"^({re.escape(PREFIX)}(\d+)-\S+)", listing, re.MULTILINE):
        if not pid_alive(int(name[1])):
            _ip("netns", "del", name[0], check=False)


# A route's destination: "10.1.2.0/24 dev …", "local 10.1.2.1 dev … table local", "broadcast …".
ROUTE = r"^(?:[a-z]+\s+)?(\d+\.\d+\.\d+\.\d+(?:/\d+)?)\s"


def free_subnet() -> ipaddress.IPv4Network:
    """A private /24 (10.x.y.0, carved into one /30 per host) that no route of this machine covers."""
    used = [
        ipaddress.ip_network(m, strict=False)
        for m in re.findall(ROUTE, _ip("-4", "route", "show", "table", "all").stdout, re.MULTILINE)
    ]
    for attempt in range(200):
        candidate = ipaddress.ip_network(f"10.{200 + (os.getpid() + attempt) % 50}.{(attempt * 37) % 256}.0/24")
        if not any(candidate.overlaps(net) for net in used):
            return candidate
    raise RuntimeError("no free 10.x.y.0/24 for the test's veth pairs")


@dataclass(frozen=True)
class Host:
    """One namespace and its veth pair: ``outer`` (root side, ``gateway``) and ``inner`` (``address``)."""

    namespace: str
    outer: str
    inner: str
    gateway: str
    address: str


class Network:
    """The hosts' namespaces and links; ``remove`` deletes them all (and with a namespace its pair)."""

    def __init__(self, count: int):
        pid = os.getpid()
        subnet = free_subnet()
        self.hosts = []
        for i, pair in zip(range(count), subnet.subnets(new_prefix=30), strict=False):
            first, second = list(pair.hosts())
            self.hosts.append(Host(f"{PREFIX}{pid}-{i}", f"smh{pid}o{i}", f"smh{pid}i{i}", str(first), str(second)))

    def create(self) -> None:
        for h in self.hosts:
            _ip("netns", "add", h.namespace)
            _ip("link", "add", h.outer, "type", "veth", "peer", "name", h.inner, "netns", h.namespace)
            _ip("addr", "add", f"{h.gateway}/30", "dev", h.outer)
            _ip("link", "set", h.outer, "up")
            _ip("-n", h.namespace, "link", "set", "lo", "up")
            _ip("-n", h.namespace, "addr", "add", f"{h.address}/30", "dev", h.inner)
            _ip("-n", h.namespace, "link", "set", h.inner, "up")

    def cut(self, host: Host) -> None:
        _ip("link", "set", h := host.outer, "down")
        assert "state DOWN" in _ip("link", "show", h).stdout

    def pids(self, host: Host) -> set[int]:
        return {int(p) for p in _ip("netns", "pids", host.namespace, check=False).stdout.split()}

    def remove(self) -> None:
        for h in self.hosts:
            _ip("netns", "del", h.namespace, check=False)
            _ip("link", "del", h.outer, check=False)  # gone with its namespace, unless that failed


class Relay:
    """A TCP relay: listens on ``(host, port)`` and joins each connection to ``target``, byte for byte.
    It stands for the network between a host and PostgreSQL: the server sees the relay, the host a
    server at its peer address. A cut-off host's connections stay open at the server's side, as over
    a real network where its FIN never arrives."""

    def __init__(self, listen: tuple[str, int], target: tuple[str, int]):
        self.target = target
        self.flowing = threading.Event()  # cleared by ``hold``: bytes wait in the relay, both ways
        self.flowing.set()
        self.server = socket.create_server(listen)
        self.sockets: list[socket.socket] = [self.server]
        threading.Thread(target=self._accept, daemon=True, name=f"relay-{listen[0]}").start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.server.accept()
            except OSError:
                return
            try:
                upstream = socket.create_connection(self.target, timeout=10)
            except OSError:
                client.close()
                continue
            upstream.settimeout(None)
            self.sockets += [client, upstream]
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    def hold(self) -> None:
        """Stop forwarding (a partition of this link): nothing the host sends reaches the server."""
        self.flowing.clear()

    def release(self) -> None:
        self.flowing.set()

    def _pump(self, source: socket.socket, sink: socket.socket) -> None:
        try:
            while data := source.recv(65536):
                self.flowing.wait()
                sink.sendall(data)
        except OSError:
            pass
        finally:
            with contextlib.suppress(OSError):
                sink.shutdown(socket.SHUT_WR)

    def close(self) -> None:
        self.flowing.set()  # held pumps wake to closed sockets and end
        for s in self.sockets:
            with contextlib.suppress(OSError):
                s.close()


def postgres_address() -> tuple[str, int]:
    from sqlalchemy.engine import make_url

    url = make_url(POSTGRES_URL)
    return url.host or "127.0.0.1", url.port or 5432


def database_url(host: str, port: int, schema: str) -> str:
    from sqlalchemy.engine import make_url

    url = make_url(POSTGRES_URL).set(drivername="postgresql+psycopg", host=host, port=port)
    options = f"-csearch_path={schema} -cidle_in_transaction_session_timeout={IDLE_IN_TRANSACTION_MS}"
    return url.update_query_dict({"options": options}).render_as_string(hide_password=False)


@pytest.fixture
def network():
    reason = namespaces_unavailable() or postgres_unavailable()
    if reason:
        pytest.skip(reason)
    redis_or_skip()
    remove_leftovers()
    net = Network(HOSTS)
    try:
        net.create()
        yield net
    finally:
        net.remove()


@pytest.fixture
def schema():
    name = f"multihost_{secrets.token_hex(6)}"
    _admin(f"CREATE SCHEMA {name}")
    try:
        yield name
    finally:
        _admin(f"DROP SCHEMA {name} CASCADE")


def celery_worker(name: str) -> list[str]:
    return [sys.executable, "-m", "celery", "-A", "worker.celery_app", "worker", "--pool=prefork", "--concurrency=1",
            f"--hostname={name}@%h", "--loglevel=warning", "--without-mingle", "--without-gossip"]  # fmt: skip


def test_a_study_across_hosts_survives_losing_one(network, schema, tmp_path):
    from api.queue import make_client
    from archive.execute import work
    from archive.queue import dispatch_study
    from archive.records import RunStatus, StudyStatus
    from archive.reduce import collect, reduce, stored_tables
    from archive.settings import QueueSettings
    from archive.store import Archive
    from archive.submission import submit
    from solver.study.spec import StudySpec

    data = tmp_path / "data"  # the shared array and table store
    queue = f"multihost-{secrets.token_hex(4)}"
    redis_port = free_port()
    gateways = [h.gateway for h in network.hosts]
    processes = Processes(tmp_path)
    processes.start("redis", [shutil.which("redis-server"), "--port", str(redis_port), "--bind", "127.0.0.1",
                              *gateways, "--protected-mode", "no", "--save", "", "--appendonly", "no"],
                    dict(os.environ))  # fmt: skip
    relays = [Relay((g, free_port()), postgres_address()) for g in gateways]
    root_env = service_env(data, f"redis://127.0.0.1:{redis_port}/0", queue)
    root = QueueSettings(
        data_dir=data,
        database_url=database_url(*postgres_address(), schema),
        broker_url=f"redis://127.0.0.1:{redis_port}/0",
        queue=queue,
    )
    try:
        wait_for(lambda: _redis_answers(redis_port), 10, "redis-server to answer")
        archive = Archive.open(root)  # migrated here, before the hosts open it
        for i, (host, relay) in enumerate(zip(network.hosts, relays, strict=True)):
            env = root_env | {
                "SLEDYNE_BROKER_URL": f"redis://{host.gateway}:{redis_port}/0",
                "SLEDYNE_DATABASE_URL": database_url(host.gateway, relay.server.getsockname()[1], schema),
            }
            processes.start(f"host{i}", ["ip", "netns", "exec", host.namespace, *celery_worker(f"host{i}")], env)

        doc = small_study(**STUDY)
        spec = StudySpec.model_validate(doc)
        study, _ = submit(archive, spec, yaml.safe_dump(doc), base_dir=tmp_path)
        dispatch_study(make_client(root), archive, study)
        doomed = network.hosts[0]

        def doomed_is_computing():
            mine = _names(network.pids(doomed))
            runs = [m.run for m in archive.study_runs(study.id)]
            busy = any(r.status == RunStatus.RUNNING and r.worker in mine for r in runs)
            others_done = any(r.status == RunStatus.SUCCEEDED and r.worker not in mine for r in runs)
            return busy and others_done

        def held_while_computing():
            """Its database link held at a moment it is computing: the chunk can no longer finish
            (seen computing, then held: a result committed in between shows, and the hold is let go)."""
            if not doomed_is_computing():
                return False
            relays[0].hold()
            if doomed_is_computing():
                return True
            relays[0].release()
            return False

        try:
            wait_for(held_while_computing, 60, "the doomed host to compute a chunk beside the others", 0.05)
        except AssertionError:
            raise AssertionError(_logs(processes)) from None
        lost_workers = _names(network.pids(doomed))
        network.cut(doomed)  # the host is gone from the network first ...
        processes.kill("host0")  # ... then its processes die, their goodbyes never sent
        wait_for(lambda: not network.pids(doomed), 10, "the doomed host's processes to end")
        # What it was computing when its link was held: it could not finish it.
        lost = sorted(
            m.run.id
            for m in archive.study_runs(study.id)
            if m.run.status == RunStatus.RUNNING and m.run.worker in lost_workers
        )
        assert lost, "the doomed host was between chunks when cut off"

        def finished():
            s = archive.get_study(study.id)
            return s if s.status not in (StudyStatus.QUEUED, StudyStatus.RUNNING) else None

        try:
            final = wait_for(finished, 90, "the study to finish on the surviving hosts", 0.25)
            assert final.status == StudyStatus.SUCCEEDED, final
            tables = wait_for(lambda: stored_tables(archive, study.id), 30, "the reduce step's tables", 0.25)
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n{_logs(processes)}") from None

        members = archive.study_runs(study.id)
        assert len(members) == 2 * STUDY["realizations"] // STUDY["chunk"]
        assert all(m.run.status == RunStatus.SUCCEEDED for m in members)
        redone = [m.run for m in members if m.run.attempt > 1]
        assert [r.id for r in redone] == lost  # the lost chunk, and only it, was done again ...
        assert [r.attempt for r in redone] == [2]  # ... once ...
        assert redone[0].worker not in lost_workers  # ... by another host
        for m in members:  # one result each: one array file
            assert len(archive.list_artifacts(run_id=m.run.id, kind="run-arrays").items) == 1
        host_of = {name: i for i, h in enumerate(network.hosts) for name in _names(network.pids(h))}
        host_of |= dict.fromkeys(lost_workers, 0)
        assert len({host_of[m.run.worker] for m in members}) >= 2, host_of  # the work was spread over hosts
        distributed = collect(archive, study.id)
        hashes = {(m.case_index, m.realization): m.run.arrays_hash for m in members}

        one = Archive.open(QueueSettings(data_dir=tmp_path / "one-process"))  # SQLite, in this process
        alone, _ = submit(one, spec, yaml.safe_dump(doc), base_dir=tmp_path)
        work(one, study_id=alone.id)
        undisturbed, _ = reduce(one, alone.id)
        expected_tables = stored_tables(one, alone.id)
        assert hashes == {(m.case_index, m.realization): m.run.arrays_hash for m in one.study_runs(alone.id)}
        one.close()
    finally:
        processes.stop_all()
        for relay in relays:
            relay.close()
        with contextlib.suppress(NameError):
            archive.close()

    for a, b in zip(distributed.cases, undisturbed.cases, strict=True):
        assert a.arrays["realization"].tolist() == list(range(STUDY["realizations"]))  # each ride once, in order
        assert a.arrays.keys() == b.arrays.keys()
        for name in a.arrays:
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    document, text, _ = tables
    expected_document, expected_text, _ = expected_tables
    assert {k: v for k, v in document.items() if k != "study"} == {
        k: v for k, v in expected_document.items() if k != "study"
    }
    assert text == expected_text


def _redis_answers(port: int) -> bool:
    import redis

    try:
        return bool(redis.Redis(port=port, socket_timeout=0.5).ping())
    except redis.RedisError:
        return False


def _names(pids: set[int]) -> set[str]:
    """The archive's worker names (``archive.execute.worker_name``: ``hostname:pid``) of these processes
    (a namespace has its own network, not its own host name)."""
    return {f"{socket.gethostname()}:{pid}" for pid in pids}


def _logs(processes: Processes) -> str:
    return "\n".join(f"--- {n}\n{processes.log(n)[-3000:]}" for n in list(processes.running))


def test_a_pooled_connection_lost_while_idle_is_replaced_before_use(monkeypatch):
    """A PostgreSQL connection idle in the pool past ``PING_IDLE_AFTER_S`` is pinged at checkout and,
    found dead (here its backend terminated, as a server restart or a firewall's idle timeout leaves
    it), replaced before the statement runs; one used a moment ago is not pinged."""
    reason = postgres_unavailable()
    if reason:
        pytest.skip(reason)
    import psycopg
    from sqlalchemy import text

    from archive import db

    monkeypatch.setattr(db, "PING_IDLE_AFTER_S", 0.2)
    engine = db.make_engine(POSTGRES_URL)
    try:
        with engine.connect() as c:
            first = c.execute(text("SELECT pg_backend_pid()")).scalar()
        with psycopg.connect(POSTGRES_URL, autocommit=True) as admin:
            admin.execute("SELECT pg_terminate_backend(%s)", (first,))
        wait_for(lambda: _backend_gone(first), 10, "the backend to end")
        time.sleep(0.3)  # idle past the threshold
        with engine.connect() as c:
            second = c.execute(text("SELECT pg_backend_pid()")).scalar()
        assert second != first  # a new connection, and no error
        with engine.connect() as c:  # within the threshold: the same connection, trusted
            assert c.execute(text("SELECT pg_backend_pid()")).scalar() == second
    finally:
        engine.dispose()


def _backend_gone(pid: int) -> bool:
    import psycopg

    with psycopg.connect(POSTGRES_URL, autocommit=True) as admin:
        return admin.execute("SELECT count(*) FROM pg_stat_activity WHERE pid = %s", (pid,)).fetchone()[0] == 0
