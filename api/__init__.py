"""The HTTP API: FastAPI under ``/api/v1`` (OpenAPI 3.1, stable operation ids ``<tag>-<name>``).

Sled models are uploaded and analysed, studies are submitted as jobs (202 + ``Location``) that the
workers work off, and results (summary and per-realization tables, re-ridden histories, inertial
load cases, deformations) are served from the result archive, immutable, with ETags. Errors are
RFC 9457 problem documents everywhere (docs/design.md §10, docs/service.md).

* :mod:`api.main` — the application factory (``create_app``); :mod:`api.settings` — its settings;
* :mod:`api.deps` — what routes are injected with: the archive, the queue client, the caller's key;
* :mod:`api.queue` — the Celery client that publishes work by task name;
* :mod:`api.problems` — problem+json errors and their handlers, in one place;
* :mod:`api.keys` / :mod:`api.tables` / :mod:`api.idempotency` — API keys (hashed at rest), idempotency keys;
* :mod:`api.documents` / :mod:`api.spec_checks` — request bodies, and what a study sent over HTTP may name;
* :mod:`api.routes` — one module per resource.

May import: solver, archive and itself, with FastAPI/Starlette and Celery as a publishing client;
never worker (what it shares with the workers is the archive's), web or cli
(tests/test_architecture.py).
"""
