"""Worker processes on a real PostgreSQL whose connections die: terminated backends, an outage.

The faults never touch the shared server itself: backends are terminated only when their
``application_name`` is this test's own (a fresh name in the worker's URL), and an outage is a
TCP proxy between the worker and the server that the test cuts and restores.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from multiprocessing.process import BaseProcess
from pathlib import Path

import pytest
from sqlalchemy import create_engine, func, select, text
from sqlalchemy.engine import make_url

from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run, RunHistory
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.worker import start_worker_processes
from tests.helpers.databases import postgres_base_url
from tests.helpers.specs import study_spec
from testsupport.tcp_proxy import TcpProxy, postgres_proxy
from testsupport.waiting import wait_until

from .doubles import fake_describe, fake_execute_run

pytestmark = [pytest.mark.slow, pytest.mark.postgres, pytest.mark.timeout(240)]

CLI = [sys.executable, "-m", "drivetune.cli"]
SETTINGS = JobSettings(
    lease_seconds=2.0,
    heartbeat_seconds=0.3,
    lease_check_seconds=0.0,
    max_attempts=5,
    poll_seconds=0.1,
    db_retry_seconds=0.2,
)


def start(url: str, into: list[BaseProcess], count: int = 1) -> list[BaseProcess]:
    """Start ``count`` workers of the test double that exit once no run is open."""
    new = start_worker_processes(
        url, count, settings=SETTINGS, execute=fake_execute_run, exit_when_idle=True
    )
    into.extend(new)
    return new


def named(url: str, application_name: str) -> str:
    """``url`` whose connections carry ``application_name``."""
    parsed = make_url(url)
    return parsed.update_query_dict({"application_name": application_name}).render_as_string(
        hide_password=False
    )


class Terminator:
    """Terminates, every ``every`` seconds, each backend whose application_name is ``name``."""

    def __init__(self, name: str, every: float = 0.05) -> None:
        self.name = name
        self.every = every
        self.terminated = 0
        self.rounds = 0
        self._done = threading.Event()
        self._admin = create_engine(postgres_base_url(), isolation_level="AUTOCOMMIT")
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self) -> None:
        statement = text(
            "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
            "WHERE application_name = :name AND pid <> pg_backend_pid()"
        )
        with self._admin.connect() as connection:
            while not self._done.wait(self.every):
                self.terminated += connection.execute(statement, {"name": self.name}).scalar_one()
                self.rounds += 1

    def run_for(self, seconds: float) -> None:
        """Terminate in a loop for ``seconds`` (blocking)."""
        self._thread.start()
        time.sleep(seconds)
        self._done.set()
        self._thread.join()
        self._admin.dispose()


def stored_runs(engine: object) -> list[Run]:
    with read_session(engine) as session:  # type: ignore[arg-type]
        return list(session.execute(select(Run).order_by(Run.study_id, Run.index)).scalars())


def history_rows(engine: object) -> int:
    with read_session(engine) as session:  # type: ignore[arg-type]
        return int(session.execute(select(func.count()).select_from(RunHistory)).scalar_one())


@pytest.fixture
def worker_url(postgres_url: str) -> str:
    """The test schema under an application_name of the test's own."""
    return named(postgres_url, f"dt-test-{uuid.uuid4().hex[:10]}")


