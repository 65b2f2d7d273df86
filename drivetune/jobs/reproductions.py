"""Storing and reading reproduction reports (tables ``reproductions``, ``reproduction_figures``).

The report lives in the service's database, not in a file of one host's data directory: every
API process of a multi-host deployment points at the same PostgreSQL, so whichever host computed
the report (``drivetune reproduce --db URL``, e.g. a CI job or a batch host) every host serves
it, and backups and retention follow the database. Reports are kept (newest wins); the figures
are PNG blobs of a few tens of kilobytes each.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from drivetune.jobs import migrate
from drivetune.jobs.db import make_engine, run_transaction, session_factory, utcnow
from drivetune.jobs.errors import ReproductionNotFound
from drivetune.jobs.models import Reproduction, ReproductionFigure


def check_database(url: str) -> None:
    """Raise ``ValueError`` unless the database at ``url`` is reachable and migrated to head
    (a missing SQLite file is named, not created)."""
    engine = make_engine(url, create=False)
    try:
        if not migrate.is_current(engine):
            raise ValueError(
                f"database {engine.url.render_as_string(hide_password=True)} is not at the "
                "current schema: run `drivetune migrate --db URL` first"
            )
    except ValueError:
        raise
    except Exception as exc:
        raise ValueError(f"--db: cannot use the database: {exc}") from exc
    finally:
        engine.dispose()


def save_reproduction(url: str, report: Mapping[str, Any], figures: Mapping[str, bytes]) -> int:
    """Store a report and its figures in one transaction; return the new reproduction's id."""
    engine = make_engine(url)
    try:
        factory = session_factory(engine, write=True)

        def write(session: Session) -> int:
            row = Reproduction(
                report_schema=str(report["schema"]),
                config=dict(report["config"]),
                verdict_counts=dict(report["verdict_counts"]),
                report=dict(report),
                created_at=utcnow(),
                figures=[ReproductionFigure(name=n, png=png) for n, png in sorted(figures.items())],
            )
            session.add(row)
            session.flush()
            return int(row.id)

        return run_transaction(factory, write)
    finally:
        engine.dispose()


def latest_reproduction(session: Session) -> Reproduction:
    """The newest stored reproduction; raises :class:`ReproductionNotFound` when there is none."""
    row = session.scalars(
        select(Reproduction).order_by(Reproduction.created_at.desc(), Reproduction.id.desc())
    ).first()
    if row is None:
        raise ReproductionNotFound(
            "no reproduction report has been computed yet: run `drivetune reproduce --db URL`"
        )
    return row


def reproduction_figure(session: Session, reproduction_id: int, name: str) -> bytes:
    """One PNG of a stored reproduction; raises :class:`ReproductionNotFound` when missing."""
    figure = session.get(ReproductionFigure, (reproduction_id, name))
    if figure is None:
        raise ReproductionNotFound(f"reproduction {reproduction_id} has no figure {name!r}")
    return bytes(figure.png)
