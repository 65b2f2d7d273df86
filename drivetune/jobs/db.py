"""Database engines and transactions for SQLite and PostgreSQL alike.

SQLite is configured through engine event listeners: WAL journal, a busy timeout, foreign keys,
and transactions that begin with ``BEGIN IMMEDIATE`` when they are going to write, so that two
writers queue on the busy timeout instead of failing with "database is locked" on a lock upgrade.
PostgreSQL needs nothing special; claims use ``FOR UPDATE SKIP LOCKED``.
"""

from __future__ import annotations

import json
import logging
import random
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeVar

import orjson
from sqlalchemy import JSON, DateTime, Engine, create_engine, event
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.engine import Dialect, make_url
from sqlalchemy.exc import DBAPIError, OperationalError
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.types import TypeDecorator

from drivetune.jobs.errors import DatabaseMissing, InvalidJobArgument
from drivetune.jobs.settings import get_settings

log = logging.getLogger(__name__)

T = TypeVar("T")

PortableJSON = JSON().with_variant(JSONB(), "postgresql")
"""JSON column type: JSONB on PostgreSQL, JSON (text) on SQLite."""

_BEGIN_OPTION = "drivetune_sqlite_begin"
_TRANSIENT_PG_CODES = frozenset({"40001", "40P01"})  # serialization failure, deadlock detected