def test_backends_terminated_for_seconds_every_run_finishes_once_with_its_undisturbed_J(
    postgres_url: str,
    worker_url: str,
    processes: list[BaseProcess],
    capfd: pytest.CaptureFixture[str],
) -> None:
    engine = make_engine(postgres_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    spec = study_spec(runs=8, optimizer={"name": "random", "config": {"sleep": 0.02}})
    study_id = queue.enqueue(spec).study_id
    workers = start(worker_url, processes, count=2)
    wait_until(lambda: any(r.progress_iteration for r in stored_runs(engine)), 60, "progress")
    terminator = Terminator(make_url(worker_url).query["application_name"])  # type: ignore[arg-type]
    terminator.run_for(6.0)
    assert terminator.terminated > 20  # the workers' connections did die, repeatedly
    wait_until(lambda: queue.study_status(study_id) == "succeeded", 120, "the study to finish")
    for worker in workers:
        worker.join(60)
    assert [w.exitcode for w in workers] == [0, 0]
    runs = stored_runs(engine)
    assert [r.status for r in runs] == ["succeeded"] * 8
    for run in runs:
        clean = fake_execute_run(spec, run.index)
        assert (run.J, run.gains, run.nit) == (clean.J, clean.gains, clean.nit)
    assert history_rows(engine) == sum(r.nit for r in runs)  # stored once: no extra rows
    log = capfd.readouterr().err
    assert "Traceback" not in log
    print(
        f"terminated {terminator.terminated} backends in {terminator.rounds} rounds; "
        f"attempts {[r.attempts for r in runs]}"
    )
    engine.dispose()


@pytest.fixture
def proxy() -> Iterator[TcpProxy]:
    with postgres_proxy() as tcp:
        yield tcp


def through(url: str, proxy: TcpProxy) -> str:
    """``url`` with its host and port replaced by the proxy's."""
    return (
        make_url(url).set(host="127.0.0.1", port=proxy.port).render_as_string(hide_password=False)
    )


@pytest.mark.parametrize("outage_seconds", [8.0])
def test_a_worker_waits_out_an_outage_longer_than_its_lease_and_stores_its_result(
    postgres_url: str,
    proxy: TcpProxy,
    processes: list[BaseProcess],
    capfd: pytest.CaptureFixture[str],
    outage_seconds: float,
) -> None:
    engine = make_engine(postgres_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    spec = study_spec(runs=2, optimizer={"name": "random", "config": {"sleep": 0.05}})
    spec["budget"] = {"max_evals": 600}  # 60 iterations of 50 ms: 3 s a run
    study_id = queue.enqueue(spec).study_id
    (worker,) = start(through(postgres_url, proxy), processes)
    wait_until(
        lambda: (stored_runs(engine)[0].progress_iteration or 0) >= 3,
        60,
        "the first run's progress",
    )
    proxy.cut()
    cut_at = time.monotonic()
    time.sleep(outage_seconds)  # the run computes on, then waits to store its result
    proxy.restore()
    wait_until(lambda: queue.study_status(study_id) == "succeeded", 60, "the study to finish")
    recovered_after = time.monotonic() - cut_at
    worker.join(30)
    assert worker.exitcode == 0
    runs = stored_runs(engine)
    assert [(r.status, r.attempts) for r in runs] == [("succeeded", 1)] * 2
    assert [r.J for r in runs] == [fake_execute_run(spec, i).J for i in range(2)]
    assert history_rows(engine) == sum(r.nit for r in runs)
    log = capfd.readouterr().err
    assert log.count("database unavailable while") == 1, log
    assert log.count("database reachable again after") == 1, log
    assert "Traceback" not in log
    print(f"outage of {outage_seconds} s; study finished {recovered_after:.1f} s after the cut")
    engine.dispose()


def test_the_worker_command_waits_for_an_unreachable_database_and_then_works(
    postgres_url: str, proxy: TcpProxy, tmp_path: Path
) -> None:
    engine = make_engine(postgres_url)
    queue = JobQueue(engine, settings=SETTINGS)
    spec = study_spec(runs=1, optimizer={"name": "random", "config": {}})
    study_id = queue.enqueue(spec).study_id
    proxy.cut()  # down before the worker starts
    env = {**os.environ, "DRIVETUNE_DB_RETRY_SECONDS": "0.2", "DRIVETUNE_POLL_SECONDS": "0.1"}
    log_path = tmp_path / "worker.log"
    command = [*CLI, "worker", "--db", through(postgres_url, proxy)]
    with log_path.open("w") as log_file:
        worker = subprocess.Popen(
            [*command, "--exit-when-idle"], stdout=log_file, stderr=log_file, env=env
        )
        try:
            wait_until(
                lambda: "database unavailable while" in log_path.read_text(), 60, "the outage"
            )
            time.sleep(3.0)
            assert worker.poll() is None  # waiting, not exited
            proxy.restore()
            assert worker.wait(120) == 0
        finally:
            if worker.poll() is None:
                worker.kill()
    assert queue.study_status(study_id) == "succeeded"
    log = log_path.read_text()
    assert log.count("database unavailable while applying the migrations") == 1, log
    assert log.count("migrate: database reachable again after") == 1, log
    assert "Traceback" not in log
    engine.dispose()


def test_the_worker_command_exits_2_on_a_database_that_does_not_exist() -> None:
    url = make_url(postgres_base_url()).set(database=f"nosuch_{uuid.uuid4().hex[:8]}")
    done = subprocess.run(
        [*CLI, "worker", "--db", url.render_as_string(hide_password=False)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    (line,) = [line for line in done.stderr.splitlines() if "error" in line]
    assert line.startswith("drivetune worker: error: ") and "does not exist" in line
    assert "Traceback" not in done.stderr
