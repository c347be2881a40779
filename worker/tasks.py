"""The Celery tasks, how studies are dispatched to them, and how lost work is recovered.

The database is the queue of record; Celery messages only wake workers up. A study is dispatched as
a few ``sledyne.work_on_study`` messages (up to ``study_parallelism``), each of which claims queued
runs one by one from the archive (``claim_fair``: a conditional update, so no run is ever worked
twice at once) and executes them with the same task body the CLI runs (``archive.execute``). A
message claims from every live study, not only its own: at each claim the owners with queued work
are served in turn (``archive.fairness``), so a second owner's study starts at the next claim of any
busy worker, within one chunk's time, instead of behind every message of the first owner's study.
One message carries as many chunks as it can do within its time budget, so the queue's per-message
cost is paid once per budget, not once per chunk (a thesis ride takes tens of milliseconds, about
what one message round trip and its bookkeeping cost). When a budget runs out while its own study
still has queued runs, the task publishes its successor and returns, which keeps every task far
below the broker's visibility timeout; a study with queued runs therefore always has a message of
its own waiting or running (or the recovery pass gives it one).

The task that sees a study finish — its own or one whose runs it computed — publishes
``sledyne.reduce_study`` (per-realization Parquet, statistics, the printed tables). Task ids are
uuid5 of the study's content hash and id and the message's place (slot and generation, or the reduce
step), so a message published twice is recognisably the same task, and executing it twice does no
harm: claiming is conditional, results are content-addressed, a succeeded run is never overwritten. Task names, ids and publishing are
``archive.queue``'s, shared with the API that submits.

Recovery (``recover``, run every ``recovery_interval_s`` by one worker of the cluster at a time):

* runs whose heartbeat went stale (their worker was SIGKILLed, its machine lost) are queued again,
  or failed for good after ``max_attempts`` (``Archive.reap_stale``);
* a live study with queued runs gets fresh messages when runs were reaped, or when none of its runs
  is running and the broker's queue is empty although the database still has queued work — its
  messages were lost (a Redis restart without persistence, a publish that failed while Redis was
  down). Running tasks need no message: they claim from the database until the study is drained.
"""

from __future__ import annotations

import gc
import logging
import os
import threading
import time
from dataclasses import dataclass

from celery import signals

from archive.execute import work_fairly, worker_name
from archive.fairness import Turns
from archive.queue import (
    FINISHED,
    LIVE,
    REDUCE_STUDY,
    WORK_ON_STUDY,
    publish,
    publish_reduce,
    publish_work,
    queue_length,
    settings_of,
    study_task_id,
)
from archive.records import StudyRecord
from archive.reduce import reduce
from archive.settings import QueueSettings
from archive.store import Archive, NotFoundError
from solver.study.ensemble import preload
from worker.celery_app import app

log = logging.getLogger(__name__)

RECOVERY_LOCK = "sledyne:recovery-lock"


# --- the tasks ------------------------------------------------------------------------------------

_ARCHIVES: dict[int, Archive] = {}


def process_archive(settings: QueueSettings) -> Archive:
    """One archive per process (a forked pool child opens its own connections)."""
    archive = _ARCHIVES.get(os.getpid())
    if archive is None:
        archive = _ARCHIVES[os.getpid()] = Archive.open(settings)
    return archive


_TURNS: dict[int, Turns] = {}


def process_turns() -> Turns:
    """Which owners this process served last (``archive.fairness``): one record per process."""
    return _TURNS.setdefault(os.getpid(), Turns())


@app.task(name=WORK_ON_STUDY, bind=True)
def work_on_study(self, study_id: int, slot: int = 0, generation: int = 0) -> int:
    """Claim and execute queued runs for up to ``task_budget_s`` — the study's and every other live
    study's, the owners served in turn (``archive.fairness``); returns runs executed."""
    settings = settings_of(self.app)
    archive = process_archive(settings)
    try:
        study = archive.get_study(study_id)
    except NotFoundError:
        return 0
    executed: list[int] = []
    if study.status in LIVE:
        deadline = time.monotonic() + settings.task_budget_s
        executed = work_fairly(
            archive,
            process_turns(),
            worker=worker_name(),
            threads=settings.solver_threads,
            heartbeat_s=settings.heartbeat_s,
            until=deadline,
        )
        if time.monotonic() >= deadline and archive.study_progress(study_id)["queued"]:
            # Hand over: a fresh message for the rest, behind whatever else is waiting.
            publish(
                self.app,
                WORK_ON_STUDY,
                (study_id, slot, generation + 1),
                study_task_id(study, "continue", slot, generation + 1),
            )
    reduce_finished(self.app, archive, {study_id, *archive.run_studies(executed)})
    return len(executed)


