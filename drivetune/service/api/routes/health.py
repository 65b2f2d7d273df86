"""``/healthz`` (the process answers) and ``/readyz`` (database reachable, migrations current,
and — under ``drivetune serve`` — at least one of its embedded workers alive)."""

from __future__ import annotations

import logging
from functools import lru_cache
from pathlib import Path

import anyio
from fastapi import APIRouter
from sqlalchemy.exc import SQLAlchemyError

from drivetune.jobs import migrate
from drivetune.service.api.deps import Database, DatabaseDep, ServiceSettingsDep
from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.schemas.common import Schema, problem_responses
from drivetune.service.settings import ServiceSettings
from drivetune.service.worker_status import read_counts

log = logging.getLogger(__name__)

router = APIRouter(tags=["health"])


class Health(Schema):
    """The process is alive."""

    status: str


class Workers(Schema):
    """``serve``'s embedded worker processes: alive now, expected (``--workers``), restarted."""

    alive: int
    expected: int
    restarts: int


class Readiness(Schema):
    """The database answers, its schema is at the newest migration, a worker is alive."""

    status: str
    database: str
    revision: str
    workers: Workers | None = None


@lru_cache(maxsize=1)
def _head() -> str:
    return migrate.head_revision()


_PROBE_THREAD = anyio.CapacityLimiter(1)
"""``/readyz``'s own thread: it never waits behind the routes' threads (nor they behind it)."""


@router.get("/healthz", response_model=Health, summary="Liveness")
async def healthz() -> Health:
    """Always ``ok`` while the process serves requests (answered in the event loop: no thread
    or database work can hold it up)."""
    return Health(status="ok")


@router.get(
    "/readyz", response_model=Readiness, summary="Readiness", responses=problem_responses(503)
)
async def readyz(database: DatabaseDep, settings: ServiceSettingsDep) -> Readiness:
    """``ready`` when the database answers, its migrations are current and (under ``drivetune
    serve`` with workers) a worker process is alive; else 503."""
    return await anyio.to_thread.run_sync(_readiness, database, settings, limiter=_PROBE_THREAD)


def _readiness(database: Database, settings: ServiceSettings) -> Readiness:
    try:
        current = migrate.is_current(database.engine)
    except SQLAlchemyError as exc:
        log.warning("not ready: database unreachable: %s", exc)
        raise ApiProblem(503, "the database is unreachable", kind="not-ready") from None
    if not current:
        raise ApiProblem(
            503,
            f"database schema is not at revision {_head()}; run `drivetune migrate`",
            kind="not-ready",
        )
    workers = _workers(settings.worker_status_file)
    if workers is not None and workers.alive == 0 and workers.expected > 0:
        raise ApiProblem(
            503,
            f"no worker process is alive (0 of {workers.expected}); serve is restarting them",
            kind="not-ready",
        )
    return Readiness(
        status="ready", database=database.engine.dialect.name, revision=_head(), workers=workers
    )


def _workers(status_file: Path | None) -> Workers | None:
    if status_file is None:  # not under `drivetune serve`: workers are someone else's
        return None
    counts = read_counts(status_file)
    if counts is None:
        raise ApiProblem(503, "the workers' status cannot be read", kind="not-ready")
    return Workers(alive=counts.alive, expected=counts.expected, restarts=counts.restarts)
