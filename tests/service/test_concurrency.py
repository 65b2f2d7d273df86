"""Many concurrent reads with few route threads: no request waits for a pooled connection that a
finished request still holds (that wait used to end in the pool's 30 s timeout); a read's
transaction begins, serialises and commits in one thread; few transactions run at once."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from threading import get_ident

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy import event

from drivetune.jobs.db import make_engine, write_engine
from drivetune.jobs.settings import JobSettings
from drivetune.service.api import create_app
from drivetune.service.settings import ServiceSettings
from tests.helpers.service import API, finish_runs
from tests.helpers.specs import study_spec


@pytest.mark.timeout(60)  # the old deadlock hung here until the pool timed out, request by request
def test_concurrent_reads_with_fewer_threads_than_connections(db_url: str) -> None:
    # 60 clients at once on 3 threads: the load shedding (tested in test_load_shedding.py) would
    # answer some 503 by design; here every request must wait its turn and succeed
    patient = ServiceSettings(api_threads=3, request_backlog=1000, backlog_wait_seconds=60.0)
    app = create_app(db_url, job_settings=JobSettings(), service_settings=patient)
    with TestClient(app, raise_server_exceptions=False) as client:
        study = client.post(f"{API}/studies", json=study_spec(runs=3)).json()
        finish_runs(db_url, [0.3, 0.2, 0.4])
        paths = [
            f"{API}/studies/{study['id']}",
            f"{API}/studies/{study['id']}/runs",
            f"{API}/studies",
            f"{API}/leaderboard?structure=1",
        ]
        started = time.monotonic()
        with ThreadPoolExecutor(max_workers=60) as pool:
            statuses = list(pool.map(lambda i: client.get(paths[i % 4]).status_code, range(600)))
        elapsed = time.monotonic() - started
    assert statuses == [200] * 600
    assert elapsed < 25.0  # far below the pool's 30 s checkout timeout


READS = (
    "/studies/{id}",
    "/studies/{id}/runs",
    "/studies",
    "/leaderboard?structure=1",
    "/compare?studies={id},{other}",
    "/studies/{id}/export?format=json",
)


def _record_transactions(app: FastAPI) -> list[tuple[str, int]]:
    """Record (event, thread id) of every connection checkout, commit and checkin."""
    engine = app.state.database.engine
    events: list[tuple[str, int]] = []
    for name in ("checkout", "checkin"):
        event.listen(engine.pool, name, lambda *_, n=name: events.append((n, get_ident())))
    event.listen(engine, "commit", lambda *_: events.append(("commit", get_ident())))
    return events


@pytest.mark.parametrize("path", READS)
def test_a_read_queries_serialises_and_commits_in_one_thread_on_one_connection(
    app: FastAPI, client: TestClient, db_url: str, path: str
) -> None:
    first = client.post(f"{API}/studies", json=study_spec(runs=2)).json()["id"]
    other = client.post(f"{API}/studies", json=study_spec(runs=2)).json()["id"]
    finish_runs(db_url, [0.3, 0.2])
    events = _record_transactions(app)
    response = client.get(API + path.format(id=first, other=other))
    assert response.status_code == 200, response.text
    assert [name for name, _ in events] == ["checkout", "commit", "checkin"]
    assert len({thread for _, thread in events}) == 1  # no second hop to end the transaction
    assert get_ident() not in {thread for _, thread in events}  # not on the event loop either


def test_database_threads_bound_the_transactions_running_at_once(db_url: str) -> None:
    app = create_app(
        db_url, job_settings=JobSettings(), service_settings=ServiceSettings(api_db_threads=2)
    )
    with TestClient(app, raise_server_exceptions=False) as client:
        study = client.post(f"{API}/studies", json=study_spec(runs=3)).json()
        finish_runs(db_url, [0.3, 0.2, 0.4])
        engine = app.state.database.engine
        lock = threading.Lock()
        running = peak = 0

        def checkout(*_: object) -> None:
            nonlocal running, peak
            with lock:
                running += 1
                peak = max(peak, running)
            time.sleep(0.005)  # a hold, not an ordering: a third checkout in it would be seen

        def checkin(*_: object) -> None:
            nonlocal running
            with lock:
                running -= 1

        event.listen(engine.pool, "checkout", checkout)
        event.listen(engine.pool, "checkin", checkin)
        with ThreadPoolExecutor(max_workers=20) as pool:
            paths = [f"{API}/studies/{study['id']}/runs", f"{API}/studies"] * 40
            statuses = list(pool.map(lambda p: client.get(p).status_code, paths))
    assert statuses == [200] * 80
    assert peak == 2


@pytest.mark.timeout(60)
def test_reads_do_not_wait_behind_a_write_that_waits_for_the_write_lock(sqlite_url: str) -> None:
    app = create_app(
        sqlite_url,
        job_settings=JobSettings(sqlite_busy_timeout_seconds=5.0),
        service_settings=ServiceSettings(api_db_threads=1),
    )
    with TestClient(app, raise_server_exceptions=False) as client:
        client.post(f"{API}/studies", json=study_spec(runs=2)).raise_for_status()
        other = make_engine(sqlite_url)
        writing = threading.Event()

        def on_statement(_conn: object, _cursor: object, statement: str, *_: object) -> None:
            if statement.startswith("BEGIN IMMEDIATE"):
                writing.set()

        event.listen(app.state.database.engine, "before_cursor_execute", on_statement)
        with write_engine(other).connect() as holder:
            holder.exec_driver_sql("SELECT 1")  # BEGIN IMMEDIATE: the write lock is taken
            with ThreadPoolExecutor(max_workers=1) as pool:
                write = pool.submit(client.post, f"{API}/studies", json=study_spec(runs=2))
                assert writing.wait(10)  # the write now waits for the lock in its thread
                started = time.monotonic()
                assert client.get(f"{API}/studies").status_code == 200
                assert time.monotonic() - started < 2.0
                assert not write.done()
                holder.rollback()
                assert write.result().status_code == 202
        other.dispose()
