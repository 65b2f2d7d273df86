"""The compose deployment as local processes: the same commands and environment, no Docker.

Each service's ``command`` and ``environment`` are read from ``docker-compose.yml`` and
interpolated as Compose would (the lease length is set through the compose file's own
``DRIVETUNE_LEASE_SECONDS`` variable); only what Docker's network provides is replaced: the
database URL points at a new database on the machine's PostgreSQL (trust auth, so the password
is unused) and the API listens on a free loopback port. ``migrate`` runs to completion first
(``service_completed_successfully``), then ``api`` and three ``worker`` processes start. A
12-run study goes in over HTTP with the token; one worker is killed with SIGKILL in the middle
of a run; all 12 results must arrive once each, identical to a clean in-process run.
"""

from __future__ import annotations

import re
import signal
import socket
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import func, select
from sqlalchemy.engine import make_url

from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.migrate import is_current
from drivetune.jobs.models import Run, RunHistory
from drivetune.jobs.runner import run_study_in_process
from testsupport.waiting import wait_until

from .compose import ServiceProcess, load_compose, service_environment

pytestmark = [pytest.mark.slow, pytest.mark.postgres, pytest.mark.timeout(300)]

TOKEN = "compose-equivalent-token"
LEASE_SECONDS = 4
SHELL_ENV = {
    "POSTGRES_PASSWORD": "unused-with-trust-auth",
    "DRIVETUNE_API_TOKEN": TOKEN,
    "DRIVETUNE_LEASE_SECONDS": str(LEASE_SECONDS),
    "DRIVETUNE_HEARTBEAT_SECONDS": "0.5",
}
BUDGET = 30000
"""Evaluations per run: about 2.3 s of computation on a Zen 4, beside the 0.5 s heartbeat."""
SPEC = {
    "problem": {"structure": 1},
    "optimizer": {"name": "bioa", "config": {}},
    "budget": {"max_evals": BUDGET},
    "runs": 12,
    "seed": 2026,
    "name": "compose-equivalent",
}
API = "/api/v1"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def ready(base: str, api: ServiceProcess) -> bool:
    assert api.process is not None and api.process.poll() is None, api.log
    try:
        return httpx.get(f"{base}/readyz", timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


def found_running(engine: Any, pids: dict[int, ServiceProcess], into: list[Run]) -> bool:
    """Put into ``into`` a run in mid-computation on one of ``pids``: it has heartbeaten, and
    at most half its budget is spent, so that it cannot finish before the kill that follows.

    (With 6,000 evaluations, about 0.45 s of computation on a Zen 4, the first heartbeat
    with progress came at 53-86 % of the run, and a fresh-clone CI run killed a worker that had
    just stored its run: no run took a second attempt.)
    """
    half = BUDGET // 2
    with read_session(engine) as session:
        runs = session.execute(
            select(Run).where(
                Run.status == "running",
                Run.progress_iteration.is_not(None),
                Run.progress_nfev <= half,
            )
        ).scalars()
        into += [r for r in runs if r.lease_owner and int(r.lease_owner.split(":")[1]) in pids]
    return bool(into)


def test_compose_services_as_processes_lose_and_duplicate_nothing_when_a_worker_is_killed(
    fresh_postgres_database: str, tmp_path: Path
) -> None:
    compose = load_compose()
    composed_url = make_url(
        service_environment(compose, "worker", SHELL_ENV)["DRIVETUNE_DATABASE_URL"]
    )
    local_url = make_url(fresh_postgres_database)
    assert composed_url.drivername == local_url.drivername  # same driver, local address
    overrides = {"DRIVETUNE_DATABASE_URL": fresh_postgres_database}

    def service(name: str, kind: str, **options: str) -> ServiceProcess:
        return ServiceProcess.of(
            compose,
            kind,
            name=name,
            shell_env=SHELL_ENV,
            overrides=overrides,
            options=options,
            log_dir=tmp_path,
        )

    started: list[ServiceProcess] = []
    engine = make_engine(fresh_postgres_database)
    try:
        migrate = service("migrate", "migrate").start()
        started.append(migrate)
        assert migrate.wait(120) == 0, migrate.log
        assert is_current(engine)

        port = free_port()
        api = service("api", "api", host="127.0.0.1", port=str(port)).start()
        workers = [service(f"worker-{n}", "worker").start() for n in (1, 2, 3)]
        started += [api, *workers]
        base = f"http://127.0.0.1:{port}"
        wait_until(lambda: ready(base, api), 90, "the API to be ready")
        serving = rf"serving {re.escape(base)} with .*\b0 worker process\(es\)"
        assert re.search(serving, api.log), api.log  # the API alone, no embedded workers

        with httpx.Client(base_url=base + API, timeout=30) as http:
            assert http.post("/studies", json=SPEC).status_code == 401  # the token is required
            response = http.post(
                "/studies", json=SPEC, headers={"Authorization": f"Bearer {TOKEN}"}
            )
            assert response.status_code == 202, response.text
            study_id = response.json()["id"]
            assert response.headers["Location"].endswith(f"/studies/{study_id}")

            pids = {worker.pid: worker for worker in workers}
            found: list[Run] = []
            wait_until(lambda: found_running(engine, pids, found), 120, "a run mid-computation")
            victim_run = found[0]
            victim = pids[int(victim_run.lease_owner.split(":")[1])]
            assert victim.stop(signal.SIGKILL, timeout=10) == -signal.SIGKILL

            def study() -> dict[str, Any]:
                return http.get(f"/studies/{study_id}").json()

            wait_until(lambda: study()["status"] == "succeeded", 200, "the study to finish")
            stored = study()
            items = http.get(f"/studies/{study_id}/runs", params={"limit": 100}).json()["items"]
            details = [http.get(f"/runs/{item['id']}").json() for item in items]

        survivors = [worker for worker in workers if worker is not victim]
        assert [worker.stop() for worker in survivors] == [0, 0]  # SIGTERM: clean exit
        assert api.stop() == 0
    finally:
        for process in started:
            if process.process is not None and process.process.poll() is None:
                process.process.kill()
                process.process.wait()

    # all 12 results, each stored once; only the killed worker's run took a second attempt
    assert sorted(item["index"] for item in items) == list(range(12))
    assert {item["status"] for item in items} == {"succeeded"}
    attempts = {item["index"]: item["attempts"] for item in items}
    assert attempts.pop(victim_run.index) == 2 and set(attempts.values()) == {1}
    with read_session(engine) as session:
        assert session.execute(select(func.count()).select_from(Run)).scalar_one() == 12
        taken_over = session.get(Run, victim_run.id)
        assert taken_over is not None and taken_over.lease_owner != victim_run.lease_owner
        history_rows = session.execute(select(func.count()).select_from(RunHistory)).scalar_one()
    engine.dispose()
    logs = "\n".join(process.log for process in started)
    assert "Traceback" not in logs
    finished = re.findall(r"finished run (\d+) ", logs)
    assert sorted(map(int, finished)) == sorted(item["id"] for item in items)  # no duplicates
    assert re.findall(r"swept run (\d+) ", logs) == [str(victim_run.id)]

    # identical to a clean in-process run of the same spec
    clean = run_study_in_process(SPEC)
    by_index = {detail["index"]: detail for detail in details}
    for outcome in clean.runs:
        run = by_index[outcome.index]
        assert run["J"] == outcome.J and run["gains"] == outcome.gains
        assert (run["nfev"], run["nit"], run["seed"]) == (outcome.nfev, outcome.nit, outcome.seed)
        assert run["metrics"] == outcome.metrics.to_dict()
        assert run["stability"] == outcome.stored_stability
        history = [(h["iteration"], h["nfev"], h["best_f"]) for h in run["history"]]
        assert history == list(outcome.history)
    assert history_rows == sum(len(outcome.history) for outcome in clean.runs)
    assert stored["preferred_run_index"] == clean.preferred_run_index
    summary = clean.summary.to_dict()  # the stored form of the in-process StudySummary
    for key in ("best", "median", "worst"):
        assert stored["summary"][key] == summary[key], key
    # mean and std are sums: the queue adds the J values in the order PostgreSQL returns the
    # rows (no ORDER BY in jobs.studies._close_study), which can change the last bit
    for key in ("mean", "std"):
        assert stored["summary"][key] == pytest.approx(summary[key], rel=1e-12), key
