"""Apply the Alembic migrations shipped inside the package (``drivetune migrate``)."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine
from sqlalchemy.engine import make_url
from sqlalchemy.exc import SQLAlchemyError

import drivetune.migrations
from drivetune.jobs.connectivity import (
    DatabaseLink,
    describe_error,
    is_configuration_error,
    is_outage,
)
from drivetune.jobs.errors import DatabaseConfigurationError
from drivetune.jobs.settings import get_settings
from drivetune.jobs.signals import install_signal_handlers, restore_signal_handlers

log = logging.getLogger(__name__)

SCRIPT_LOCATION = str(Path(drivetune.migrations.__file__).parent)


def alembic_config(url: str | None = None) -> Config:
    """Build the Alembic configuration in code (no ``alembic.ini`` needed).

    Parameters
    ----------
    url
        Database URL; ``DRIVETUNE_DATABASE_URL`` when omitted.

    Returns
    -------
    Config
        A configuration whose script location is ``drivetune/migrations``.
    """
    config = Config()
    config.set_main_option("script_location", SCRIPT_LOCATION)
    # ConfigParser interpolation: a literal "%" in a URL must be doubled.
    config.set_main_option(
        "sqlalchemy.url", (url or get_settings().database_url).replace("%", "%%")
    )
    return config


def upgrade(url: str | None = None, revision: str = "head") -> None:
    """Upgrade the database at ``url`` to ``revision``.

    Raises
    ------
    DatabaseConfigurationError
        When the server refuses the URL itself (an unknown database or role, a wrong password,
        missing rights), naming the URL without its password.
    sqlalchemy.exc.SQLAlchemyError
        Any other database error (an unreachable server: see :func:`upgrade_when_reachable`).
    """
    resolved = url or get_settings().database_url
    log.info("migrating database to %s", revision)
    try:
        command.upgrade(alembic_config(resolved), revision)
    except SQLAlchemyError as exc:
        if is_configuration_error(exc):
            raise _refused(resolved, exc) from None
        raise


def _refused(url: str, exc: SQLAlchemyError) -> DatabaseConfigurationError:
    """The error for a URL the server refuses: the URL (password hidden) and why."""
    shown = make_url(url).render_as_string(hide_password=True)
    return DatabaseConfigurationError(f"{shown}: {describe_error(exc)}")


def upgrade_when_reachable(
    url: str | None = None,
    *,
    stop: threading.Event | None = None,
    retry_seconds: float | None = None,
) -> bool:
    """Upgrade the database at ``url``, waiting for as long as it is unreachable.

    One log line when the database is found unreachable and one when it answers
    (:class:`~drivetune.jobs.connectivity.DatabaseLink`).

    Parameters
    ----------
    url
        Database URL; ``DRIVETUNE_DATABASE_URL`` when omitted.
    stop
        Give up waiting once this is set.
    retry_seconds
        Longest wait between two attempts (``DRIVETUNE_DB_RETRY_SECONDS`` when omitted).

    Returns
    -------
    bool
        True once migrated; False when ``stop`` was set first.

    Raises
    ------
    DatabaseConfigurationError
        When the server refuses the URL itself (an unknown database or role, a wrong password,
        missing rights): waiting would not help.
    """
    resolved = url or get_settings().database_url
    link = DatabaseLink(retry_seconds or get_settings().db_retry_seconds, name="migrate")
    stop = stop or threading.Event()
    log.info("migrating database to head")
    while not stop.is_set():
        try:
            command.upgrade(alembic_config(resolved), "head")
        except SQLAlchemyError as exc:
            if is_configuration_error(exc) or not is_outage(exc):
                raise _refused(resolved, exc) from None
            stop.wait(link.failed(exc, "applying the migrations"))
            continue
        link.succeeded()
        return True
    return False


def upgrade_when_reachable_unless_signalled(url: str | None = None) -> bool:
    """:func:`upgrade_when_reachable`, given up when SIGTERM or SIGINT arrives meanwhile.

    For commands that migrate at start-up (``worker``, ``serve``): they exit non-zero only on a
    configuration error (:class:`DatabaseConfigurationError`), never because the database is
    down. Main thread only (signal handlers). Returns False when a signal stopped the wait.
    """
    stop = threading.Event()
    previous = install_signal_handlers(stop.set)
    try:
        return upgrade_when_reachable(url, stop=stop)
    finally:
        restore_signal_handlers(previous)


def downgrade(url: str | None = None, revision: str = "base") -> None:
    """Downgrade the database at ``url`` to ``revision``."""
    log.info("downgrading database to %s", revision)
    command.downgrade(alembic_config(url), revision)


def head_revision() -> str:
    """Return the newest revision shipped with the package."""
    head = ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()
    if head is None:  # pragma: no cover - the package always ships a revision
        raise RuntimeError("no migration revisions found")
    return head


def is_current(engine: Engine) -> bool:
    """Return True when the database behind ``engine`` is at the newest revision."""
    with engine.connect() as connection:
        current = MigrationContext.configure(connection).get_current_revision()
    return current == head_revision()
