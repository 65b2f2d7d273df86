"""The test databases, for every test package (registered in ``tests/conftest.py``).

SQLite always; PostgreSQL at ``DRIVETUNE_TEST_POSTGRES_URL`` (default the local server's ``test``
database) when reachable. Each test session works in a fresh schema of its own, dropped at the
end. Unreachable → the PostgreSQL tests skip, unless ``DRIVETUNE_REQUIRE_POSTGRES=1``, when they
fail.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from drivetune.jobs import migrate
from drivetune.jobs.db import make_engine
from testsupport.postgres import postgres_base_url

__all__ = ["postgres_base_url"]  # the tests import it from here, beside the fixtures

TABLES = (
    "bench_trials, bench_studies, reproduction_figures, reproductions, run_history, runs, studies"
)


def _postgres_required() -> bool:
    return os.environ.get("DRIVETUNE_REQUIRE_POSTGRES", "") == "1"


def with_search_path(url: str, schema: str) -> str:
    """Return ``url`` with its connections' search_path set to ``schema``."""
    parsed = make_url(url)
    return parsed.update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(
        hide_password=False
    )


@pytest.fixture(scope="session")
def postgres_schema_url() -> Iterator[str | None]:
    """A fresh, migrated schema on the test PostgreSQL server (None when unreachable)."""
    base = postgres_base_url()
    admin = create_engine(base, connect_args={"connect_timeout": 3})
    try:
        with admin.connect() as connection:
            connection.execute(text("SELECT 1"))
    except Exception as exc:  # any failure to connect means "unreachable"
        admin.dispose()
        if _postgres_required():
            pytest.fail(f"PostgreSQL required (DRIVETUNE_REQUIRE_POSTGRES=1) but {base}: {exc}")
        yield None
        return
    schema = f"dt_jobs_{uuid.uuid4().hex[:12]}"
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = with_search_path(base, schema)
    try:
        migrate.upgrade(url)
        yield url
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def require_postgres(url: str | None) -> str:
    """``url``, or skip the test when PostgreSQL is unreachable (``url`` is None)."""
    if url is None:
        pytest.skip(
            f"PostgreSQL unreachable at {postgres_base_url()} (set DRIVETUNE_TEST_POSTGRES_URL)"
        )
    return url


@pytest.fixture
def postgres_url(postgres_schema_url: str | None) -> str:
    """The session's PostgreSQL schema, emptied for this test."""
    url = require_postgres(postgres_schema_url)
    engine = make_engine(url)
    with engine.begin() as connection:
        connection.execute(text(f"TRUNCATE {TABLES} RESTART IDENTITY CASCADE"))
    engine.dispose()
    return url


@pytest.fixture
def sqlite_url(tmp_path: Path) -> str:
    """A fresh, migrated SQLite file."""
    url = f"sqlite:///{tmp_path / 'jobs.sqlite'}"
    migrate.upgrade(url)
    return url


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest) -> str:
    """A fresh, migrated database of each kind."""
    return request.getfixturevalue(f"{request.param}_url")
