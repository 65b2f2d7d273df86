"""Alembic migrations: an empty database of each kind upgrades to exactly the models."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Engine, create_engine, inspect, text

from drivetune.jobs import migrate
from drivetune.jobs.db import make_engine
from drivetune.jobs.models import Base
from tests.helpers.databases import postgres_base_url, require_postgres, with_search_path


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def empty_url(
    request: pytest.FixtureRequest, tmp_path: Path, postgres_schema_url: str | None
) -> Iterator[str]:
    """An empty database (a new SQLite file, or a new PostgreSQL schema)."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'empty.sqlite'}"
        return
    require_postgres(postgres_schema_url)
    schema = f"dt_migrate_{uuid.uuid4().hex[:10]}"
    admin = create_engine(postgres_base_url())
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        yield with_search_path(postgres_base_url(), schema)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def schema_diff(engine: Engine) -> list[object]:
    with engine.connect() as connection:
        context = MigrationContext.configure(connection, opts={"compare_type": True})
        return compare_metadata(context, Base.metadata)


def tables(engine: Engine) -> set[str]:
    return set(inspect(engine).get_table_names())


def test_upgrade_matches_models_then_downgrade_and_upgrade_again(empty_url: str) -> None:
    engine = make_engine(empty_url)
    assert tables(engine) == set()
    migrate.upgrade(empty_url)
    assert tables(engine) == {
        "studies",
        "runs",
        "run_history",
        "reproductions",
        "reproduction_figures",
        "bench_studies",
        "bench_trials",
        "alembic_version",
    }
    assert schema_diff(engine) == []
    assert migrate.is_current(engine)

    migrate.downgrade(empty_url, "base")
    assert tables(engine) == {"alembic_version"}
    assert not migrate.is_current(engine)

    migrate.upgrade(empty_url)
    assert schema_diff(engine) == []
    assert migrate.is_current(engine)
    engine.dispose()


def test_upgrade_twice_is_a_no_op(empty_url: str) -> None:
    migrate.upgrade(empty_url)
    migrate.upgrade(empty_url)
    engine = make_engine(empty_url)
    assert migrate.is_current(engine) and schema_diff(engine) == []
    engine.dispose()


def test_migrations_ship_inside_the_package() -> None:
    location = Path(migrate.SCRIPT_LOCATION)
    assert location.parts[-2:] == ("drivetune", "migrations")
    assert (location / "env.py").is_file()
    assert migrate.head_revision() == "0005_bench_compute"


def test_concurrent_upgrades_take_turns(empty_url: str) -> None:
    """Workers and ``migrate`` may start together (separate processes — Alembic's context is
    process-global): every upgrade succeeds and leaves exactly one schema at head."""
    import subprocess
    import sys

    command = [sys.executable, "-m", "drivetune", "migrate", "--db", empty_url]
    processes = [
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    for process in processes:
        _, err = process.communicate(timeout=120)
        assert process.returncode == 0, err
    engine = make_engine(empty_url)
    assert migrate.is_current(engine)
    assert schema_diff(engine) == []
    with engine.connect() as connection:
        assert connection.execute(text("SELECT count(*) FROM alembic_version")).scalar() == 1
    engine.dispose()


def test_an_upgrade_over_several_migrations_is_one_transaction(empty_url: str) -> None:
    """Concurrent upgraders take turns only if the lock is held across every migration: one
    commit for the whole upgrade (Alembic alone commits per migration on SQLite, and a second
    upgrader could then repeat the next one — "table … already exists")."""
    from alembic import command
    from sqlalchemy import event

    from drivetune.jobs.db import write_engine

    engine = make_engine(empty_url)
    commits: list[int] = []
    event.listen(engine, "commit", lambda connection: commits.append(1))
    config = migrate.alembic_config(empty_url)
    with write_engine(engine).connect() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, "head")
    assert migrate.is_current(engine)
    assert len(commits) == 1
    engine.dispose()
