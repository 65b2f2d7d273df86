"""The FastAPI application factory.

``create_app()`` builds an app on one database: resources under ``/api/v1``, ``/healthz`` and
``/readyz`` at the root, ``/`` left for the dashboard. Errors are problem+json everywhere
(:mod:`.errors`); request bodies are size- and time-limited (:mod:`.limits`); analyses run in
a bounded pool of processes (:mod:`.compute`).
"""

from __future__ import annotations

import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import anyio
from fastapi import Depends, FastAPI
from fastapi.openapi.utils import get_openapi
from sqlalchemy import Engine

import drivetune
from drivetune.jobs.db import make_engine
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.service.api.admission import Admission
from drivetune.service.api.compute import ComputePool
from drivetune.service.api.cross_site import HostGuard, refuse_cross_site_writes
from drivetune.service.api.deps import Database
from drivetune.service.api.errors import install_problem_handlers
from drivetune.service.api.events import ProgressHub
from drivetune.service.api.json_body import StrictJsonBody
from drivetune.service.api.limits import BodySizeLimit
from drivetune.service.api.routes import (
    analysis,
    bench_studies,
    catalog,
    controller,
    events,
    export,
    fronts,
    health,
    loop_analysis,
    reproduction,
    robustness,
    runs,
    simulate,
    studies,
)
from drivetune.service.api.schemas.common import ProblemDetail, problem_responses
from drivetune.service.api.schemas.events import EVENT_SCHEMAS
from drivetune.service.api.security_headers import SecurityHeaders
from drivetune.service.api.shutdown_signal import on_shutdown_signal
from drivetune.service.api.views import API_PREFIX
from drivetune.service.dashboard import install_dashboard
from drivetune.service.settings import ServiceSettings, get_service_settings

log = logging.getLogger(__name__)

DESCRIPTION = (
    "Submit, watch, rank and compare tuning studies of two-mass drive speed controllers "
    "(Kahsay et al., Energies 2026). Errors are RFC 9457 application/problem+json. Writes need "
    "`Authorization: Bearer <token>` when the server has DRIVETUNE_API_TOKEN set."
)

API_ROUTERS = (
    studies,
    runs,
    fronts,
    controller,
    events,
    export,
    analysis,
    catalog,
    simulate,
    loop_analysis,
    robustness,
    reproduction,
    bench_studies,
)


