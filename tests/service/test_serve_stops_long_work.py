"""A real ``drivetune serve`` stops the longest work a study may ask for (issue 27).

One iteration of the study is minutes of one core; cancel and SIGTERM used to wait for its end
(SIGTERM killed the worker after 30 s and serve exited 1).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import httpx
import pytest

from tests.helpers.service import WRITE
from testsupport.process import ServeProcess
from testsupport.stopping import (
    API,
    ENV,
    seconds_until_idle,
    stored_runs,
    submit_and_wait_running,
    worker_pids,
)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_cancel_of_the_longest_study_leaves_the_workers_idle(tmp_path: Path) -> None:
    server = ServeProcess(tmp_path / "data", workers=2, env=ENV)
    url = server.start()
    try:
        study_id = submit_and_wait_running(url, runs=2)
        time.sleep(3.0)  # well inside the first iteration
        cancelled = time.monotonic()
        response = httpx.post(f"{url}{API}/studies/{study_id}/cancel", headers=WRITE, timeout=30.0)
        assert response.status_code == 200
        # the iteration has minutes left; the workers stop at their next chunk. The 2 s target
        # is bench/stop_latency.py's: this machine may be shared, so only "long before the end
        # of the iteration" is asserted here (seconds_until_idle fails after 30 s).
        seconds_until_idle(worker_pids(server), since=cancelled, timeout=30.0)
    finally:
        code = server.stop()
    assert code == 0
    assert [status for status, _ in stored_runs(tmp_path / "data")] == ["cancelled"] * 2
    assert "Traceback" not in server.log


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_sigterm_during_the_longest_study_releases_its_runs_and_exits_0(tmp_path: Path) -> None:
    server = ServeProcess(tmp_path / "data", workers=2, env=ENV)
    url = server.start()
    submit_and_wait_running(url, runs=2)
    time.sleep(3.0)
    signalled = time.monotonic()
    code = server.stop(signal.SIGTERM, timeout=60.0)
    took = time.monotonic() - signalled
    assert code == 0, server.log
    assert took < 30.0, f"serve took {took:.1f} s to stop"  # serve's shutdown_seconds (30)
    assert stored_runs(tmp_path / "data") == [("queued", 0), ("queued", 0)]
    assert "killing it" not in server.log and "Traceback" not in server.log
    log = server.log
    assert log.count("back to the queue") == 2
    assert log.rfind("back to the queue") < log.find("Shutting down"), "HTTP closed first"
