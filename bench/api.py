"""Load on the HTTP API and throughput through the queue, against the CLI path.

    .venv/bin/python bench/api.py [--clients 50] [--client-processes 5] [--seconds 30] [--think 0] [--workers 2] [--rides 6000]
                                  [--database sqlite|postgresql|postgresql://…] [--load-only | --throughput-only]

Starts its own stack on this machine (redis-server on a free port, ``sledyne serve`` with one
uvicorn process, ``sledyne worker`` processes, a fresh archive in a temporary directory: its
metadata in SQLite, or with ``--database postgresql`` in a fresh schema of the local PostgreSQL server
(``postgresql://postgres@127.0.0.1:5432/postgres``, or the server and database of a URL given
instead), dropped afterwards), then:

1. **Load**: ``--clients`` concurrent clients, each submitting a small study (the bundled sled, a
   few short rides; a distinct name per submission, so each is a new study) and polling its job
   every ``--poll`` seconds until it is done, then waiting ``--think`` seconds before its next
   submission (the clients' first submissions spread over that interval), for ``--seconds``. Prints
   throughput and p50/p99 latency of the submit and status calls, and the rides the queue got through
   meanwhile. With no think time (the default) the clients form a closed loop that keeps the API
   saturated: each call then waits for the ones ahead of it, and its latency is the clients' number
   over the throughput (Little's law), whatever one call costs; ``--think`` gives the latency at the
   load that many users thinking that long between studies offer.
2. **Throughput**: one ensemble study of ``--rides`` thesis rides (2.001 s at 24,000 in/s) of the
   bundled sled through the API and the workers, and the same study through ``sledyne study`` with
   as many workers; rides/s of each, as a fraction of the kernel's own (``bench/ride.py``'s
   ensemble figure, measured in this process before and after: issue 18's targets are 0.8 through
   the queue, 0.85 for the CLI), and the share of the workers' time spent in the solver (the rest is
   queue and archive overhead: claiming, heartbeats, storing results, messages).

Every request goes to 127.0.0.1 only, and every loop ends by its deadline.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "examples" / "mx_forebody_a.bdf"
sys.path.insert(0, str(ROOT))

from bench.study import kernel_rides_per_s  # noqa: E402
from cli.worker import DEFAULT_NICE  # noqa: E402
from solver.study.spec import DEFAULT_CHUNK  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def study(model: str, name: str, *, realizations: int, chunk: int, duration: float, cases: int = 2) -> dict:
    doc = yaml.safe_load((ROOT / "examples" / "thesis_study.yaml").read_text())
    base = doc["base"]
    base["model"], base["duration"] = model, duration
    return {
        "name": name,
        "base": base,
        "grid": [{"name": "k", "path": "slippers.stiffness", "values": [4.8e5 * 2**i for i in range(cases)]}],
        "realizations": realizations,
        "chunk": chunk,
        "seed": 1980,
    }


LOCAL_POSTGRES = "postgresql://postgres@127.0.0.1:5432/postgres"


class PostgresSchema:
    """A fresh schema in the database of ``url`` for one bench run (its tables made by the archive's
    migrations when the API opens it), dropped at the end: the bench never touches other schemas."""

    def __init__(self, url: str):
        import secrets

        import psycopg

        self.admin = url.replace("postgresql+psycopg://", "postgresql://", 1)
        self.name = f"sledyne_bench_{secrets.token_hex(4)}"
        with psycopg.connect(self.admin, autocommit=True) as conn:
            conn.execute(f"CREATE SCHEMA {self.name}")
        self.url = f"{self.admin}{'&' if '?' in self.admin else '?'}options=-csearch_path%3D{self.name}"

    def drop(self) -> None:
        import psycopg

        with psycopg.connect(self.admin, autocommit=True) as conn:
            conn.execute(f"DROP SCHEMA IF EXISTS {self.name} CASCADE")


class Stack:
    def __init__(
        self,
        tmp: Path,
        workers: int,
        api_workers: int = 1,
        worker_nice: int = DEFAULT_NICE,
        database_url: str | None = None,
    ):
        self.tmp, self.procs = tmp, []
        self.redis_port, self.api_port = free_port(), free_port()
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("SLEDYNE_")}
        self.env.update(
            SLEDYNE_DATA_DIR=str(tmp / "data"),
            SLEDYNE_BROKER_URL=f"redis://127.0.0.1:{self.redis_port}/0",
            PYTHONPATH=str(ROOT),
        )
        if database_url:
            self.env["SLEDYNE_DATABASE_URL"] = database_url
        # One owner submits for all the clients: its submission rate (60 a minute by default) would turn
        # the load into 429s. Still counted in Redis on every submission, as in service, never reached.
        self.env["SLEDYNE_SUBMIT_RATE"] = "1000000000"
        self._start([shutil.which("redis-server"), "--port", str(self.redis_port), "--bind", "127.0.0.1", "--save", "",
                     "--appendonly", "no"])  # fmt: skip
        self._start(
            [
                sys.executable,
                "-m",
                "cli",
                "serve",
                "--no-viewer",
                "--port",
                str(self.api_port),
                "--log-level",
                "warning",
                "--workers",
                str(api_workers),
            ]
        )
        self._start([sys.executable, "-m", "cli", "worker", "--concurrency", str(workers), "--nice", str(worker_nice),
                     "--loglevel", "warning"])  # fmt: skip
        key = subprocess.run(
            [sys.executable, "-m", "cli", "apikey", "create", "bench"],
            env=self.env,
            capture_output=True,
            text=True,
            check=True,
        )
        self.key = key.stdout.strip()
        self.url = f"http://127.0.0.1:{self.api_port}/api/v1"

    def _start(self, argv):
        log = open(self.tmp / f"{Path(argv[0]).name}-{len(self.procs)}.log", "w")  # noqa: SIM115
        self.procs.append(
            subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, cwd=ROOT)
        )

    def stop(self):
        for p in reversed(self.procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(20)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)


def process_tree_cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process and its descendants (from /proc; 0 where there is none):
    what the API spent, whatever else the machine was doing meanwhile."""
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    children: dict[int, list[int]] = {}
    times: dict[int, float] = {}
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else ():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(entry.name))
        times[int(entry.name)] = (int(fields[11]) + int(fields[12])) / ticks
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += times.get(p, 0.0)
        todo += children.get(p, [])
    return total


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, max(0, round(q / 100 * (len(values) - 1))))]


