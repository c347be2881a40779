"""The API's Celery client: it publishes study work to the workers and never runs a task.

The client is built from the same settings and configuration as the workers' app
(``archive.settings.QueueSettings``, ``archive.queue.celery_config``) and sends tasks by the names
``archive.queue`` defines, so the API needs none of the worker's code.
"""

from __future__ import annotations

from celery import Celery

from archive.queue import APP_NAME, celery_config
from archive.settings import QueueSettings


def make_client(settings: QueueSettings) -> Celery:
    """A publishing Celery client for these settings (``conf.sledyne`` carries them to ``archive.queue``)."""
    client = Celery(APP_NAME, broker=settings.broker_url)
    client.conf.update(celery_config(settings))
    client.conf.sledyne = settings
    return client
