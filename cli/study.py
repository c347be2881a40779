"""``sledyne study SPEC``: run a study on this machine, in worker processes, into an archive.

The study is submitted to the archive at ``--out`` (idempotent: the same spec is the same study,
so an interrupted run resumes where it stopped), worker processes execute its chunks (the same task
body the Celery workers run), a progress line follows them, and the reduce step writes the
per-realization Parquet table and prints the summary tables.

Why forked processes: they are forked once the warm-up is done, so each starts with the modules,
numba's registries and kernels, the model and its modes already loaded (spawned worker processes
each paid about a second for those before their first ride), and they share no GIL. Worker threads
of one process, which rode the kernel in parallel too, waited on each other's Python between
kernel calls: alternated on the thesis ensemble, forked processes reached 0.83 of the kernel, threads
0.68 (docs/design.md §8, "Where a study's time goes"). Where ``fork`` is not the platform's safe
default (anything but Linux) the workers are threads of this process.

``sledyne study delete ID`` deletes a finished or canceled study from the archive at ``--out``
with the retention of ``DELETE /api/v1/studies/{id}`` (``Archive.delete_study``, docs/service.md):
its cases, tables and the runs no other study shares go, and the files nothing names any more are
removed at once. It refuses a queued or running study unless ``--cancel`` cancels it first. Run on
the archive's machine, it is the archive's administrator: it may delete any owner's study. (A spec
file named ``delete`` is given as ``./delete``.)
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import time
from pathlib import Path

from cli.common import print_json
from cli.main import UserError

DEFAULT_DATA_DIR = "./sledyne-data"


def register(sub) -> None:
    p = sub.add_parser(
        "study",
        help="run a parametric / Monte Carlo study into the result archive (or: study delete ID)",
        usage="sledyne study SPEC [options]\n       sledyne study delete ID [--cancel] [--out DIR]",
    )
    p.add_argument("spec", help="study spec (YAML/JSON; schema: sledyne schema study), or 'delete'")
    p.add_argument("study_id", nargs="?", metavar="ID", help="with 'delete': the study to delete")
    p.add_argument("--cancel", action="store_true", help="with 'delete': cancel a queued or running study first")
    p.add_argument(
        "--out", default=None, help=f"archive directory (default: SLEDYNE_DATA_DIR, else {DEFAULT_DATA_DIR})"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes, forked from this one (threads of it off Linux); default: the CPU count; 0 = this "
        "process alone",
    )
    p.add_argument("--json", action="store_true", help="print the tables as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(run=run)


def archive_dir(given: str | None) -> str:
    """The archive directory a command works on: ``--out`` if given, else SLEDYNE_DATA_DIR (the
    archive the service's commands use), else ./sledyne-data."""
    return given or os.environ.get("SLEDYNE_DATA_DIR") or DEFAULT_DATA_DIR


def open_archive(out: str):
    from archive.settings import ArchiveSettings
    from archive.store import Archive

    return Archive.open(ArchiveSettings(data_dir=Path(out)))


def load_study_spec(path: Path):
    import yaml
    from pydantic import ValidationError

    from solver.study.spec import StudySpec

    if not path.is_file():
        raise UserError(f"no such file: {path}")
    text = path.read_text()
    try:
        return StudySpec.model_validate(yaml.safe_load(text)), text
    except ValidationError as exc:
        e = exc.errors()[0]
        where = ".".join(str(x) for x in e["loc"])
        raise UserError(f"{path}: {where}: {e['msg']} ({len(exc.errors())} problem(s))") from None
    except yaml.YAMLError as exc:
        raise UserError(f"{path}: not YAML/JSON: {exc}") from None


# Forked worker processes where fork is the platform's own safe choice; threads of this process elsewhere.
FORK_WORKERS = sys.platform.startswith("linux")


def _follow(workers: list, poll) -> None:
    """Call ``poll()`` every quarter second until every worker (a thread or a process) has ended."""
    while any(w.is_alive() for w in workers):
        poll()
        for w in workers:
            w.join(0.25 / len(workers))


def _work_in_threads(archive, study_id: int, workers: int, poll) -> None:
    """Execute the study's runs in ``workers`` threads (each rides with one kernel thread, a lone
    worker with all cores), calling ``poll()`` every quarter second until they are done; a thread's
    error is raised here."""
    import threading

    from archive.execute import work, worker_name

    errors: list[BaseException] = []

    def body(name: str) -> None:
        try:
            work(archive, study_id=study_id, worker=name, threads=1 if workers > 1 else None)
        except BaseException as exc:  # raised in the main thread below, not lost with the thread
            errors.append(exc)

    # Distinct names (host:pid.i): a run's heartbeat and result are accepted from its own claimant only.
    threads = [threading.Thread(target=body, args=(f"{worker_name()}.{i}",), daemon=True) for i in range(workers)]
    for t in threads:
        t.start()
    _follow(threads, poll)
    if errors:
        raise errors[0]


def _work_in_processes(archive, study_id: int, workers: int, poll, warm_up) -> None:
    """Execute the study's runs in ``workers`` processes forked from this one once its warm-up is
    done, calling ``poll()`` every quarter second until they are done; a process that fails is
    reported here with its exit status. Each inherits the loaded modules, numba's registries and
    kernels, the model and its modes, and rides with one kernel thread; the archive opens
    connections of its own in each (``Archive._check_process``)."""
    import multiprocessing

    warm_up.join()
    context = multiprocessing.get_context("fork")
    parent = os.getpid()
    procs = [context.Process(target=_worker_process, args=(archive, study_id, parent), daemon=True)
             for _ in range(workers)]  # fmt: skip
    for p in procs:
        p.start()
    _follow(procs, poll)
    failed = [p for p in procs if p.exitcode != 0]
    if failed:
        codes = ", ".join(str(p.exitcode) for p in failed)
        raise UserError(f"{len(failed)} of {workers} worker processes failed (exit status {codes}); see above")


def _worker_process(archive, study_id: int, parent: int) -> None:
    """A forked worker (named host:pid, its own pid): the runs it can claim. It is killed with the
    process that forked it (Linux's PR_SET_PDEATHSIG) rather than left working alone; its claimed
    run is then requeued by the next ``sledyne study`` of the spec (``_requeue_dead_local_runs``)."""
    import ctypes
    import signal

    from archive.execute import work

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before that took effect
        os._exit(1)
    work(archive, study_id=study_id, threads=1)


def _requeue_dead_local_runs(archive, study_id: int) -> int:
    """Runs left 'running' by a runner that died on this machine go back to the queue."""
    import socket

    from archive.records import RunStatus

    host = socket.gethostname()
    running = [m.run for m in archive.study_runs(study_id, status=RunStatus.RUNNING)]
    dead = []
    for run in running:
        name, _, pid = (run.worker or "").rpartition(":")
        pid = pid.partition(".")[0]  # host:pid.thread
        if name == host and pid.isdigit() and not pid_alive(int(pid)):
            dead.append(run)
    if dead and len(dead) == len(running):
        return len(archive.reap_stale(0.0, max_attempts=5).requeued)
    return 0


def pid_alive(pid: int) -> bool:
    """Whether a process of this pid exists (one of another user counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _progress(archive, study_id: int, t0: float, total: int, quiet: bool, final: bool = False) -> tuple[int, int]:
    """Rides done and runs failed (one counting read, as a status poll makes); a progress line on a
    terminal (and once at the end elsewhere)."""
    from archive.records import RunStatus

    state = archive.study_state(study_id, ())
    done, failed = state.done, state.counts[RunStatus.FAILED.value]
    if not quiet and (final or sys.stderr.isatty()):
        rate = done / max(time.perf_counter() - t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * done / max(total, 1))
        chunks, runs = state.counts[RunStatus.SUCCEEDED.value], sum(state.counts.values())
        sys.stderr.write(
            f"{'' if final and not sys.stderr.isatty() else chr(13)}[{bar:<30}] {chunks}/{runs} chunks, {done}/{total} rides, {rate:,.0f} rides/s, "
            f"{'ETA ' + format(eta, '.0f') + ' s' if eta != float('inf') else ''}   "
        )
        sys.stderr.flush()
    return done, failed


def run(args) -> int:
    args.out = archive_dir(args.out)
    if args.spec == DELETE:
        return delete(args)
    if args.study_id is not None:
        raise UserError(f"sledyne study takes one spec file; to delete a study: sledyne study {DELETE} ID")
    return run_study(args)


DELETE = "delete"


def delete(args) -> int:
    """Delete one study with the API's retention rule; exit 2 for an unknown or a live study."""
    from archive.records import StudyStatus
    from archive.store import NotFoundError, StudyLiveError

    if args.study_id is None or not args.study_id.isdigit():
        raise UserError(f"sledyne study {DELETE} ID: give the study's id (a number), not {args.study_id!r}")
    study_id = int(args.study_id)
    if not Path(args.out).is_dir():
        raise UserError(f"no archive at {args.out} (--out names the archive directory)")
    archive = open_archive(args.out)
    try:
        try:
            study = archive.get_study(study_id)
            if args.cancel and study.status in (StudyStatus.QUEUED, StudyStatus.RUNNING):
                archive.cancel_study(study_id)
            archive.delete_study(study_id)
        except NotFoundError:
            raise UserError(f"no study {study_id} in the archive at {args.out}") from None
        except StudyLiveError:
            raise UserError(
                f"study {study_id} is {study.status.value}: cancel it first (--cancel, or POST /api/v1/jobs/{study_id}/cancel)"
            ) from None
    finally:
        archive.close()
    print(
        f"deleted study {study_id} '{study.title or ''}' ({study.status.value}); its unshared runs and files are gone"
    )
    return 0


def _start_warm_up(spec, base_dir: Path):
    """Ride two realizations of the study's first case in a thread while the study is submitted:
    the model is read and its modes solved (``solver.fe.model_cache``, shared with the workers, who
    read the archive's copy of the same bytes), numba starts and the kernels load from its cache.
    Workers that start before it is done wait for the same model instead of reading it again.

    The garbage collector is off from here until the warm-up is done, and then what exists is frozen:
    the modules, numba's registries, the model and its modes live as long as the process, and a full
    collection walking them took 0.1-0.15 s holding the GIL, which stopped every worker thread
    (docs/design.md §8, "Where a study's time goes")."""
    import threading

    def warm() -> None:
        from solver.study.ensemble import run_chunk
        from solver.study.spec import Chunk, plan

        try:
            case = plan(spec).cases[0]
            count = min(2, spec.realizations)  # the lane width the study's chunks ride: 1 alone, 16 for more
            run_chunk(case.document, Chunk(case.index, 0, count, 0), 0, base_dir=base_dir, threads=1)
        except Exception:  # the workers meet the same error on the real chunk, and report it there
            return
        finally:
            gc.freeze()
            gc.enable()

    gc.disable()
    thread = threading.Thread(target=warm, name="warm-up", daemon=True)
    thread.start()
    return thread


def run_study(args) -> int:
    from archive.submission import StudyInputError, submit

    spec_path = Path(args.spec)
    spec, text = load_study_spec(spec_path)
    warm_up = _start_warm_up(spec, spec_path.resolve().parent)
    archive = open_archive(args.out)
    try:
        try:
            study, plan = submit(archive, spec, text, base_dir=spec_path.resolve().parent)
        except (StudyInputError, ValueError) as exc:
            raise UserError(str(exc)) from None
        _requeue_dead_local_runs(archive, study.id)
        total = plan.n_rides
        workers = (os.cpu_count() or 1) if args.workers is None else args.workers
        workers = min(workers, len(plan.chunks)) if workers else 0
        t0 = time.perf_counter()
        if workers == 0:
            from archive.execute import work

            work(archive, study_id=study.id)
        else:
            poll = lambda: _progress(archive, study.id, t0, total, args.quiet)  # noqa: E731
            if FORK_WORKERS and workers > 1:
                _work_in_processes(archive, study.id, workers, poll, warm_up)
            else:  # one worker is this process, with every core for its kernel
                _work_in_threads(archive, study.id, workers, poll)
        done, failed = _progress(archive, study.id, t0, total, args.quiet, final=True)
        elapsed = time.perf_counter() - t0
        if not args.quiet:
            sys.stderr.write("\n")
        return report(archive, study.id, as_json=args.json, elapsed=elapsed, rides_run=done, failed_runs=failed)
    finally:
        warm_up.join()  # long done by now; not left running into the interpreter's exit
        archive.close()


def report(
    archive, study_id: int, *, as_json: bool, elapsed: float | None = None, rides_run=None, failed_runs=0
) -> int:
    from archive.reduce import reduce
    from solver.study.tables import CaseData, summary_tables, tables_document

    results, parquet = reduce(archive, study_id)
    cases = [CaseData(c.index, c.parameters, c.arrays) for c in results.cases]
    if as_json:
        doc = tables_document(cases, results.slippers, results.dof_names, results.units)
        doc.update(
            study=results.study.id,
            name=results.spec.name,
            entropy=results.entropy,
            parquet=str(parquet) if parquet else None,
        )
        if elapsed is not None:
            doc["elapsed_s"] = elapsed
        print_json(doc)
        return 0 if failed_runs == 0 else 1
    out = sys.stdout
    n_real = results.spec.realizations
    out.write(
        f"study {results.study.id} '{results.spec.name}': {len(cases)} cases × {n_real} realization(s), "
        f"seed entropy {results.entropy}, units {results.units}\n"
    )
    if elapsed is not None and rides_run:
        out.write(f"{rides_run} rides in {elapsed:.2f} s ({rides_run / elapsed:,.0f} rides/s)\n")
    out.write(
        "\n" + summary_tables(cases, results.slippers, results.dof_names, results.units, results.spec.tables) + "\n"
    )
    for c in results.cases:
        for f in c.failed_runs:
            out.write(f"FAILED case {c.index} realizations from {f['realization']}: {f['error']}\n")
    if parquet:
        out.write(f"per-realization table: {parquet}\n")
    return 0 if failed_runs == 0 else 1
