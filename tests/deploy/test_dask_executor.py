"""``drivetune worker --executor dask`` against a real local Dask cluster (a scheduler and two
worker processes on loopback): results identical to local execution, leases kept alive while a
run is in flight, remote runs stopped on cancellation and shutdown; and the CLI's errors.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import select

from drivetune.cli import main
from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run, RunHistory
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import execute_run
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.worker import Worker
from tests.helpers.specs import study_spec
from tests.jobs.doubles import fake_describe, fake_execute_run
from testsupport.process import drivetune_command
from testsupport.waiting import wait_until

from .doubles import executing_count, silent_start_run, stop_events

SETTINGS = JobSettings(
    lease_seconds=1.5,
    heartbeat_seconds=0.3,
    lease_check_seconds=0.0,
    max_attempts=3,
    poll_seconds=0.1,
)


def the_run(engine: Any) -> Run:
    with read_session(engine) as session:
        return session.execute(select(Run)).scalar_one()


def history_of(engine: Any, run_id: int) -> list[tuple[int, int, float]]:
    with read_session(engine) as session:
        rows = session.execute(
            select(RunHistory.iteration, RunHistory.nfev, RunHistory.best_f)
            .where(RunHistory.run_id == run_id)
            .order_by(RunHistory.iteration)
        ).all()
    return [(int(i), int(n), float(f)) for i, n, f in rows]


def dask_worker(queue: JobQueue, client: Any, function: Any) -> Worker:
    from drivetune.jobs.executors.dask import DaskExecutor

    return Worker(queue, execute=DaskExecutor(client, function=function, tick_seconds=0.05))


def in_thread(target: Callable[[], object]) -> threading.Thread:
    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread


@pytest.mark.slow
@pytest.mark.postgres
@pytest.mark.timeout(180)
def test_cli_worker_computes_on_the_cluster_identically_to_local(
    postgres_url: str, dask_cluster: Any, dask_client: Any
) -> None:
    from drivetune.jobs.executors.dask import PROGRESS_TOPIC

    engine = make_engine(postgres_url)
    spec = {
        "problem": {"structure": 1},
        "optimizer": {"name": "bioa", "config": {}},
        "budget": {"max_evals": 1500},
        "runs": 6,
        "seed": 11,
    }
    JobQueue(engine).enqueue(spec)
    command = [*drivetune_command(), "worker", "--db", postgres_url, "--executor", "dask"]
    command += ["--scheduler", dask_cluster.scheduler_address, "--concurrency", "2"]
    done = subprocess.run(
        [*command, "--exit-when-idle"], capture_output=True, text=True, timeout=150
    )
    assert done.returncode == 0, done.stderr
    assert "2 run(s) in flight on the Dask cluster" in done.stderr
    assert "Traceback" not in done.stderr

    with read_session(engine) as session:
        runs = session.execute(select(Run).order_by(Run.index)).scalars().all()
    assert [(r.index, r.status, r.attempts) for r in runs] == [
        (index, "succeeded", 1) for index in range(6)
    ]
    assert len({r.lease_owner for r in runs}) == 2  # two threads, one run in flight each
    for run in runs:
        clean = execute_run(spec, run.index)
        assert run.J == clean.J and run.gains == clean.gains
        assert (run.nfev, run.nit, run.stable) == (clean.nfev, clean.nit, clean.stable)
        assert run.metrics == clean.metrics.to_dict() and run.stability == clean.stored_stability
        assert history_of(engine, run.id) == list(clean.history)
    # computed on the cluster: every run reported progress from one of its two workers
    reports = [report for _, report in dask_client.get_events(PROGRESS_TOPIC)]
    assert len({r["channel"] for r in reports}) >= 6
    assert {r["worker"] for r in reports} == set(dask_cluster.scheduler_info["workers"])
    engine.dispose()


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_the_lease_outlives_its_length_while_a_silent_remote_run_is_in_flight(
    sqlite_url: str, dask_client: Any
) -> None:
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    pause = 4 * SETTINGS.lease_seconds  # no progress at all for four lease lengths
    spec = study_spec(runs=1, optimizer={"name": "random", "config": {"pause": pause}})
    queue.enqueue(spec)
    worker = dask_worker(queue, dask_client, silent_start_run)
    started = time.monotonic()
    thread = in_thread(lambda: worker.run(max_runs=1))

    wait_until(lambda: the_run(engine).status == "running", 30, "the run to be claimed")
    expiries, sweeps = set(), []
    while thread.is_alive():
        run = the_run(engine)
        if run.status == "running":
            expiries.add(run.lease_expires_at)
        sweeps.append(queue.sweep())  # a sweeper on another host sees a live lease
        time.sleep(0.2)
    elapsed = time.monotonic() - started

    assert elapsed > pause > 2 * SETTINGS.lease_seconds
    assert all(not report.requeued and not report.dead for report in sweeps)
    assert len(expiries) >= pause / SETTINGS.heartbeat_seconds / 2  # renewed all along
    run = the_run(engine)
    clean = fake_execute_run(spec, 0)
    assert (run.status, run.attempts, run.lease_owner) == ("succeeded", 1, worker.owner)
    assert run.J == clean.J and run.gains == clean.gains and run.nfev == clean.nfev
    assert history_of(engine, run.id) == list(clean.history)
    engine.dispose()


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("how", ["cancel", "shutdown"])
def test_a_stopped_run_stops_on_the_cluster_too(
    sqlite_url: str, dask_client: Any, how: str
) -> None:
    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    spec = study_spec(runs=1, optimizer={"name": "random", "config": {"sleep": 0.05}})
    spec["budget"] = {"max_evals": 20_000}  # 2000 iterations of 50 ms: far past the test
    study_id = queue.enqueue(spec).study_id
    worker = dask_worker(queue, dask_client, fake_execute_run)
    thread = in_thread(lambda: worker.run(max_runs=1))

    def remote_progress() -> int:
        return the_run(engine).progress_iteration or 0

    wait_until(lambda: remote_progress() >= 3, 60, "progress reported from the cluster")
    assert sum(dask_client.run(executing_count).values()) == 1
    stopped_at = time.monotonic()
    if how == "cancel":
        queue.cancel(study_id)
    else:
        worker.request_stop()
    thread.join(10)
    assert not thread.is_alive() and time.monotonic() - stopped_at < 3.0

    run = the_run(engine)
    if how == "cancel":
        assert run.status == "cancelled" and queue.study_status(study_id) == "cancelled"
    else:  # released without counting the attempt, its history gone with the lease
        assert (run.status, run.attempts, run.lease_token) == ("queued", 0, None)
        assert history_of(engine, run.id) == []
    wait_until(
        lambda: sum(dask_client.run(executing_count).values()) == 0,
        5,
        "the remote run to stop at its next progress report",
    )
    leftover = dask_client.run_on_scheduler(stop_events)
    assert not any(name.startswith("drivetune-stop-") for name in leftover)
    engine.dispose()


# -- the CLI ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--executor", "dask"], "--executor dask needs --scheduler tcp://HOST:8786"),
        (["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler: only used with --executor dask"),
        (["--executor", "slurm"], "argument --executor: invalid choice"),
    ],
)
def test_worker_executor_arguments_are_checked_in_one_line(
    args: list[str], message: str, tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"sqlite:///{tmp_path / 'never.sqlite'}"
    try:
        code = main(["worker", "--db", url, *args])
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "never.sqlite").exists()  # refused before touching the database


def run_python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, **env},
    )


def test_a_missing_dask_extra_is_one_line_and_exit_2(tmp_path: Any) -> None:
    url = f"sqlite:///{tmp_path / 'never.sqlite'}"
    done = run_python(
        "import sys; sys.modules['distributed'] = None\n"  # as if the extra were not installed
        "from drivetune.cli import main\n"
        f"raise SystemExit(main(['worker', '--db', {url!r}, '--executor', 'dask', "
        "'--scheduler', 'tcp://127.0.0.1:8786']))"
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "drivetune worker: error: --executor dask needs the dask extra "
        "(pip install 'drivetune[dask]'): import of distributed halted; None in sys.modules"
    ]


def test_the_local_worker_never_imports_dask() -> None:
    done = run_python(
        "import sys\n"
        "from drivetune.cli import build_parser\n"
        "import drivetune.jobs.worker, drivetune.jobs.executors\n"
        "args = build_parser().parse_args(['worker', '--concurrency', '2'])\n"
        "assert args.executor == 'local', args\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.timeout(60)
def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path: Any) -> None:
    done = subprocess.run(
        [*drivetune_command(), "worker", "--db", f"sqlite:///{tmp_path / 'jobs.sqlite'}"]
        + ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"],
        capture_output=True,
        text=True,
        timeout=50,
        env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"},
    )
    assert done.returncode == 2
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(
        "drivetune worker: error: --scheduler tcp://127.0.0.1:9: cannot reach the Dask scheduler"
    )
    assert "Traceback" not in done.stderr


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_run_cancelled_on_the_cluster_is_submitted_again_and_finishes_identically(
    sqlite_url: str, dask_cluster: Any, dask_client: Any, caplog: pytest.LogCaptureFixture
) -> None:
    from distributed import Client, Future

    engine = make_engine(sqlite_url)
    queue = JobQueue(engine, settings=SETTINGS, describe=fake_describe)
    spec = study_spec(runs=1, optimizer={"name": "random", "config": {"sleep": 0.05}})
    spec["budget"] = {"max_evals": 600}  # 60 iterations of 50 ms
    queue.enqueue(spec)
    worker = dask_worker(queue, dask_client, fake_execute_run)
    thread = in_thread(lambda: worker.run(max_runs=1))
    wait_until(lambda: (the_run(engine).progress_iteration or 0) >= 3, 60, "remote progress")

    with Client(dask_cluster, set_as_default=False) as other:  # someone else cancels the task
        (key,) = other.run_on_scheduler(running_keys)
        other.cancel([Future(key, client=other)], force=True)
    thread.join(60)
    assert not thread.is_alive()

    run = the_run(engine)
    clean = fake_execute_run(spec, 0)
    assert (run.status, run.attempts) == ("succeeded", 1)
    assert run.J == clean.J and history_of(engine, run.id) == list(clean.history)
    assert "was cancelled on the cluster" in caplog.text and "submitting it again" in caplog.text
    wait_until(lambda: sum(dask_client.run(executing_count).values()) == 0, 10, "an idle cluster")
    engine.dispose()


def running_keys(dask_scheduler: Any) -> list[str]:
    """Keys of the drivetune runs the scheduler knows (``client.run_on_scheduler``)."""
    return [str(key) for key in dask_scheduler.tasks if str(key).startswith("drivetune-run-")]


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_losing_the_scheduler_for_good_releases_the_runs_and_exits_1(
    sqlite_url: str, tmp_path: Any
) -> None:
    scheduler_file = tmp_path / "scheduler.json"
    dask = [str(Path(sys.executable).with_name("dask"))]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen(
        [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
        + ["--scheduler-file", str(scheduler_file)],
        **quiet,
    )
    cluster_worker = subprocess.Popen(
        [*dask, "worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1"]
        + ["--no-dashboard", "--host", "127.0.0.1"],
        **quiet,
    )
    try:
        wait_until(scheduler_file.exists, 30, "the scheduler file")
        address = json.loads(scheduler_file.read_text())["address"]
        engine = make_engine(sqlite_url)
        spec = {
            "problem": {"structure": 1},
            "optimizer": {"name": "bioa", "config": {}},
            "budget": {"max_evals": 400_000},  # far longer than the test
            "runs": 1,
            "seed": 3,
        }
        JobQueue(engine).enqueue(spec)
        env = {
            **os.environ,
            "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "3s",
            "DRIVETUNE_LEASE_SECONDS": "30",
            "DRIVETUNE_HEARTBEAT_SECONDS": "0.3",
        }
        driver = subprocess.Popen(
            [*drivetune_command(), "worker", "--db", sqlite_url, "--executor", "dask"]
            + ["--scheduler", address, "--concurrency", "1"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        wait_until(lambda: (the_run(engine).progress_iteration or 0) >= 1, 90, "remote progress")
        scheduler.kill()
        code = driver.wait(60)
        log = driver.stdout.read() if driver.stdout else ""
        assert code == 1, log
        assert "lost the Dask scheduler" in log and "released run" in log
        run = the_run(engine)
        assert (run.status, run.attempts, run.lease_token) == ("queued", 0, None)
        engine.dispose()
    finally:
        for process in (scheduler, cluster_worker):
            process.kill()
            process.wait(30)
