"""``serve`` replaces a worker that dies, and ``/readyz`` says how many workers are alive."""

from __future__ import annotations

import os
import re
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from drivetune.jobs.runner import execute_run
from drivetune.service.api import create_app
from drivetune.service.settings import ServiceSettings
from drivetune.service.worker_status import WorkerCounts, write_counts
from testsupport.process import ServeProcess

API = "/api/v1"
ENV = {
    "DRIVETUNE_API_TOKEN": "",
    "DRIVETUNE_LEASE_SECONDS": "3",
    "DRIVETUNE_HEARTBEAT_SECONDS": "0.5",
    "DRIVETUNE_POLL_SECONDS": "0.1",
}
STUDY: dict[str, Any] = {
    "problem": {"structure": 1},
    "optimizer": {"name": "random", "config": {}},
    "budget": {"max_evals": 20_000},  # a few seconds a run
    "runs": 2,
    "seed": 13,
}
_STARTED = re.compile(r"(worker-\d+) drivetune\.jobs\.worker: worker [^:\s]+:(\d+):\w+ started")


def wait_for(condition: Callable[[], Any], timeout: float, what: str) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def worker_pids(server: ServeProcess) -> list[int]:
    return [int(m.group(2)) for line in server.lines if (m := _STARTED.search(line))]


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("api_processes", [1, 2])
def test_the_only_worker_killed_is_replaced_and_the_study_finishes(
    tmp_path: Path, api_processes: int
) -> None:
    """With ``--api-processes 2`` every answer comes from a uvicorn child reading the
    supervisor's status file; each request opens a new connection, so both children answer."""
    server = ServeProcess(
        tmp_path / "data", workers=1, args=["--api-processes", str(api_processes)], env=ENV
    )
    url = server.start()
    try:
        for _ in range(6):
            ready = httpx.get(f"{url}/readyz").json()
            assert ready["workers"] == {"alive": 1, "expected": 1, "restarts": 0}
        study = httpx.post(f"{url}{API}/studies", json=STUDY).json()

        def running() -> bool:
            runs = httpx.get(f"{url}{API}/studies/{study['id']}/runs").json()["items"]
            return any(r["status"] == "running" for r in runs)

        wait_for(running, 120, "a run to start")
        (pid,) = wait_for(lambda: worker_pids(server), 30, "the worker's start line")
        os.kill(pid, signal.SIGKILL)

        def replaced() -> dict[str, int] | None:
            response = httpx.get(f"{url}/readyz")
            workers = response.json().get("workers") if response.status_code == 200 else None
            return workers if workers and workers["restarts"] == 1 else None

        after = {"alive": 1, "expected": 1, "restarts": 1}
        assert wait_for(replaced, 30, "the replacement") == after
        for _ in range(6):
            assert httpx.get(f"{url}/readyz").json()["workers"] == after

        def finished() -> bool:
            return httpx.get(f"{url}{API}/studies/{study['id']}").json()["status"] == "succeeded"

        wait_for(finished, 180, "the study to finish")
        runs = httpx.get(f"{url}{API}/studies/{study['id']}/runs").json()["items"]
        assert [r["J"] for r in runs] == [execute_run(STUDY, i).J for i in range(2)]
        assert len(worker_pids(server)) == 2 and worker_pids(server)[1] != pid
    finally:
        code = server.stop()
    assert code == 0
    assert "worker-1 exited unexpectedly (exit code -9); restarting it in 0.5 s" in server.log
    assert "worker-1 restarted" in server.log
    assert "Traceback" not in server.log


@pytest.mark.parametrize(
    ("counts", "status"),
    [(WorkerCounts(alive=2, expected=2), 200), (WorkerCounts(alive=0, expected=2), 503)],
)
def test_readyz_fails_when_no_worker_is_alive(
    sqlite_url: str, tmp_path: Path, counts: WorkerCounts, status: int
) -> None:
    status_file = tmp_path / "workers.json"
    write_counts(status_file, counts)
    app = create_app(sqlite_url, service_settings=ServiceSettings(worker_status_file=status_file))
    with TestClient(app) as client:
        response = client.get("/readyz")
    assert response.status_code == status
    if status == 503:
        assert response.headers["content-type"].startswith("application/problem+json")
        assert (
            response.json()["detail"]
            == "no worker process is alive (0 of 2); serve is restarting them"
        )
    else:
        assert response.json()["workers"] == {"alive": 2, "expected": 2, "restarts": 0}


def test_readyz_without_serve_reports_no_workers(sqlite_url: str) -> None:
    with TestClient(create_app(sqlite_url, service_settings=ServiceSettings())) as client:
        response = client.get("/readyz")
    assert response.status_code == 200 and response.json()["workers"] is None
