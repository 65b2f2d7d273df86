"""Engines and types: SQLite pragmas and begin modes, UTC timestamps, transient errors."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pytest
from sqlalchemy import text
from sqlalchemy.exc import OperationalError

from drivetune.jobs.db import (
    UTCDateTime,
    is_transient,
    load_json,
    make_engine,
    session_factory,
    write_engine,
)
from drivetune.jobs.models import Study


def test_sqlite_connections_use_wal_busy_timeout_and_foreign_keys(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'sub' / 'x.sqlite'}", busy_timeout_seconds=7)
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == 7000
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    assert (tmp_path / "sub").is_dir()
    engine.dispose()


def test_write_sessions_take_the_sqlite_write_lock_at_begin(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'x.sqlite'}"
    engine = make_engine(url, busy_timeout_seconds=0.2)
    with engine.begin() as connection:
        connection.execute(text("CREATE TABLE t (x INTEGER)"))
    other = make_engine(url, busy_timeout_seconds=0.2)
    with session_factory(engine, write=True)() as writer, writer.begin():
        writer.execute(text("SELECT 1"))  # BEGIN IMMEDIATE: the lock is held from here
        with pytest.raises(OperationalError, match="database is locked"):
            with write_engine(other).begin() as competing:
                competing.execute(text("SELECT 1"))
        with session_factory(other)() as reader:  # deferred readers are never blocked
            assert reader.execute(text("SELECT count(*) FROM t")).scalar() == 0
    engine.dispose()
    other.dispose()


STORED = [
    '{"a": [1.0, -0.0, 5e-324, 1.7976931348623157e+308, 0.1, 123456789012345678], "b": null}',
    '{"t2_scales": [1.0, 1.5], "poles": [[[-147.75651816970853, 0.0]]], "stable": true}',
    '{"nested": {"k": "\\u00e9t\\u00e9", "e": "\u00e9", "x": 1e-05, "y": 1E+20}}',
    "[NaN, Infinity, -Infinity]",  # orjson refuses these literals: the fallback decodes them
    '{"big": 123456789012345678901234567890}',  # beyond 64 bits: the fallback again
    "[18446744073709551616, -9223372036854775809, 9223372036854775807, 1.0000000000000000000001]",
    '{"f": 0.00012345678901234567, "g": 0.000000000000000000001234, "s": "12345678901234567890"}',
    '{"dup": 1, "dup": 2}',
]


@pytest.mark.parametrize("stored", STORED)
def test_json_columns_decode_as_the_standard_library_does(stored: str) -> None:
    expected, got = json.loads(stored), load_json(stored)
    assert repr(got) == repr(expected)  # repr: NaN != NaN, and -0.0 == 0.0
    assert load_json(stored.encode()) == got or any(
        isinstance(v, float) and math.isnan(v) for v in got
    )


def test_invalid_json_still_raises_a_value_error() -> None:
    with pytest.raises(ValueError):
        load_json('{"a": ')


def test_engines_decode_json_columns_with_load_json(db_url: str) -> None:
    engine = make_engine(db_url)
    postgres = engine.dialect.name == "postgresql"
    query = (
        "SELECT CAST(:v AS JSONB), CAST(CAST(:v AS JSONB) AS TEXT)" if postgres else "SELECT :v, :v"
    )
    try:
        assert engine.dialect._json_deserializer is load_json  # type: ignore[attr-defined]
        with engine.connect() as connection:
            for stored in STORED[:3]:
                statement = text(query).bindparams(v=stored)
                statement = statement.columns(Study.__table__.c.spec, Study.__table__.c.name)
                value, as_stored = connection.execute(statement).one()
                # what the database holds (JSONB rewrites numbers) decoded by the standard library
                assert repr(value) == repr(json.loads(as_stored))
    finally:
        engine.dispose()


def test_utc_datetime_stores_aware_utc_and_refuses_naive() -> None:
    column = UTCDateTime()
    sqlite_dialect = make_engine("sqlite://").dialect
    local = datetime(2026, 5, 1, 14, 0, tzinfo=timezone(timedelta(hours=2)))
    stored = column.process_bind_param(local, sqlite_dialect)
    assert stored == datetime(2026, 5, 1, 12, 0)
    assert column.process_result_value(stored, sqlite_dialect) == datetime(
        2026, 5, 1, 12, 0, tzinfo=UTC
    )
    with pytest.raises(ValueError, match="timezone-aware"):
        column.process_bind_param(datetime(2026, 5, 1), sqlite_dialect)


def test_unsupported_database_is_refused() -> None:
    with pytest.raises(ValueError, match="database_url"):
        make_engine("mysql://localhost/x")


def test_lock_timeouts_are_transient() -> None:
    assert is_transient(OperationalError("BEGIN", {}, Exception("database is locked")))
    assert not is_transient(OperationalError("BEGIN", {}, Exception("no such table: x")))
