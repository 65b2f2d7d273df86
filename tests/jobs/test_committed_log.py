"""Lines about a write are logged once, after its commit, however often its body ran (issue 27)."""

from __future__ import annotations

import logging
import sqlite3
from collections.abc import Iterator

import pytest
from sqlalchemy import event
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from drivetune.jobs.committed_log import log_after_commit
from drivetune.jobs.db import run_transaction, session_factory
from drivetune.jobs.queue import JobQueue
from tests.helpers.specs import study_spec

from .doubles import fake_execute_run

log = logging.getLogger("tests.committed_log")


@pytest.fixture
def failing_commits() -> Iterator[list[int]]:
    """Make the next ``n`` commits (any session) fail as a locked SQLite database does."""
    remaining = [0]

    def fail(_session: Session) -> None:
        if remaining[0] > 0:
            remaining[0] -= 1
            raise OperationalError("COMMIT", {}, sqlite3.OperationalError("database is locked"))

    event.listen(Session, "before_commit", fail)
    yield remaining
    event.remove(Session, "before_commit", fail)


def messages(caplog: pytest.LogCaptureFixture, text: str) -> list[str]:
    return [r.getMessage() for r in caplog.records if text in r.getMessage()]


def test_a_retried_transaction_logs_its_line_once(
    queue: JobQueue, failing_commits: list[int], caplog: pytest.LogCaptureFixture
) -> None:
    failing_commits[0] = 2
    caplog.set_level(logging.INFO)

    def work(session: Session) -> int:
        log_after_commit(session, log, "wrote %d", 7)
        return 7

    assert run_transaction(session_factory(queue.engine, write=True), work) == 7
    assert failing_commits[0] == 0  # both failures happened and were retried
    assert messages(caplog, "wrote 7") == ["wrote 7"]


def test_a_rolled_back_transaction_logs_nothing(
    queue: JobQueue, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO)
    with pytest.raises(RuntimeError), session_factory(queue.engine)() as session:
        with session.begin():
            log_after_commit(session, log, "never written")
            raise RuntimeError("body failed")
    assert messages(caplog, "never written") == []


def test_claim_finish_and_study_lines_appear_once_despite_failed_commits(
    queue: JobQueue, failing_commits: list[int], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO)
    failing_commits[0] = 2
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    failing_commits[0] = 2
    lease = queue.claim("w1")
    assert lease is not None
    failing_commits[0] = 3
    assert queue.finish(lease, fake_execute_run(lease.spec, lease.index)) is True
    assert len(messages(caplog, f"enqueued study {study_id}")) == 1
    assert len(messages(caplog, f"claimed run {lease.run_id} ")) == 1
    assert len(messages(caplog, f"finished run {lease.run_id} ")) == 1
    assert len(messages(caplog, f"study {study_id} succeeded")) == 1
