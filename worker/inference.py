"""The Celery task that computes calibration and model-update jobs, and their recovery.

``sledyne.run_inference(job_id)`` claims the job (a conditional update: a redelivered message finds
it running or done and returns) and executes it (``archive.inference_run``: the library call the CLI
makes, a heartbeat with its progress). Messages only wake workers up; the database holds the job.

Fault tolerance as for studies (``worker.tasks``): ``task_acks_late`` + ``task_reject_on_worker_lost``,
and a recovery pass every ``recovery_interval_s`` (one worker of the cluster at a time, by a Redis
lock of its own) that

* queues again the running jobs whose heartbeat went stale (their worker was SIGKILLed, its machine
  lost) and publishes them afresh, or fails them for good after ``max_attempts`` (``worker lost``);
* publishes the queued jobs when nothing waits in the broker's queue (their messages were lost: a
  Redis restart without persistence, a publish while Redis was down).

A job lost with its worker is computed again from the start by another; the same document gives
the same report (both computations are deterministic).
"""

from __future__ import annotations

import logging
import time

from celery import signals

from archive.execute import worker_name
from archive.inference import RUN_INFERENCE, InferenceJobs, JobStatus, dispatch
from archive.inference_run import execute_job
from archive.queue import queue_length, settings_of
from archive.store import Archive, NotFoundError
from worker.celery_app import app
from worker.tasks import RecoveryLoop, process_archive

log = logging.getLogger(__name__)

RECOVERY_LOCK = "sledyne:inference-recovery-lock"


@app.task(name=RUN_INFERENCE, bind=True)
def run_inference(self, job_id: int) -> bool:
    """Claim and compute one calibration or update job; True when this task stored its report."""
    settings = settings_of(self.app)
    archive = process_archive(settings)
    jobs = InferenceJobs(archive)
    worker = worker_name()
    try:
        if jobs.claim(job_id, worker) is None:
            return False  # not queued: done, canceled, or another worker has it
    except NotFoundError:
        return False
    return execute_job(archive, job_id, worker, threads=settings.solver_threads, heartbeat_s=settings.heartbeat_s)


def recover_jobs(celery, archive: Archive) -> tuple[list[int], list[int], list[int]]:
    """Reap stale jobs and publish those whose messages are lost: (requeued, failed, published)."""
    settings = settings_of(celery)
    jobs = InferenceJobs(archive)
    requeued, failed = jobs.reap_stale(settings.stale_after_s, settings.max_attempts)
    waiting = queue_length(settings)
    stamp = f"recover-{time.time_ns()}"
    published = []
    for job_id in jobs.ids([JobStatus.QUEUED]):
        # Reaped jobs need a message; other queued ones only when none waits (their messages were lost).
        if (job_id in requeued or waiting == 0) and dispatch(celery, jobs.get(job_id), stamp):
            published.append(job_id)
    return requeued, failed, published


def _job_recovery(celery, archive: Archive) -> str | None:
    """``recover_jobs`` as ``RecoveryLoop`` runs it: what it did, None when nothing."""
    requeued, failed, published = recover_jobs(celery, archive)
    if requeued or failed or published:
        return f"requeued {requeued}, failed {failed}, published {published}"
    return None


_LOOP: RecoveryLoop | None = None


@signals.worker_ready.connect
def _start_recovery(sender=None, **_):
    global _LOOP
    _LOOP = RecoveryLoop(
        sender.app if sender is not None else app, _job_recovery, lock=RECOVERY_LOCK, label="job recovery"
    )
    _LOOP.start()


@signals.worker_shutdown.connect
def _stop_recovery(**_):
    if _LOOP is not None:
        _LOOP.stopping.set()