async def wait_healthy(client, deadline: float) -> None:
    while time.monotonic() < deadline:
        try:
            if (await client.get("/health")).status_code == 200:
                return
        except Exception:
            pass
        await asyncio.sleep(0.2)
    raise SystemExit("the API did not come up")


async def load(
    url: str,
    key: str,
    model: str,
    clients: int,
    seconds: float,
    poll: float,
    realizations: int,
    first: int = 0,
    think: float = 0.0,
    of: int = 1,
) -> dict:
    """``clients`` clients (numbered from ``first`` of ``of`` in all: their studies' names differ across
    processes, and their first submissions are spread over ``think``) on one event loop."""
    import httpx

    submit_ms, status_ms, finished, rides, errors, failures = [], [], [], [0], {}, []
    deadline = time.monotonic() + seconds
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, headers={"X-API-Key": key}, timeout=30, limits=limits) as client:

        async def one(c: int):
            c += first
            n = 0
            await asyncio.sleep(think * c / of)
            while time.monotonic() < deadline:
                doc = study(model, f"load-{c}-{n}", realizations=realizations, chunk=realizations, duration=0.05)
                n += 1
                t0 = time.perf_counter()
                try:
                    r = await client.post("/studies", json=doc)
                except httpx.HTTPError as exc:
                    failures.append(f"submit: {type(exc).__name__} {exc}")
                    continue
                submit_ms.append(1e3 * (time.perf_counter() - t0))
                if r.status_code != 202:
                    errors[f"submit {r.status_code}"] = errors.get(f"submit {r.status_code}", 0) + 1
                    continue
                job = r.json()
                while time.monotonic() < deadline:
                    await asyncio.sleep(poll)
                    t0 = time.perf_counter()
                    try:
                        r = await client.get(f"/jobs/{job['id']}")
                    except httpx.HTTPError as exc:
                        failures.append(f"status: {type(exc).__name__} {exc}")
                        continue
                    status_ms.append(1e3 * (time.perf_counter() - t0))
                    if r.status_code != 200:
                        errors[f"status {r.status_code}"] = errors.get(f"status {r.status_code}", 0) + 1
                        continue
                    job = r.json()
                    if job["status"] in ("succeeded", "failed", "canceled"):
                        finished.append(job["status"])
                        rides[0] += job["progress"]["done"]
                        break
                if think:
                    await asyncio.sleep(max(0.0, min(think, deadline - time.monotonic())))

        t0 = time.perf_counter()
        await asyncio.gather(*(one(c) for c in range(clients)))
        wall = time.perf_counter() - t0
    return {
        "submit_ms": submit_ms,
        "status_ms": status_ms,
        "finished": finished,
        "rides": rides[0],
        "errors": errors,
        "wall": wall,
    }


