"""The study queue's shared vocabulary: task names and ids, the Celery configuration, publishing.

The database is the queue of record; Celery messages only wake workers up (``worker.tasks``). The
workers' Celery app (``worker.celery_app``) and the API's publishing client (``api.queue``) are
both built from ``celery_config``, and both publish through ``dispatch_study`` / ``publish_reduce``
by the task names defined here, so neither side imports the other. Celery itself is not imported:
whoever calls hands in its app (anything with Celery's ``send_task`` and ``conf``).

Why these Celery settings (docs/design.md §10; celery docs userguide/configuration and the Redis caveats):

* ``task_acks_late`` + ``task_reject_on_worker_lost``: a message is acknowledged only after its task
  returns, and a task whose process was killed goes back to the queue — so a SIGKILLed worker's work
  is redone. Redelivery is safe because every write is idempotent (runs are claimed by a conditional
  update, results are content-addressed, a succeeded run is never overwritten) and attempts are
  bounded in our database, not by Celery.
* ``worker_prefetch_multiplier = 1``: a worker process reserves one message at a time, so one slow
  study does not hold messages that idle workers could take.
* The visibility timeout is set in all three places Celery reads it (celery#7651), above the longest
  task: a study task stops after ``task_budget_s`` and re-publishes itself, so the longest task is
  that budget plus one chunk.
* No result backend: the archive's tables are the source of truth for job state (Celery reports an
  unknown id as PENDING, which no client should ever be told).
* ``worker_cancel_long_running_tasks_on_connection_loss = False``: when Redis goes away mid-task the
  task still finishes and commits its result to the database; the message it can no longer ack is
  redelivered later and finds its runs done.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Callable

from archive.records import StudyRecord, StudyStatus
from archive.settings import QueueSettings
from archive.store import Archive

log = logging.getLogger(__name__)

APP_NAME = "sledyne"
WORK_ON_STUDY = "sledyne.work_on_study"
REDUCE_STUDY = "sledyne.reduce_study"
# uuid5 namespace of every task id (a fixed, arbitrary UUID: ids are stable across versions and hosts).
TASK_NAMESPACE = uuid.UUID("5a1e0d1e-5eed-4c0a-9b3e-1980ad1f7a5c")
LIVE = (StudyStatus.QUEUED, StudyStatus.RUNNING)
FINISHED = (StudyStatus.SUCCEEDED, StudyStatus.FAILED)


def celery_config(settings: QueueSettings) -> dict:
    """The Celery configuration of the workers' app and of every publishing client (see above)."""
    transport = {"visibility_timeout": settings.visibility_timeout_s}
    return dict(
        task_default_queue=settings.queue,
        task_serializer="json",
        accept_content=["json"],
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_ignore_result=True,
        result_backend=None,
        broker_transport_options=transport,
        result_backend_transport_options=transport,
        visibility_timeout=settings.visibility_timeout_s,
        broker_connection_retry_on_startup=True,
        broker_connection_max_retries=None,  # a worker outlives a Redis restart, however long
        worker_cancel_long_running_tasks_on_connection_loss=False,
        # Publishing while Redis is down must not hang an HTTP request: give up quickly (the study is
        # already in the database, and the recovery pass publishes it once Redis is back).
        task_publish_retry_policy={"max_retries": 2, "interval_start": 0.1, "interval_step": 0.2, "interval_max": 0.5},
        broker_connection_timeout=2.0,
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        task_send_sent_event=False,
    )


def task_id(*parts) -> str:
    return str(uuid.uuid5(TASK_NAMESPACE, ":".join(str(p) for p in parts)))


def study_task_id(study: StudyRecord, *place) -> str:
    """A study's message id: its id and content hash (two owners' studies of one spec are two
    studies, with messages of their own) and the message's place."""
    return task_id(study.content_hash, study.id, *place)


def settings_of(celery) -> QueueSettings:
    """The settings a Celery app was built with (``conf.sledyne``), else the environment's."""
    return getattr(celery.conf, "sledyne", None) or QueueSettings()


def publish(celery, name: str, args: tuple, tid: str) -> bool:
    """Send one message; False when the broker cannot be reached (the database keeps the work, and
    the recovery pass publishes it again later)."""
    try:
        celery.send_task(name, args=args, task_id=tid, queue=settings_of(celery).queue)
        return True
    except Exception as exc:  # kombu's OperationalError and friends: the broker is down
        log.warning("could not publish %s %s: %s", name, args, exc)
        return False


def publish_work(celery, study: StudyRecord, queued: int, slot_id: Callable[[int], tuple]) -> int:
    """Work messages for up to ``study_parallelism`` slots of a study with ``queued`` runs; a slot's
    task id is the study's (``study_task_id``) and ``slot_id(slot)``."""
    slots = min(queued, settings_of(celery).study_parallelism)
    return sum(
        publish(celery, WORK_ON_STUDY, (study.id, slot, 0), study_task_id(study, *slot_id(slot)))
        for slot in range(slots)
    )


def dispatch_study(celery, archive: Archive, study: StudyRecord, *, why: str = "submit") -> int:
    """Publish work messages for a study's queued runs (or its reduce step if it is already finished,
    e.g. every run was a cache hit); returns how many messages went out."""
    if study.status in FINISHED:
        return int(publish_reduce(celery, study))
    if study.status not in LIVE:
        return 0
    queued = archive.study_progress(study.id)["queued"]
    return publish_work(celery, study, queued, lambda slot: (why, slot, 0))


def publish_reduce(celery, study: StudyRecord) -> bool:
    return publish(celery, REDUCE_STUDY, (study.id,), study_task_id(study, "reduce"))


def queue_length(settings: QueueSettings) -> int | None:
    """Messages waiting in the broker's queue (kombu keeps a Redis list named after the queue); None
    when Redis cannot be reached."""
    import redis

    try:
        client = redis.Redis.from_url(settings.broker_url, socket_timeout=2, socket_connect_timeout=2)
        return int(client.llen(settings.queue))
    except redis.RedisError:
        return None
