"""The run's final evaluation keeps its lease: a result computed after the optimiser is stored once.

The final evaluation of the best gains (simulations at three inertias and the stability sweep over
the T2 scales) calls no optimiser callback. Issue 13 reproduced it with a transport-delay study
(td in [0.65, 0.7], lease 6 s): the sweep took longer than the lease, another worker took the run,
every attempt's result was discarded and the run ended ``dead``.
"""

from __future__ import annotations

from multiprocessing.process import BaseProcess

import pytest
from sqlalchemy import select

from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import Executor, execute_run
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.worker import start_worker_processes
from tests.helpers.specs import study_spec
from testsupport.waiting import wait_until

from .doubles import fake_describe, fake_execute_run

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


def drain(
    url: str, settings: JobSettings, execute: Executor, into: list[BaseProcess]
) -> list[BaseProcess]:
    """Two workers (each sweeps the other's expired leases) that exit once no run is open."""
    workers = start_worker_processes(
        url, 2, settings=settings, execute=execute, exit_when_idle=True
    )
    into.extend(workers)
    return workers


def stored(engine: object) -> list[Run]:
    with read_session(engine) as session:  # type: ignore[arg-type]
        return list(session.execute(select(Run).order_by(Run.index)).scalars())


@pytest.mark.parametrize(
    "database", ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]
)
def test_a_final_evaluation_three_leases_long_is_stored_once(
    request: pytest.FixtureRequest, processes: list[BaseProcess], database: str
) -> None:
    url = request.getfixturevalue(f"{database}_url")
    settings = JobSettings(
        lease_seconds=2.0, heartbeat_seconds=0.3, lease_check_seconds=0.0, poll_seconds=0.1
    )
    engine = make_engine(url)
    queue = JobQueue(engine, settings=settings, describe=fake_describe)
    config = {"sleep": 0.01, "final_sleep": 3 * settings.lease_seconds}
    spec = study_spec(runs=2, optimizer={"name": "random", "config": config})
    study_id = queue.enqueue(spec).study_id
    workers = drain(url, settings, fake_execute_run, processes)
    wait_until(lambda: queue.study_status(study_id) == "succeeded", 90, "the study to finish")
    for worker in workers:
        worker.join(30)
    runs = stored(engine)
    assert [(r.status, r.attempts) for r in runs] == [("succeeded", 1)] * 2
    assert [r.J for r in runs] == [fake_execute_run(spec, i).J for i in range(2)]
    engine.dispose()


def test_the_transport_delay_study_of_the_issue_is_stored_once(
    sqlite_url: str, processes: list[BaseProcess]
) -> None:
    settings = JobSettings(
        lease_seconds=6.0, heartbeat_seconds=1.0, lease_check_seconds=0.1, poll_seconds=0.2
    )
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=settings)
    spec = {
        "problem": {"structure": 3, "delay": "transport", "bounds": {"td": [0.65, 0.7]}},
        "optimizer": {"name": "random", "config": {}},
        "budget": {"max_evals": 100},  # the optimiser is quick; the final sweep is not (~16 s)
        "runs": 1,
        "seed": 5,
    }
    study_id = queue.enqueue(spec).study_id
    workers = drain(sqlite_url, settings, execute_run, processes)
    ended = ("succeeded", "failed", "cancelled")
    wait_until(lambda: queue.study_status(study_id) in ended, 240, "the study to end")
    for worker in workers:
        worker.join(30)
    (run,) = stored(engine)
    assert (run.status, run.attempts) == ("succeeded", 1), run.error
    assert run.stability is not None and run.metrics is not None  # the final evaluation's
    engine.dispose()
