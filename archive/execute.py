"""The task body: execute one archived run (a chunk of realizations of one study case).

A run's inputs (stored verbatim in the archive, and its identity) are two JSON documents:
``ride`` — the case's ride spec with the model named by content hash (``archive:<hash>``), so a
worker on any machine reads the model from the shared archive, not from a path; ``chunk`` — the
case index, first realization, count and spawn offset; the seed (entropy) is on the run itself.

It needs the archive and the solver and nothing of a queue, which is why it lives here: the CLI's
worker threads (``sledyne study``) and the viewer's background runner (``sledyne view --data``)
call the ``work`` loop (one study's runs), the Celery tasks (``worker.tasks``) the same loop as
``work_fairly`` (every study's runs, the owners served in turn: ``archive.fairness``).

While the solver computes, a heartbeat thread tells the archive every ``heartbeat_s`` that this
worker is alive (the ride kernel releases the GIL, so the thread runs beside it). That keeps a long
chunk from being reaped as stale, and lets a reaper tell a dead worker from a busy one.
"""

from __future__ import annotations

import functools
import logging
import os
import socket
import threading
import time
import traceback
from collections.abc import Iterator

from archive.fairness import Turns
from archive.inputs import run_inputs
from archive.materialize import ride_document
from archive.store import Archive, NotFoundError
from solver.rail.profile import HeightsBuffer
from solver.study.ensemble import run_chunk
from solver.study.spec import Chunk

log = logging.getLogger(__name__)


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class Heartbeat:
    """Beats for a run in a background thread while the solver computes; ``alive`` turns False when
    the archive says stop (the run was canceled, reaped or taken over)."""

    def __init__(self, archive: Archive, run_id: int, worker: str, interval_s: float):
        self.archive, self.run_id, self.worker, self.interval_s = archive, run_id, worker, interval_s
        self.alive = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"heartbeat-{run_id}", daemon=True)

    def _beat(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                self.alive = self.archive.heartbeat(self.run_id, self.worker) and self.alive
            except Exception:  # a database hiccup: the next beat tries again; staleness is the judge
                continue
            if not self.alive:
                return

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def execute(
    archive: Archive,
    run_id: int,
    worker: str,
    *,
    threads: int | None = None,
    heartbeat_s: float = 5.0,
    heights_buffer: HeightsBuffer | None = None,
) -> bool:
    """Run a claimed run to completion (or failure). True if it succeeded. ``heights_buffer``: the
    memory its rails are built in, the same for every run one worker loop executes."""
    try:
        run = archive.get_run(run_id)
    except NotFoundError:  # deleted with its canceled study since it was claimed
        return False
    try:
        inputs = run_inputs(run.inputs)
        chunk = Chunk(**inputs["chunk"])
        with Heartbeat(archive, run_id, worker, heartbeat_s) as beat:
            result = run_chunk(ride_document(archive, inputs["ride"]), chunk, int(run.seed_entropy), threads=threads,
                               heights_buffer=heights_buffer)  # fmt: skip
        if not beat.alive or not archive.heartbeat(run_id, worker):
            return False  # canceled (or taken over) while we computed: our result is not wanted
        archive.complete_run(
            run_id,
            summary=result.summary(),
            arrays=result.arrays,
            provenance={
                "arrays": result.meanings,
                "notes": result.notes,
                "seeds": {"first": result.seeds[0], "count": chunk.count},
            },
        )
        return True
    except Exception as exc:  # a bad run must be marked failed with why, never lost
        # The traceback goes to the worker's log as well as to the run (where only its owners see it).
        log.error("run %s failed: %s: %s", run_id, type(exc).__name__, exc, exc_info=True)
        error = {"type": type(exc).__name__, "message": str(exc), "traceback": traceback.format_exc(limit=8)}
        try:
            archive.fail_run(run_id, error)
        except NotFoundError:  # the run was deleted with its (canceled) study meanwhile: nobody wants it
            log.info("run %s was deleted while it was computed", run_id)
        return False


def work(
    archive: Archive,
    *,
    study_id: int | None = None,
    worker: str | None = None,
    threads: int | None = None,
    heartbeat_s: float = 5.0,
    until: float | None = None,
) -> int:
    """Claim and execute queued runs until none is left (or the ``time.monotonic()`` deadline
    ``until`` has passed); returns how many this worker completed."""
    worker = worker or worker_name()
    claim = functools.partial(archive.claim_next, worker, study_id=study_id)
    return sum(ok for _, ok in _claim_and_execute(archive, claim, worker, threads, heartbeat_s, until))


def work_fairly(
    archive: Archive,
    turns: Turns,
    *,
    worker: str | None = None,
    threads: int | None = None,
    heartbeat_s: float = 5.0,
    until: float | None = None,
) -> list[int]:
    """Like ``work``, but claiming from every live study, the owners served in turn
    (``Archive.claim_fair``, ``archive.fairness``); returns the ids of the runs it executed, succeeded
    or not (their studies may have finished)."""
    worker = worker or worker_name()
    claim = functools.partial(archive.claim_fair, worker, turns)
    return [run_id for run_id, _ in _claim_and_execute(archive, claim, worker, threads, heartbeat_s, until)]


def _claim_and_execute(archive, claim, worker, threads, heartbeat_s, until) -> Iterator[tuple[int, bool]]:
    """(run id, succeeded) of each run ``claim()`` hands out, executed, until it hands out None or
    the deadline has passed."""
    heights = HeightsBuffer()  # one run at a time here, so each builds its rails where the last did
    while until is None or time.monotonic() < until:
        run = claim()
        if run is None:
            return
        yield run.id, execute(archive, run.id, worker, threads=threads, heartbeat_s=heartbeat_s, heights_buffer=heights)