async def through_queue(url: str, key: str, doc: dict, timeout: float) -> dict:
    import httpx

    async with httpx.AsyncClient(base_url=url, headers={"X-API-Key": key}, timeout=30) as client:
        r = await client.post("/studies", json=doc)
        if r.status_code != 202:
            raise SystemExit(f"POST /studies {doc['name']}: {r.status_code} {r.text}")
        job = r.json()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            job = (await client.get(f"/jobs/{job['id']}")).json()
            if job["status"] in ("succeeded", "failed", "canceled"):
                break
            await asyncio.sleep(0.2)
        runs, cursor = [], None
        while True:
            page = (
                await client.get(
                    f"/studies/{job['id']}/runs", params={"limit": 1000, **({"cursor": cursor} if cursor else {})}
                )
            ).json()
            runs += page["items"]
            if not (cursor := page["next_cursor"]):
                break
        details = [(await client.get(f"/runs/{r['id']}")).json() for r in runs]
    return {"job": job, "runs": details}


def load_part(args: tuple) -> dict:
    """One load process's share of the clients (a ProcessPoolExecutor task)."""
    return asyncio.run(load(*args))


def load_processes(url, key, model, clients, seconds, poll, realizations, processes, think=0.0) -> dict:
    """The clients spread over ``processes`` event loops. One Python loop serving 50 httpx clients
    is itself a queue: at 200 requests/s it spent over half a core on the clients and delayed their
    responses by hundreds of ms (measured: status p99 720 ms seen by the clients against 46 ms spent
    in the API), so a latency measured inside one loop is largely the load generator's own."""
    from concurrent.futures import ProcessPoolExecutor

    shares = [clients // processes + (i < clients % processes) for i in range(processes)]
    firsts = [sum(shares[:i]) for i in range(processes)]
    jobs = [(url, key, model, n, seconds, poll, realizations, f, think, clients)
            for n, f in zip(shares, firsts, strict=True) if n]  # fmt: skip
    with ProcessPoolExecutor(len(jobs)) as pool:
        parts = list(pool.map(load_part, jobs))
    return {
        "submit_ms": [x for p in parts for x in p["submit_ms"]],
        "status_ms": [x for p in parts for x in p["status_ms"]],
        "finished": [x for p in parts for x in p["finished"]],
        "rides": sum(p["rides"] for p in parts),
        "errors": {
            k: sum(p["errors"].get(k, 0) for p in parts) for k in sorted({k for p in parts for k in p["errors"]})
        },
        "wall": max(p["wall"] for p in parts),
    }


def timestamp(s: str) -> float:
    from datetime import datetime

    return datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clients", type=int, default=50)
    p.add_argument("--seconds", type=float, default=30.0, help="length of the load phase")
    p.add_argument("--client-processes", type=int, default=5, help="processes the clients are spread over")
    p.add_argument("--poll", type=float, default=0.25, help="seconds between a client's status calls")
    p.add_argument(
        "--think", type=float, default=0.0, help="seconds a client waits after its job is done (0: a saturating loop)"
    )
    p.add_argument("--load-realizations", type=int, default=2, help="rides per case of each load study (2 cases)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (queue and CLI)")
    p.add_argument(
        "--worker-nice", type=int, default=DEFAULT_NICE, help="niceness of the worker (sledyne worker --nice)"
    )
    p.add_argument("--api-workers", type=int, default=1, help="API server processes (sledyne serve --workers)")
    p.add_argument("--rides", type=int, default=6000, help="rides of the throughput study (2 cases)")
    p.add_argument(
        "--duration", type=float, default=2.001, help="ride duration of the throughput study, s (the thesis's)"
    )
    p.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help="realizations per chunk of the throughput study")
    p.add_argument(
        "--database",
        default="sqlite",
        help="the archive's metadata: sqlite (default), postgresql (a fresh schema on the local server) or a "
        "postgresql:// URL (a fresh schema in its database)",
    )
    p.add_argument("--load-only", action="store_true", help="the load phase only (no throughput study)")
    p.add_argument("--throughput-only", action="store_true", help="the throughput study only (no load phase)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.database not in ("sqlite", "postgresql") and not args.database.startswith(("postgresql", "postgres://")):
        p.error(f"--database {args.database!r}: sqlite, postgresql or a postgresql:// URL")
    if shutil.which("redis-server") is None:
        raise SystemExit("bench/api.py needs redis-server (apt-get install redis-server)")

    import httpx

    tmp = Path(tempfile.mkdtemp(prefix="sledyne-bench-api-"))
    schema = None
    if args.database != "sqlite":
        schema = PostgresSchema(LOCAL_POSTGRES if args.database == "postgresql" else args.database)
    stack = Stack(tmp, args.workers, args.api_workers, args.worker_nice, schema.url if schema else None)
    out: dict = {
        "database": "sqlite" if schema is None else "postgresql",
        "load_average": os.getloadavg(),
        "clients": args.clients,
        "workers": args.workers,
        "api_workers": args.api_workers,
        "poll_s": args.poll,
        "think_s": args.think,
        "client_processes": args.client_processes,
        "worker_nice": args.worker_nice,
        "cpus": os.cpu_count(),
    }
    try:
        asyncio.run(wait_healthy(httpx.AsyncClient(base_url=stack.url), time.monotonic() + 60))
        r = httpx.post(
            f"{stack.url}/models",
            content=DECK.read_bytes(),
            headers={"X-API-Key": stack.key, "Content-Type": "text/plain"},
        )
        model = r.json()["ref"]
        # Warm the workers (numba's cached kernels, the model's modes) before anything is timed.
        asyncio.run(
            through_queue(
                stack.url, stack.key, study(model, "warmup", realizations=4 * args.workers, chunk=2, duration=0.05), 120
            )
        )
        if args.throughput_only:
            return throughput(args, stack, model, tmp, out)

        api_cpu_before = process_tree_cpu_s(stack.procs[1].pid)
        result = load_processes(stack.url, stack.key, model, args.clients, args.seconds, args.poll,
                                args.load_realizations, args.client_processes, args.think)  # fmt: skip
        api_cpu = process_tree_cpu_s(stack.procs[1].pid) - api_cpu_before
        s, st = result["submit_ms"], result["status_ms"]
        out["load"] = {
            "seconds": result["wall"],
            "submit": {
                "calls": len(s),
                "per_s": len(s) / result["wall"],
                "p50_ms": percentile(s, 50),
                "p99_ms": percentile(s, 99),
            },
            "status": {
                "calls": len(st),
                "per_s": len(st) / result["wall"],
                "p50_ms": percentile(st, 50),
                "p99_ms": percentile(st, 99),
            },
            "jobs_finished": len(result["finished"]),
            "jobs_succeeded": result["finished"].count("succeeded"),
            "rides_done": result["rides"],
            "errors": result["errors"],
            # The API processes' CPU over the load phase per call answered: its cost, apart from waiting.
            "api_cpu_s": api_cpu,
            "api_cpu_ms_per_call": 1e3 * api_cpu / max(1, len(s) + len(st)),
        }
        out["load_average_after"] = os.getloadavg()
        if args.load_only:
            return report(args, out)

        return throughput(args, stack, model, tmp, out)
    finally:
        stack.stop()
        if schema is not None:
            schema.drop()
        if os.environ.get("SLEDYNE_BENCH_KEEP"):
            print(f"logs kept in {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def throughput(args, stack, model: str, tmp: Path, out: dict) -> int:
    """One ensemble study through the API and the workers, the same through ``sledyne study``, and the
    kernel's own rides/s (``bench/ride.py``'s figure) in this process before and after them."""
    kernel = [kernel_rides_per_s()]
    rides_per_case = args.rides // 2
    doc = study(model, "throughput", realizations=rides_per_case, chunk=args.chunk, duration=args.duration)
    q = asyncio.run(through_queue(stack.url, stack.key, doc, 1800))
    job = q["job"]
    queue_wall = timestamp(job["finished_at"]) - timestamp(job["created_at"])
    solver_s = sum(r["summary"]["seconds"] for r in q["runs"] if r.get("summary"))
    out["queue"] = {
        "rides": job["progress"]["done"],
        "runs": len(q["runs"]),
        "wall_s": queue_wall,
        "rides_per_s": job["progress"]["done"] / queue_wall,
        "solver_share": solver_s / (queue_wall * args.workers),
    }

    spec = tmp / "throughput.yaml"
    cli_doc = dict(doc, base=dict(doc["base"], model=str(DECK)))
    spec.write_text(yaml.safe_dump(cli_doc))
    t0 = time.perf_counter()
    cli = subprocess.run([sys.executable, "-m", "cli", "study", str(spec), "--out", str(tmp / "cli"), "--workers", str(args.workers),
                          "--json", "--quiet"], capture_output=True, text=True, cwd=ROOT, env=stack.env | {"SLEDYNE_DATA_DIR": str(tmp / "cli")})  # fmt: skip
    if cli.returncode != 0:
        raise SystemExit(cli.stderr)
    cli_out = json.loads(cli.stdout)
    from archive.settings import ArchiveSettings
    from archive.store import Archive

    with Archive.open(ArchiveSettings(data_dir=tmp / "cli")) as archive:
        runs = archive.study_runs(cli_out["study"])
        cli_solver = sum(m.run.summary["seconds"] for m in runs)
    out["cli"] = {
        "rides": args.rides,
        "runs": len(runs),
        "wall_s": cli_out["elapsed_s"],
        "rides_per_s": args.rides / cli_out["elapsed_s"],
        "solver_share": cli_solver / (cli_out["elapsed_s"] * args.workers),
        "process_s": time.perf_counter() - t0,
    }
    kernel.append(kernel_rides_per_s())
    out["kernel_rides_per_s"], out["kernel_rides_per_s_before_after"] = max(kernel), kernel
    for name in ("queue", "cli"):
        out[name]["over_kernel"] = out[name]["rides_per_s"] / max(kernel)
        out[name]["over_kernel_mean"] = out[name]["rides_per_s"] / (sum(kernel) / len(kernel))
    return report(args, out)


def report(args, out: dict) -> int:
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    ld = out.get("load")
    if ld is None:
        print(
            f"{args.workers} worker process(es), {out['cpus']} CPUs, {out['database']}; load average {out['load_average'][0]:.2f} before"
        )
    else:
        report_load(args, out, ld)
    if "queue" not in out:
        return 0
    for name in ("queue", "cli"):
        r = out[name]
        print(
            f"{name + ':':<7} {r['rides']} rides in {r['runs']} chunks, {r['wall_s']:.2f} s, {r['rides_per_s']:,.0f} rides/s "
            f"({r['over_kernel']:.2f} of the kernel, {r['over_kernel_mean']:.2f} of its mean), solver "
            f"{100 * r['solver_share']:.0f} % of worker time"
        )
    print(f"queue / CLI rides/s: {out['queue']['rides_per_s'] / out['cli']['rides_per_s']:.2f}; kernel (bench/ride.py's "
          f"ensemble, this process, before / after): {' / '.join(f'{k:,.0f}' for k in out['kernel_rides_per_s_before_after'])} "
          "rides/s (targets: queue 0.8, CLI 0.85 of the better)")  # fmt: skip
    return 0


def report_load(args, out: dict, ld: dict) -> None:
    print(
        f"load: {args.clients} clients ({args.client_processes} processes) polling every {args.poll:g} s, thinking "
        f"{args.think:g} s between studies, for "
        f"{ld['seconds']:.1f} s; {args.api_workers} API and {args.workers} worker process(es) (nice {args.worker_nice}), "
        f"{out['cpus']} CPUs, {out['database']}; load average {out['load_average'][0]:.2f} before, "
        f"{out['load_average_after'][0]:.2f} after"
    )
    for name in ("submit", "status"):
        c = ld[name]
        print(
            f"  {name:<7} {c['calls']:>6} calls  {c['per_s']:>7.1f}/s  p50 {c['p50_ms']:>7.1f} ms  p99 {c['p99_ms']:>7.1f} ms"
        )
    print(
        f"  API CPU {ld['api_cpu_s']:.1f} s over the load phase, {ld['api_cpu_ms_per_call']:.1f} ms a call (submit and status)"
    )
    print(
        f"  jobs finished {ld['jobs_finished']} ({ld['jobs_succeeded']} succeeded), {ld['rides_done']} rides, errors: {ld['errors'] or 'none'}"
    )


if __name__ == "__main__":
    sys.exit(main())
