"""The workers' Celery application: Redis as the broker, the archive's queue settings and configuration.

    celery -A worker.celery_app worker --concurrency N     (or: sledyne worker --concurrency N)

The settings (``archive.settings.QueueSettings``: every ``SLEDYNE_*`` variable of the archive and
the queue) and the Celery configuration with its reliability choices (``archive.queue.celery_config``,
which says why each is set) are the archive's, shared with the API's publishing client; this module
only builds the app that runs the tasks of ``worker.tasks``.
"""

from __future__ import annotations

from celery import Celery

from archive.queue import APP_NAME, celery_config
from archive.settings import QueueSettings

TASKS_MODULE = "worker.tasks"
INFERENCE_MODULE = "worker.inference"  # calibrations and model updates


def make_celery(settings: QueueSettings | None = None) -> Celery:
    """The workers' Celery app for these settings."""
    settings = settings or QueueSettings()
    app = Celery(APP_NAME, broker=settings.broker_url, include=[TASKS_MODULE, INFERENCE_MODULE])
    app.conf.update(celery_config(settings))
    app.conf.sledyne = settings  # the tasks read their settings from the app they run in
    return app


app = make_celery()
