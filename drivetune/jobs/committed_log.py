"""Log lines about a transaction's writes, emitted once it has committed (issue 27).

A transaction body may run more than once — :func:`drivetune.jobs.db.run_transaction` retries a
transient failure, the worker writes a result until the database answers — and a line logged
from the body ("finished run 7") was printed once per attempt: 11-12 times for one stored result
under a flaky database. :func:`log_after_commit` instead queues the line on the session
(``session.info``); a listener on every :class:`~sqlalchemy.orm.Session` logs the queue after
the commit and drops it on a rollback, so a line is printed once per write that happened, from
whichever code commits the session (the queue's transactions, the API's request sessions).
"""

from __future__ import annotations

import logging
from typing import Any

from sqlalchemy import event
from sqlalchemy.orm import Session

__all__ = ["log_after_commit"]

_PENDING = "drivetune.committed_log"


def log_after_commit(session: Session, logger: logging.Logger, message: str, *args: Any) -> None:
    """Log ``message % args`` at INFO on ``logger`` once ``session`` commits (never if not)."""
    session.info.setdefault(_PENDING, []).append((logger, message, args))


@event.listens_for(Session, "after_commit")
def _emit(session: Session) -> None:
    for logger, message, args in session.info.pop(_PENDING, ()):
        logger.info(message, *args)


@event.listens_for(Session, "after_rollback")
def _drop(session: Session) -> None:
    session.info.pop(_PENDING, None)
