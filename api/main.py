"""The application factory: ``create_app(settings)``; ``sledyne serve`` runs it under uvicorn.

    uvicorn --factory api.main:create_app

Routes live under ``/api/v1`` with the OpenAPI document at ``/api/v1/openapi.json`` (interactive docs
at ``/api/v1/docs``). Operation ids are ``<tag>-<function name>`` (``studies-submit_study``), stable
across releases, so generated clients keep their method names. The study spec's request schema is
the solver's own ``StudySpec`` JSON schema, put into the document's components.
"""

from __future__ import annotations

import contextlib

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute

from api import origins, problems, tables
from api.fairness import SubmitRate
from api.queue import make_client
from api.routes import calibrations, environments, health, jobs, models, results, runs, studies, updates
from api.settings import API_PREFIX, ApiSettings
from archive.store import Archive

DESCRIPTION = """Rocket-sled ride dynamics as a service (a successor of SLEDYNE, Tischler 1980).

Upload a sled model, submit a study (a sweep of rides over rough rails), poll its job, fetch its
tables, histories, inertial load cases and deformations. Writing needs an API key (`X-API-Key`);
errors are RFC 9457 problem documents."""


def operation_id(route: APIRoute) -> str:
    return f"{route.tags[0]}-{route.name}"


def create_app(settings: ApiSettings | None = None) -> FastAPI:
    settings = settings or ApiSettings()
    archive = Archive.open(settings)
    tables.ensure(archive.engine)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        yield
        archive.close()

    app = FastAPI(
        title="sledyne",
        version="1",
        description=DESCRIPTION,
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=f"{API_PREFIX}/docs",
        redoc_url=None,
        generate_unique_id_function=operation_id,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.archive = archive
    app.state.celery = make_client(settings)
    app.state.submit_rate = SubmitRate(settings)
    problems.install(app)
    # Only the names the API is served as (DNS rebinding), and only these pages' scripts (CORS).
    origins.install(app, allowed_hosts=settings.allowed_hosts, cors_origins=settings.cors_origins)
    for module in (health, models, studies, jobs, results, environments, runs, calibrations, updates):
        app.include_router(module.router, prefix=API_PREFIX)
    app.openapi = lambda: _openapi(app)
    return app


def _openapi(app: FastAPI) -> dict:
    if app.openapi_schema is None:
        from solver.study.spec import StudySpec

        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        spec = StudySpec.model_json_schema(ref_template="#/components/schemas/{model}")
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for name, definition in spec.pop("$defs", {}).items():
            components.setdefault(name, definition)
        components["StudySpec"] = spec
        app.openapi_schema = schema
    return app.openapi_schema
