"""A real ``drivetune serve`` busy with the longest work a study may ask for, and its stop.

Shared by ``tests/service/test_serve_stops_long_work.py`` and ``bench/stop_latency.py``: a study
at the largest population (:data:`~drivetune.optimizers.MAX_POPULATION`) on the longest horizon
(20 s at Ts = 1e-5, 2·10^6 samples), one iteration of which is many minutes of one core.
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import httpx
import psutil  # type: ignore[import-untyped]  # no stubs pinned
from sqlalchemy import create_engine, select

from drivetune.jobs.models import Run
from drivetune.optimizers import MAX_POPULATION
from testsupport.process import ServeProcess
from testsupport.waiting import wait_until

API = "/api/v1"
ENV = {"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_POLL_SECONDS": "0.2"}
_STARTED = re.compile(r"drivetune\.jobs\.worker: worker [^:\s]+:(\d+):\w+ started")


def long_study(runs: int) -> dict[str, Any]:
    """``runs`` runs of one iteration of MAX_POPULATION candidates at 2·10^6 samples each."""
    return {
        "problem": {"structure": 1, "scenario": {"horizon": 20.0, "Ts": 1e-5}},
        "optimizer": {"name": "random", "config": {"batch_size": MAX_POPULATION}},
        "budget": {"max_evals": MAX_POPULATION},
        "runs": runs,
        "seed": 27,
    }


def worker_pids(server: ServeProcess) -> list[int]:
    """Process ids of the workers ``serve`` started (from their start lines)."""
    return [int(m.group(1)) for line in server.lines if (m := _STARTED.search(line))]


def submit_and_wait_running(url: str, runs: int, timeout: float = 120.0) -> int:
    """Submit :func:`long_study` and wait until ``runs`` of its runs compute; its id."""
    response = httpx.post(f"{url}{API}/studies", json=long_study(runs), timeout=30.0)
    response.raise_for_status()
    study_id = int(response.json()["id"])

    def running() -> bool:
        items = httpx.get(f"{url}{API}/studies/{study_id}/runs", timeout=30.0).json()["items"]
        return sum(r["status"] == "running" for r in items) == runs

    wait_until(running, timeout, "the runs to start")
    return study_id


def seconds_until_idle(
    pids: list[int], since: float, timeout: float = 30.0, window: float = 0.2
) -> float:
    """Seconds from ``since`` (a ``time.monotonic()``) until every process in ``pids`` uses
    < 10 % of a core over ``window`` seconds: the start of the first such window."""
    processes = [psutil.Process(pid) for pid in pids]
    while time.monotonic() - since < timeout:
        before = [sum(p.cpu_times()[:2]) for p in processes]
        began = time.monotonic()
        time.sleep(window)
        used = [sum(p.cpu_times()[:2]) - b for p, b in zip(processes, before, strict=True)]
        if max(used) < 0.1 * window:
            return began - since
    raise TimeoutError(f"workers {pids} still busy after {timeout} s")


def stored_runs(data_dir: Path) -> list[tuple[str, int]]:
    """(status, attempts) of every stored run of ``serve``'s SQLite database, by id."""
    engine = create_engine(f"sqlite:///{data_dir / 'drivetune.sqlite'}")
    try:
        with engine.connect() as connection:
            rows = connection.execute(select(Run.status, Run.attempts).order_by(Run.id)).all()
    finally:
        engine.dispose()
    return [(str(status), int(attempts)) for status, attempts in rows]
