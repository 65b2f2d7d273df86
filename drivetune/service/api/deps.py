"""Typed dependencies of the routes: the database, sessions per request, settings, auth.

A request's database work runs in one session that commits when the work returns and rolls
back when it raises, *before* the response is sent, so a client never sees a success that was
not committed. Routes and queries never commit. Writes use a session whose SQLite
transactions begin ``IMMEDIATE``.

One way to get a transaction: the route is ``async`` and hands one function to one pool
thread (:func:`in_read_transaction` on a bare connection, no ORM session;
:func:`in_read_session` and :func:`in_write_session` on an ORM session), which begins the
transaction, queries, serialises the response, commits and closes — one thread hop per
request, and a pooled connection that is checked out and returned inside that one call, so it
never waits for another thread (no deadlock between route threads and session ends is
possible).
"""

from __future__ import annotations

import hmac
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar

import anyio
from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import Connection, Engine
from sqlalchemy.orm import Session, sessionmaker

from drivetune.jobs.db import session_factory
from drivetune.jobs.settings import JobSettings
from drivetune.service.api.compute import ComputePool
from drivetune.service.api.errors import ApiProblem
from drivetune.service.settings import ServiceSettings


@dataclass(frozen=True)
class Database:
    """The app's engine, its read and write session factories, and the limiters of the
    threads that run :func:`in_read_transaction` and :func:`in_write_session`."""

    engine: Engine
    read: sessionmaker[Session]
    write: sessionmaker[Session]
    read_threads: anyio.CapacityLimiter
    write_threads: anyio.CapacityLimiter

    @classmethod
    def on(cls, engine: Engine, threads: int = 2) -> Database:
        """Build the factories for ``engine``, with at most ``threads`` read transactions
        and as many write transactions at once."""
        return cls(
            engine,
            session_factory(engine),
            session_factory(engine, write=True),
            anyio.CapacityLimiter(threads),
            anyio.CapacityLimiter(threads),
        )


# Dependencies that do no I/O are ``async def``: FastAPI runs sync ones in the thread pool, a
# hop each.


async def get_database(request: Request) -> Database:
    """The app's database."""
    database: Database = request.app.state.database
    return database


async def get_job_settings(request: Request) -> JobSettings:
    """The jobs settings of the app (study limits)."""
    job_settings: JobSettings = request.app.state.job_settings
    return job_settings


async def get_service_settings(request: Request) -> ServiceSettings:
    """The service settings of the app (token, limits, streaming)."""
    service_settings: ServiceSettings = request.app.state.service_settings
    return service_settings


async def get_compute_pool(request: Request) -> ComputePool:
    """The app's analysis processes."""
    compute: ComputePool = request.app.state.compute
    return compute


T = TypeVar("T")


def _in_transaction(
    begin: Callable[[], Session] | Callable[[], Connection],
    work: Callable[..., T],
    args: tuple[Any, ...],
) -> T:
    """``work(handle, *args)`` on a new session or connection, committed when it returns,
    rolled back when it raises; closed (its connection back in the pool) however it ends."""
    with begin() as handle:
        try:
            result = work(handle, *args)
            handle.commit()
        except BaseException:
            handle.rollback()
            raise
    return result


async def in_read_transaction(request: Request, work: Callable[..., T], *args: Any) -> T:
    """Run ``work(connection, *args)`` in one pool thread, in a read transaction on a pooled
    connection that is committed before this returns (rolled back if ``work`` raises, and the
    exception re-raised).

    ``work`` should do everything that needs the connection, serialising the response
    included (:func:`drivetune.service.api.views.json_response`): the connection goes back to
    the pool when it returns. A client that disconnects does not interrupt it (the
    transaction always ends in its thread).
    """
    database: Database = request.app.state.database
    return await anyio.to_thread.run_sync(
        _in_transaction, database.engine.connect, work, args, limiter=database.read_threads
    )


async def in_read_session(request: Request, work: Callable[..., T], *args: Any) -> T:
    """Run ``work(session, *args)`` in one pool thread, in a read session committed before
    this returns, as :func:`in_read_transaction` (for reads through the ORM)."""
    database: Database = request.app.state.database
    return await anyio.to_thread.run_sync(
        _in_transaction, database.read, work, args, limiter=database.read_threads
    )


async def in_write_session(request: Request, work: Callable[..., T], *args: Any) -> T:
    """Run ``work(session, *args)`` in one pool thread, in a write session (SQLite:
    ``BEGIN IMMEDIATE``) committed before this returns, as :func:`in_read_transaction`."""
    database: Database = request.app.state.database
    return await anyio.to_thread.run_sync(
        _in_transaction, database.write, work, args, limiter=database.write_threads
    )


DatabaseDep = Annotated[Database, Depends(get_database)]
ComputePoolDep = Annotated[ComputePool, Depends(get_compute_pool)]
JobSettingsDep = Annotated[JobSettings, Depends(get_job_settings)]
ServiceSettingsDep = Annotated[ServiceSettings, Depends(get_service_settings)]


_bearer = HTTPBearer(auto_error=False, description="DRIVETUNE_API_TOKEN, when one is set.")


async def require_write_access(
    settings: ServiceSettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Check the bearer token of a write, when the server has one configured.

    Raises
    ------
    ApiProblem
        401 with ``WWW-Authenticate: Bearer`` when the token is missing or wrong.
    """
    expected = settings.token
    if expected is None:
        return
    given = credentials.credentials if credentials is not None else ""
    if not hmac.compare_digest(given.encode("utf-8"), expected.encode("utf-8")):
        raise ApiProblem(
            401,
            "missing or wrong bearer token" if given else "this server requires a bearer token",
            kind="unauthorized",
            headers={"WWW-Authenticate": 'Bearer realm="drivetune"'},
        )


WriteAccess = Annotated[None, Depends(require_write_access)]