class UTCDateTime(TypeDecorator[datetime]):
    """Timezone-aware UTC timestamps on both databases.

    PostgreSQL stores ``timestamptz``; SQLite stores naive UTC text (which sorts correctly).
    Values are always returned aware, in UTC; naive input is refused.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise InvalidJobArgument("timestamp", "must be timezone-aware (UTC)")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def utcnow() -> datetime:
    """Return the current time as an aware UTC datetime (the default clock)."""
    return datetime.now(UTC)


def _configure_sqlite(engine: Engine, busy_timeout_seconds: float) -> None:
    busy_ms = int(busy_timeout_seconds * 1000)

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        # Hand transaction control to SQLAlchemy's "begin" event below (pysqlite would
        # otherwise issue its own deferred BEGIN lazily).
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        try:
            cursor.execute(f"PRAGMA busy_timeout = {busy_ms}")
            cursor.execute("PRAGMA journal_mode = WAL")
            cursor.execute("PRAGMA synchronous = NORMAL")
            cursor.execute("PRAGMA foreign_keys = ON")
        finally:
            cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection: Any) -> None:
        mode = connection.get_execution_options().get(_BEGIN_OPTION, "DEFERRED")
        if mode == "DEFERRED":
            # takes no lock, cannot fail: straight to the driver, because through
            # exec_driver_sql SQLAlchemy's statement machinery cost about a tenth of an API
            # read's CPU (py-spy under bench/load.py)
            connection.connection.driver_connection.execute("BEGIN DEFERRED")
        else:  # IMMEDIATE may wait for and fail on the write lock: errors wrapped as usual
            connection.exec_driver_sql(f"BEGIN {mode}")


#: libpq connection parameters of every PostgreSQL engine, unless the URL sets them: give up a
#: connection attempt after 10 s, and notice a peer that vanished without closing the connection
#: (a cut network, a host that died) within about a minute instead of the kernel's two hours.
POSTGRES_CONNECT_DEFAULTS: dict[str, str] = {
    "connect_timeout": "10",
    "keepalives": "1",
    "keepalives_idle": "30",
    "keepalives_interval": "10",
    "keepalives_count": "3",
}


_DIGITS_AS_ZERO = bytes.maketrans(b"123456789", b"000000000")
_LONG_DIGIT_RUN = b"0" * 19


def _may_hold_a_wide_integer(data: bytes) -> bool:
    """True when ``data`` has a run of 19 or more digits not right after a decimal point: an
    integer literal that may not fit in 64 bits (or digits inside a string: a harmless false
    alarm). Fractional digits of a float follow its ``.``; its integer part is short."""
    flat = data.translate(_DIGITS_AS_ZERO)
    start = flat.find(_LONG_DIGIT_RUN)
    while start != -1:
        if start == 0 or flat[start - 1] != ord("."):
            return True
        end = start + len(_LONG_DIGIT_RUN)
        while end < len(flat) and flat[end] == ord("0"):
            end += 1
        start = flat.find(_LONG_DIGIT_RUN, end)
    return False


def load_json(text: str | bytes) -> Any:
    """Decode a stored JSON column to what :func:`json.loads` returns, fast.

    :func:`orjson.loads` parses a run's stability sweep (5 kB of floats) several times faster
    than the standard library; decoding JSON columns was the largest single cost of the API's
    reads (``bench/results/api_profile.txt``). Where the two would differ the standard library
    decodes: literals orjson refuses (``NaN``, ``Infinity``) and integers beyond 64 bits,
    which orjson would silently turn into floats.
    """
    data = text.encode() if isinstance(text, str) else text
    if not _may_hold_a_wide_integer(data):
        try:
            return orjson.loads(data)
        except orjson.JSONDecodeError:
            pass
    return json.loads(text)


def _pool(pool_size: int | None) -> dict[str, int]:
    return {} if pool_size is None else {"pool_size": pool_size}


def make_engine(
    url: str | None = None,
    *,
    busy_timeout_seconds: float | None = None,
    application_name: str | None = None,
    pool_size: int | None = None,
    create: bool = True,
) -> Engine:
    """Create an engine for a study database.

    Parameters
    ----------
    url
        SQLAlchemy URL; ``DRIVETUNE_DATABASE_URL`` when omitted. The directory of a SQLite file
        is created if missing.
    busy_timeout_seconds
        SQLite only: how long to wait for the write lock (settings default).
    application_name
        PostgreSQL only: the name its connections show in ``pg_stat_activity`` (unless the URL
        sets ``application_name``).
    pool_size
        Connections kept open for reuse (SQLAlchemy's default of 5 when omitted; 10 more may
        be opened under load, and are closed again after use).
    create
        SQLite only: create a missing database file (and its directory) on first connect, as
        migrations and the service need. ``False`` for a command that only uses an existing
        database: a missing file raises :class:`~drivetune.jobs.errors.DatabaseMissing`
        instead, and nothing is created.

    Returns
    -------
    Engine
        An engine with the SQLite listeners installed where needed.
    """
    settings = get_settings()
    url = url or settings.database_url
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database
        if database and database != ":memory:" and not database.startswith("file:"):
            if not create and not Path(database).exists():
                raise DatabaseMissing(database)
            Path(database).parent.mkdir(parents=True, exist_ok=True)
        timeout = busy_timeout_seconds or settings.sqlite_busy_timeout_seconds
        engine = create_engine(
            parsed,
            connect_args={"timeout": timeout},
            json_deserializer=load_json,
            **_pool(pool_size),
        )
        _configure_sqlite(engine, timeout)
        return engine
    if parsed.get_backend_name() == "postgresql":
        defaults = dict(POSTGRES_CONNECT_DEFAULTS)
        if application_name is not None:
            defaults["application_name"] = application_name
        query = {key: value for key, value in defaults.items() if key not in parsed.query}
        # pre-ping: a pooled connection the server closed is replaced, not handed out
        return create_engine(
            parsed.update_query_dict(query),
            pool_pre_ping=True,
            json_deserializer=load_json,
            **_pool(pool_size),
        )
    raise InvalidJobArgument("database_url", f"unsupported database {parsed.get_backend_name()!r}")


def write_engine(engine: Engine) -> Engine:
    """Return a view of ``engine`` whose SQLite transactions begin with ``BEGIN IMMEDIATE``.

    Use it for every transaction that writes; reads stay on ``engine`` (deferred, never blocking
    a writer in WAL mode). On PostgreSQL the option is ignored.
    """
    return engine.execution_options(**{_BEGIN_OPTION: "IMMEDIATE"})


def session_factory(engine: Engine, *, write: bool = False) -> sessionmaker[Session]:
    """Return a session factory bound to ``engine`` (``write=True``: immediate SQLite begins)."""
    bind = write_engine(engine) if write else engine
    return sessionmaker(bind=bind, expire_on_commit=False)


def is_transient(exc: BaseException) -> bool:
    """Return True for errors worth retrying: lock timeouts, deadlocks, serialization failures."""
    if isinstance(exc, OperationalError) and "database is locked" in str(exc).lower():
        return True
    if isinstance(exc, DBAPIError):
        code = getattr(exc.orig, "sqlstate", None)
        return code in _TRANSIENT_PG_CODES
    return False


def run_transaction(
    factory: sessionmaker[Session], work: Callable[[Session], T], *, attempts: int = 5
) -> T:
    """Run ``work(session)`` in one transaction, committed on success, retried when transient.

    Parameters
    ----------
    factory
        Session factory (usually ``session_factory(engine, write=True)``).
    work
        The transaction body; it must not commit and must be safe to run again.
    attempts
        How many times a transient failure is retried.

    Returns
    -------
    T
        What ``work`` returned.
    """
    for attempt in range(1, attempts + 1):
        try:
            with factory() as session, session.begin():
                return work(session)
        except DBAPIError as exc:
            if attempt == attempts or not is_transient(exc):
                raise
            delay = min(0.05 * 2**attempt, 1.0) * (0.5 + random.random())
            log.warning("transient database error, retrying in %.2f s: %s", delay, exc.orig)
            time.sleep(delay)
    raise AssertionError("unreachable")  # pragma: no cover


@contextmanager
def read_session(engine: Engine) -> Iterator[Session]:
    """Yield a session for reading (rolled back at the end)."""
    with session_factory(engine)() as session:
        yield session