def reduce_finished(celery, archive: Archive, study_ids: set[int]) -> None:
    """Publish the reduce step of each of these studies that has finished (a work message computes
    other studies' runs too, and whoever sees a study finish publishes its reduce step)."""
    for study_id in sorted(study_ids):
        try:
            study = archive.get_study(study_id)
        except NotFoundError:  # deleted meanwhile
            continue
        if study.status in FINISHED:
            publish_reduce(celery, study)


@app.task(name=REDUCE_STUDY, bind=True)
def reduce_study(self, study_id: int) -> bool:
    """The study's reduce step (archive.reduce): tables, statistics, per-realization Parquet."""
    archive = process_archive(settings_of(self.app))
    try:
        study = archive.get_study(study_id)
    except NotFoundError:
        return False
    if study.status not in FINISHED:
        return False
    reduce(archive, study_id)
    return True


# --- recovery -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Recovery:
    requeued: tuple[int, ...]  # runs reaped and queued again
    failed: tuple[int, ...]  # runs failed for good (attempts exhausted)
    redispatched: tuple[int, ...]  # studies that got fresh messages


def live_studies(archive: Archive) -> list[StudyRecord]:
    out = []
    for status in LIVE:
        cursor = None
        while True:
            page = archive.list_studies(status=status, cursor=cursor, limit=500)
            out += page.items
            if page.next_cursor is None:
                break
            cursor = page.next_cursor
    return out


def recover(celery, archive: Archive) -> Recovery:
    """Reap stale runs and give studies whose messages were lost new ones (see the module docstring)."""
    settings = settings_of(celery)
    live = live_studies(archive)
    reaped = archive.reap_stale(settings.stale_after_s, settings.max_attempts)
    waiting = queue_length(settings)
    stamp = time.time_ns()  # each pass's messages are new tasks, not repeats of an earlier pass
    redispatched = []
    for before in live:
        study = archive.get_study(before.id)
        if study.status in FINISHED:  # closed by a run failed for good: it still gets its reduce step
            publish_reduce(celery, study)
            continue
        progress = archive.study_progress(study.id)
        queued = progress["queued"] if study.status in LIVE else 0
        # Its messages are lost when runs were reaped (the dead worker's message may not come back
        # before the visibility timeout), or when nothing works on it and nothing waits in the queue.
        if queued and (reaped.requeued or (progress["running"] == 0 and waiting == 0)):
            publish_work(celery, study, queued, lambda slot: ("recover", stamp, slot))
            redispatched.append(study.id)
    return Recovery(reaped.requeued, reaped.failed, tuple(redispatched))


class RecoveryLoop(threading.Thread):
    """Runs a recovery pass every ``recovery_interval_s`` in a worker's main process: ``recover``
    (studies) here, ``worker.inference.recover_jobs`` (calibration and update jobs) there. Every
    worker runs one of each; a Redis lock per pass lets one worker act per interval (the rest would
    only repeat the same conditional updates). ``recover_pass(celery, archive)`` returns what it did,
    falsy when nothing; that is logged under ``label``."""

    def __init__(self, celery, recover_pass=None, *, lock: str = RECOVERY_LOCK, label: str = "recovery"):
        super().__init__(name=f"sledyne-{label.replace(' ', '-')}", daemon=True)
        self.celery, self.lock, self.label = celery, lock, label
        self.recover_pass = recover_pass or _study_recovery
        self.stopping = threading.Event()

    def run(self) -> None:
        import redis

        settings = settings_of(self.celery)
        archive = Archive.open(settings)
        interval = settings.recovery_interval_s
        try:
            while not self.stopping.wait(interval):
                try:
                    client = redis.Redis.from_url(settings.broker_url, socket_timeout=2, socket_connect_timeout=2)
                    if not client.set(self.lock, worker_name(), nx=True, px=max(1, int(interval * 900))):
                        continue
                    done = self.recover_pass(self.celery, archive)
                    if done:
                        log.warning("%s: %s", self.label, done)
                except redis.RedisError as exc:
                    log.warning("%s skipped, broker unreachable: %s", self.label, exc)
                except Exception:
                    log.exception("%s pass failed", self.label)
        finally:
            archive.close()


def _study_recovery(celery, archive: Archive) -> Recovery | None:
    """``recover``, None when it did nothing (nothing to log)."""
    result = recover(celery, archive)
    return result if result.requeued or result.failed or result.redispatched else None


_LOOP: RecoveryLoop | None = None


@signals.worker_init.connect
def _preload_before_forking(**_):
    """In the worker's main process, before it forks its pool: what every chunk loads (``preload``),
    then ``gc.freeze``, so the pool processes start with it and none of their collections walks it
    (a full collection over numba's registries took 0.1-0.15 s: docs/design.md §8)."""
    preload()
    gc.freeze()


@signals.worker_ready.connect
def _start_recovery(sender=None, **_):
    global _LOOP
    _LOOP = RecoveryLoop(sender.app if sender is not None else app)
    _LOOP.start()


@signals.worker_shutdown.connect
def _stop_recovery(**_):
    if _LOOP is not None:
        _LOOP.stopping.set()