def _openapi(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document, with the problem and event schemas the responses refer to."""
    if app.openapi_schema is None:
        schema = get_openapi(
            title=app.title, version=app.version, description=app.description, routes=app.routes
        )
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (ProblemDetail, *EVENT_SCHEMAS):
            model_schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
            components.update(model_schema.pop("$defs", {}))
            components[model.__name__] = model_schema
        app.openapi_schema = schema
    return app.openapi_schema


def _log_optimizers() -> None:
    """Discover the optimiser plugins at start-up and log one line listing them; a broken or
    clashing plugin has logged its own warning line and is skipped, never stopping the service."""
    from drivetune.optimizers import REGISTRY, load_plugins

    skipped = load_plugins()
    plugins = [name for name, spec in REGISTRY.items() if spec.origin != "built-in"]
    log.info(
        "optimizers: %d registered, plugins: %s%s",
        len(REGISTRY),
        ", ".join(plugins) or "none",
        f" ({len(skipped)} skipped)" if skipped else "",
    )


def create_app(
    database_url: str | None = None,
    *,
    engine: Engine | None = None,
    job_settings: JobSettings | None = None,
    service_settings: ServiceSettings | None = None,
    tune_gc: bool = False,
    close_streams_on_signal: bool = False,
) -> FastAPI:
    """Build the API on one database.

    Parameters
    ----------
    database_url
        SQLAlchemy URL; ``DRIVETUNE_DATABASE_URL`` when omitted. Migrations are not applied here
        (``drivetune serve`` and ``drivetune migrate`` do that).
    engine
        An existing engine to use instead (the caller disposes of it).
    job_settings, service_settings
        Study limits and service settings; the environment's when omitted.
    tune_gc
        At start-up, tune this process's garbage collector for serving, as ``drivetune serve``
        does (:func:`tune_garbage_collector`). Off by default: it changes the whole process,
        which a test process building apps by the dozen should not have done to it.
    close_streams_on_signal
        End the progress streams as soon as SIGINT/SIGTERM arrive
        (:func:`~drivetune.service.api.shutdown_signal.on_shutdown_signal`), for an API process
        whose uvicorn server is uvicorn's own (``serve --api-processes N``'s children, which
        the signal reaches once the workers stopped). ``serve``'s single API process ends them
        itself once its workers stopped (:class:`~drivetune.service.shutdown.WorkersFirstServer`).

    Returns
    -------
    FastAPI
        The application.
    """
    # one function: the app's assembly (lifespan, state, middleware order) in one place
    jobs = job_settings or get_settings()
    service = service_settings or get_service_settings()
    owned = engine is None
    if engine is None:
        engine = make_engine(
            database_url or jobs.database_url,
            busy_timeout_seconds=jobs.sqlite_busy_timeout_seconds,
            # one kept connection per thread that may hold one: no waits, no reconnects (the
            # routes', the reads' and writes', the progress feeds' and /readyz's)
            pool_size=service.api_threads + 2 * service.api_db_threads + 2,
        )

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        anyio.to_thread.current_default_thread_limiter().total_tokens = service.api_threads
        if tune_gc:
            tune_garbage_collector()
        _log_optimizers()
        log.info(
            "API on %s database %s; writes %s",
            engine.dialect.name,
            engine.url.render_as_string(hide_password=True),
            "need a bearer token" if service.token else "are open (no DRIVETUNE_API_TOKEN)",
        )
        progress.start()
        try:
            if close_streams_on_signal:
                with on_shutdown_signal(progress.close):
                    yield
            else:
                yield
        finally:
            progress.close()
            compute.close()
            if owned:
                engine.dispose()

    app = FastAPI(
        title="drivetune",
        version=drivetune.__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    compute = ComputePool(
        service.analysis_processes, service.analysis_queue, service.analysis_timeout_seconds
    )
    app.state.database = Database.on(engine, service.api_db_threads)
    progress = ProgressHub(
        app.state.database,
        poll_seconds=service.sse_poll_seconds,
        max_streams=service.sse_max_streams,
        max_per_client=service.sse_max_streams_per_client,
    )
    app.state.progress = progress
    app.state.compute = compute
    app.state.job_settings = jobs
    app.state.service_settings = service
    install_problem_handlers(app)
    # Outermost last: the security headers, the host check, load shedding, then the body's
    # size and time limits, then its strict JSON check (which reads it through those limits).
    app.add_middleware(StrictJsonBody)
    app.add_middleware(
        BodySizeLimit,
        max_bytes=service.max_body_bytes,
        read_timeout=service.body_timeout_seconds,
    )
    app.add_middleware(
        Admission,
        max_active=service.max_active_requests,
        backlog=service.request_backlog,
        wait_seconds=service.backlog_wait_seconds,
    )
    app.add_middleware(HostGuard, allowed_hosts=service.allowed_hosts)
    app.add_middleware(SecurityHeaders)  # on every answer, refusals included
    for module in API_ROUTERS:  # each straight onto the app: one router level less to match
        app.include_router(
            module.router,
            prefix=API_PREFIX,
            dependencies=[Depends(refuse_cross_site_writes)],
            responses=problem_responses(400, 403, 500, 503),
        )
    install_dashboard(app)
    app.include_router(health.router, responses=problem_responses(500))
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


GC_YOUNG_THRESHOLD = 10_000
"""Allocations (net of deallocations) of container objects between two collections of the
youngest generation; Python's default is 700."""


def tune_garbage_collector() -> None:
    """Make the cyclic garbage collector cheap for a server: freeze what start-up built and
    collect the young generation less often.

    A request allocates a few thousand containers (decoded JSON columns, rows, models) that
    reference counting frees when the response is sent. With the default threshold of 700 the
    collector ran several times inside each request, promoting the request's live objects, so
    full collections — each traversing every object of the process — came every few hundred
    requests: about a sixth of the API's CPU (``bench/results/api_profile.txt``). With
    :data:`GC_YOUNG_THRESHOLD` a request rarely triggers a collection at all, and the
    start-up objects (modules, classes, schemas, routes: about 10⁵), moved into the permanent
    generation by :func:`gc.freeze`, are never traversed again. Objects allocated later are
    collected as usual; what is frozen here lives as long as the process anyway.
    """
    gc.collect()
    gc.freeze()
    _, middle, old = gc.get_threshold()
    gc.set_threshold(GC_YOUNG_THRESHOLD, middle, old)
    log.debug("froze %d start-up objects out of the garbage collector", gc.get_freeze_count())


def create_app_from_environment() -> FastAPI:
    """App factory for extra API processes (``uvicorn`` imports it by name in each child).

    Everything comes from the ``DRIVETUNE_*`` environment, which ``drivetune serve`` sets up
    (``DRIVETUNE_DATABASE_URL``) before it starts them; logging is one line per event.
    """
    from drivetune.jobs.worker import configure_process_logging

    if not logging.getLogger().handlers:
        configure_process_logging()
    return create_app(tune_gc=True, close_streams_on_signal=True)
