"""Workers: the Celery side of the service, turning queued studies into results.

``celery_app`` builds the workers' Celery app from the archive's queue settings and configuration
(``archive.settings``, ``archive.queue``); ``tasks`` holds the tasks (work on a study, reduce it)
and the recovery of lost work. The task body itself (``archive.execute``), study submission and
the reduce step are the archive's, shared with the CLI runner and the viewer.

Imports: solver, archive, this package and celery; nothing imports it but the CLI.
"""
