"""Worker processes against a real database: crashes, freezes, parallel draining, contention.

Workers are separate processes (multiprocessing "spawn", as ``--concurrency`` starts them) with
short leases. They compute with the test double of :mod:`.doubles` (seeded, sleeping per
iteration so a test can act mid-run) unless a test says otherwise.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from multiprocessing.process import BaseProcess
from pathlib import Path

import pytest
from sqlalchemy import func, select

from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run, RunHistory, Study
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import Executor, execute_run
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.worker import start_worker_processes
from tests.helpers.specs import study_spec
from testsupport.waiting import wait_until

from .doubles import fake_describe, fake_execute_run

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

SETTINGS = JobSettings(
    lease_seconds=2.0,
    heartbeat_seconds=0.3,
    lease_check_seconds=0.0,
    max_attempts=3,
    poll_seconds=0.1,
)


def start(
    url: str, into: list[BaseProcess], count: int = 1, execute: Executor = fake_execute_run
) -> list[BaseProcess]:
    """Start ``count`` workers that exit once no run is open."""
    new = start_worker_processes(
        url, count, settings=SETTINGS, execute=execute, exit_when_idle=True
    )
    into.extend(new)
    return new


def run_row(engine: object, run_id: int) -> Run:
    with read_session(engine) as session:  # type: ignore[arg-type]
        return session.execute(select(Run).where(Run.id == run_id)).scalar_one()


def history_of(engine: object, run_id: int) -> list[tuple[int, int, float]]:
    with read_session(engine) as session:  # type: ignore[arg-type]
        rows = session.execute(
            select(RunHistory.iteration, RunHistory.nfev, RunHistory.best_f)
            .where(RunHistory.run_id == run_id)
            .order_by(RunHistory.iteration)
        ).all()
    return [tuple(row) for row in rows]  # type: ignore[misc]


def enqueue_single_run(queue: JobQueue, spec: dict[str, object]) -> tuple[int, int]:
    """Enqueue a one-run study; return the study id and the run id."""
    study_id = queue.enqueue(spec).study_id
    with read_session(queue.engine) as session:
        run_id = session.execute(select(Run.id).where(Run.study_id == study_id)).scalar_one()
    return study_id, run_id


def progress_of(engine: object, run_id: int) -> int:
    return run_row(engine, run_id).progress_iteration or 0


KILL_CASES = [
    pytest.param("sqlite", fake_execute_run, id="sqlite-double"),
    pytest.param("postgres", fake_execute_run, id="postgres-double", marks=pytest.mark.postgres),
    pytest.param("sqlite", execute_run, id="sqlite-engine"),
]


@pytest.mark.parametrize(("database", "execute"), KILL_CASES)
def test_kill_9_mid_run_is_requeued_and_finished_identically_by_another_worker(
    request: pytest.FixtureRequest,
    processes: list[BaseProcess],
    database: str,
    execute: Executor,
) -> None:
    url = request.getfixturevalue(f"{database}_url")
    engine = make_engine(url)
    if execute is fake_execute_run:
        spec = study_spec(runs=1, optimizer={"name": "random", "config": {"sleep": 0.05}})
        spec["budget"] = {"max_evals": 600}  # 60 iterations of 50 ms
        queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    else:
        spec = study_spec(runs=1, optimizer={"name": "bioa", "config": {}})
        spec["budget"] = {"max_evals": 30_000}  # a few seconds of real simulations
        queue = JobQueue(engine, settings=SETTINGS)
    study_id, run_id = enqueue_single_run(queue, spec)

    (first,) = start(url, processes, execute=execute)
    wait_until(lambda: progress_of(engine, run_id) >= 3, 60, "the first worker's progress")
    assert first.pid is not None
    os.kill(first.pid, signal.SIGKILL)
    first.join(10)
    killed = run_row(engine, run_id)
    assert killed.status == "running" and killed.attempts == 1

    (second,) = start(url, processes, execute=execute)
    wait_until(lambda: queue.study_status(study_id) == "succeeded", 120, "the study to finish")
    second.join(30)
    assert second.exitcode == 0

    clean = execute(spec, 0, None)
    run = run_row(engine, run_id)
    assert run.status == "succeeded" and run.attempts == 2
    assert run.lease_owner != killed.lease_owner
    assert run.J == clean.J and run.gains == clean.gains
    assert (run.nfev, run.nit) == (clean.nfev, clean.nit)
    assert run.metrics == clean.metrics.to_dict() and run.stability == clean.stored_stability
    assert history_of(engine, run_id) == list(clean.history)
    assert queue.count_open_runs() == 0
    engine.dispose()


@pytest.mark.parametrize(
    "database", ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]
)
def test_a_frozen_worker_cannot_overwrite_the_takeover_result(
    request: pytest.FixtureRequest,
    processes: list[BaseProcess],
    capfd: pytest.CaptureFixture[str],
    database: str,
) -> None:
    url = request.getfixturevalue(f"{database}_url")
    engine = make_engine(url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    # ignore_stop: the frozen worker computes on to the end and then tries to store its result.
    config = {"sleep": 0.05, "ignore_stop": True}
    spec = study_spec(runs=1, optimizer={"name": "random", "config": config})
    spec["budget"] = {"max_evals": 400}
    study_id, run_id = enqueue_single_run(queue, spec)

    (frozen,) = start(url, processes)
    wait_until(lambda: progress_of(engine, run_id) >= 3, 60, "the first worker's progress")
    assert frozen.pid is not None
    os.kill(frozen.pid, signal.SIGSTOP)
    frozen_owner = run_row(engine, run_id).lease_owner
    time.sleep(SETTINGS.lease_seconds + 0.5)

    (takeover,) = start(url, processes)
    wait_until(lambda: queue.study_status(study_id) == "succeeded", 60, "the takeover to finish")
    stored = run_row(engine, run_id)
    assert stored.attempts == 2 and stored.lease_owner not in (None, frozen_owner)

    os.kill(frozen.pid, signal.SIGCONT)
    frozen.join(60)
    takeover.join(30)
    assert frozen.exitcode == 0 and takeover.exitcode == 0
    after = run_row(engine, run_id)
    assert after.status == "succeeded" and after.attempts == 2
    assert after.lease_owner == stored.lease_owner and after.lease_token == stored.lease_token
    assert after.finished_at == stored.finished_at and after.updated_at == stored.updated_at
    assert after.J == fake_execute_run(spec, 0).J
    assert history_of(engine, run_id) == list(fake_execute_run(spec, 0).history)
    assert f"lease lost on run {run_id}: result discarded" in capfd.readouterr().err
    engine.dispose()


@pytest.mark.postgres
def test_four_workers_on_postgres_drain_48_runs_once_each(
    postgres_url: str, processes: list[BaseProcess]
) -> None:
    engine = make_engine(postgres_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    config = {"sleep": 0.02}
    study_ids = [
        queue.enqueue(
            study_spec(runs=12, seed=seed, optimizer={"name": "random", "config": config})
        ).study_id
        for seed in range(4)
    ]
    workers = start(postgres_url, processes, count=4)
    for worker in workers:
        worker.join(180)
        assert worker.exitcode == 0
    with read_session(engine) as session:
        runs = session.execute(select(Run)).scalars().all()
        history_rows = session.execute(select(func.count()).select_from(RunHistory)).scalar_one()
        statuses = set(session.execute(select(Study.status)).scalars())
    assert len(runs) == 48 and {r.status for r in runs} == {"succeeded"}
    assert [r.attempts for r in runs] == [1] * 48  # claimed once, never swept or re-claimed
    assert len({(r.study_id, r.index) for r in runs}) == 48
    assert history_rows == sum(r.nit for r in runs)  # one history row per iteration, no extra
    assert len({r.lease_owner for r in runs}) >= 2
    assert statuses == {"succeeded"}
    for run in runs:
        spec = study_spec(
            runs=12,
            seed=study_ids.index(run.study_id),
            optimizer={"name": "random", "config": config},
        )
        assert run.J == fake_execute_run(spec, run.index).J
    engine.dispose()


def test_two_workers_and_readers_on_sqlite_never_see_database_is_locked(
    sqlite_url: str, processes: list[BaseProcess], capfd: pytest.CaptureFixture[str]
) -> None:
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    config = {"sleep": 0.005, "population": 2}
    for seed in range(2):
        spec = study_spec(runs=12, seed=seed, optimizer={"name": "random", "config": config})
        queue.enqueue(spec)
    errors: list[BaseException] = []
    reads = [0]
    done = threading.Event()

    def reader() -> None:
        while not done.is_set():
            try:
                with read_session(engine) as session:
                    session.execute(select(Run.status, Run.progress_best_f)).all()
                    session.execute(select(func.count()).select_from(RunHistory)).scalar_one()
                reads[0] += 1
            except BaseException as exc:  # any error is the failure under test
                errors.append(exc)
                return

    threads = [threading.Thread(target=reader) for _ in range(3)]
    for thread in threads:
        thread.start()
    workers = start(sqlite_url, processes, count=2)
    for worker in workers:
        worker.join(180)
    done.set()
    for thread in threads:
        thread.join(10)
    assert errors == []
    assert [w.exitcode for w in workers] == [0, 0]
    assert reads[0] > 100
    with read_session(engine) as session:
        statuses = session.execute(select(Run.status, Run.attempts)).all()
    assert len(statuses) == 24 and set(statuses) == {("succeeded", 1)}
    logs = capfd.readouterr().err
    assert "database is locked" not in logs and "Traceback" not in logs
    engine.dispose()


def test_sigterm_releases_the_run_and_a_new_worker_finishes_it_identically(
    sqlite_url: str, processes: list[BaseProcess], capfd: pytest.CaptureFixture[str]
) -> None:
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    spec = study_spec(runs=1, optimizer={"name": "random", "config": {"sleep": 0.05}})
    spec["budget"] = {"max_evals": 600}
    study_id, run_id = enqueue_single_run(queue, spec)
    (worker,) = start(sqlite_url, processes)
    wait_until(lambda: progress_of(engine, run_id) >= 3, 60, "the worker's progress")
    assert worker.pid is not None
    stopped_at = time.monotonic()
    os.kill(worker.pid, signal.SIGTERM)
    worker.join(10)
    assert worker.exitcode == 0 and time.monotonic() - stopped_at < 2.0
    released = run_row(engine, run_id)
    assert released.status == "queued" and released.attempts == 0
    assert released.lease_token is None and released.lease_owner is None
    assert "received SIGTERM" in capfd.readouterr().err

    (second,) = start(sqlite_url, processes)
    second.join(60)
    assert second.exitcode == 0
    run = run_row(engine, run_id)
    clean = fake_execute_run(spec, 0)
    assert run.status == "succeeded" and run.attempts == 1 and run.J == clean.J
    assert history_of(engine, run_id) == list(clean.history)
    engine.dispose()


def test_cli_worker_with_concurrency_2_forwards_sigterm_and_loses_nothing(
    sqlite_url: str, tmp_path: Path
) -> None:
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS)
    spec = {
        "problem": {"structure": 1},
        "optimizer": {"name": "bioa", "config": {}},
        "budget": {"max_evals": 200_000},  # far longer than the test waits
        "runs": 3,
        "seed": 2,
    }
    study_id = queue.enqueue(spec).study_id
    log_path = tmp_path / "worker.log"
    env = {**os.environ, "DRIVETUNE_LEASE_SECONDS": "30", "DRIVETUNE_HEARTBEAT_SECONDS": "0.3"}
    command = [sys.executable, "-m", "drivetune.cli", "worker", "--db", sqlite_url]
    with log_path.open("w") as log_file:
        parent = subprocess.Popen(
            [*command, "--concurrency", "2"], stderr=log_file, stdout=log_file, env=env
        )
        try:
            wait_until(
                lambda: sum(r.status == "running" for r in runs_of_study(engine, study_id)) == 2,
                90,
                "two runs claimed by two worker processes",
            )
            parent.send_signal(signal.SIGTERM)
            assert parent.wait(30) == 0
        finally:
            if parent.poll() is None:
                parent.kill()
    runs = runs_of_study(engine, study_id)
    assert [(r.status, r.attempts, r.lease_token) for r in runs] == [("queued", 0, None)] * 3
    log = log_path.read_text()
    assert log.count("released run") == 2 and log.count("received SIGTERM") == 3
    assert "Traceback" not in log
    engine.dispose()


def runs_of_study(engine: object, study_id: int) -> list[Run]:
    with read_session(engine) as session:  # type: ignore[arg-type]
        return list(
            session.execute(select(Run).where(Run.study_id == study_id).order_by(Run.index))
            .scalars()
            .all()
        )
