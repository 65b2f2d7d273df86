"""Progress streams that cannot starve the API (issue 27): one database poll per study however
many subscribers, caps answered 503 + Retry-After by a real ``serve``, and streams closed
cleanly (no traceback, no 5 s wait) when ``serve`` is stopped."""

from __future__ import annotations

import asyncio
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from drivetune.jobs import migrate
from drivetune.jobs.db import make_engine
from drivetune.service.api import events
from drivetune.service.api.deps import Database
from drivetune.service.api.events import ProgressHub
from drivetune.service.api.routes.health import healthz
from tests.helpers.service import API, PROBLEM_JSON
from testsupport.process import ServeProcess

STUDY = {
    "problem": {"structure": 1},
    "optimizer": {"name": "random"},
    "budget": {"max_evals": 100},
    "runs": 1,
}


def _queued_study(url: str) -> int:
    from fastapi.testclient import TestClient

    from drivetune.service.api import create_app

    with TestClient(create_app(url)) as client:
        created = client.post(f"{API}/studies", json=STUDY)
        assert created.status_code == 202, created.text
        return int(created.json()["id"])


def test_a_thousand_subscribers_of_one_study_cost_one_poll(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    url = f"sqlite:///{tmp_path / 'hub.sqlite'}"
    migrate.upgrade(url)
    study_id = _queued_study(url)
    engine = make_engine(url)
    polls: list[int] = []
    real_read = events.read_snapshot

    def counting_read(database: Database, study: int) -> Any:
        polls.append(study)
        return real_read(database, study)

    monkeypatch.setattr(events, "read_snapshot", counting_read)
    hub = ProgressHub(Database.on(engine), poll_seconds=0.05, max_streams=2000, max_per_client=2000)

    async def scenario() -> tuple[int, int, list[bytes]]:
        streams = [
            await hub.open(study_id, f"client-{i % 7}", keepalive_seconds=60, max_seconds=60)
            for i in range(1000)
        ]
        firsts = [await stream.__anext__() for stream in streams]  # retry:
        firsts = [await stream.__anext__() for stream in streams]  # the first progress event
        assert hub.open_streams == 1000 and hub.polled_studies == 1
        await asyncio.sleep(1.0)  # 20 poll intervals, nothing changes: nobody is woken
        during = len(polls)
        hub.close()
        ends = [await stream.__anext__() for stream in streams]
        for stream in streams:
            with pytest.raises(StopAsyncIteration):
                await stream.__anext__()
        return during, hub.open_streams, [firsts[0], ends[0]]

    try:
        during, left, (first, end) = asyncio.run(scenario())
    finally:
        engine.dispose()
    assert b"event: progress" in first and b"shutting down" in end
    assert 1 <= during <= 1 + 1.0 / 0.05 + 2, polls  # one feed: ~20 polls, not 20,000
    assert left == 0


def test_healthz_runs_in_the_event_loop_without_a_thread() -> None:
    assert asyncio.iscoroutinefunction(healthz)
    assert asyncio.run(healthz()).status == "ok"


# --- a real serve ----------------------------------------------------------------------------


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[ServeProcess]:
    server = ServeProcess(
        tmp_path,
        workers=0,
        env={
            "DRIVETUNE_API_TOKEN": "",
            "DRIVETUNE_SSE_MAX_STREAMS": "5",
            "DRIVETUNE_SSE_MAX_STREAMS_PER_CLIENT": "3",
            "DRIVETUNE_SSE_KEEPALIVE_SECONDS": "0.5",
        },
    )
    with server:
        yield server


class _Stream:
    """One open event stream, read in a thread until the server closes it."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.status: int | None = None
        self.headers: httpx.Headers | None = None
        self.text = ""
        self.opened = threading.Event()
        self.closed = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            with httpx.stream("GET", self.url, timeout=httpx.Timeout(10.0, read=60.0)) as response:
                self.status, self.headers = response.status_code, response.headers
                self.opened.set()
                for chunk in response.iter_text():
                    self.text += chunk
                    if self._stop:
                        return
        except httpx.HTTPError as exc:
            self.text += f"\n<{type(exc).__name__}>"
        finally:
            self.opened.set()
            self.closed.set()

    def stop(self) -> None:
        self._stop = True


def _open_streams(serve: ServeProcess, count: int) -> tuple[str, list[_Stream]]:
    """Submit a study (it stays queued: no workers) and open ``count`` streams of it."""
    created = httpx.post(f"{serve.url}{API}/studies", json=STUDY, timeout=30)
    assert created.status_code == 202, created.text
    url = f"{serve.url}{API}/studies/{created.json()['id']}/events"
    streams = [_Stream(url) for _ in range(count)]
    for stream in streams:
        assert stream.opened.wait(20) and stream.status == 200
    return url, streams


@pytest.mark.slow
def test_stream_caps_answer_503_with_retry_after(serve: ServeProcess) -> None:
    url, streams = _open_streams(serve, 3)
    refused = httpx.get(url, timeout=10)
    assert refused.status_code == 503 and refused.headers["Retry-After"] == "5"
    assert refused.headers["content-type"].startswith(PROBLEM_JSON)
    assert "DRIVETUNE_SSE_MAX_STREAMS_PER_CLIENT" in refused.json()["detail"]
    # the reads and the probes are not affected
    assert httpx.get(f"{serve.url}/healthz", timeout=5).status_code == 200
    assert httpx.get(url.removesuffix("/events"), timeout=5).status_code == 200
    # a closed stream frees its place
    streams[0].stop()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        again = _Stream(url)
        assert again.opened.wait(20)
        if again.status == 200:
            break
        time.sleep(0.3)
    assert again.status == 200
    assert serve.log.count("refusing progress streams") == 1  # one line per episode


@pytest.mark.slow
def test_sigterm_closes_open_streams_at_once_without_tracebacks(serve: ServeProcess) -> None:
    url, streams = _open_streams(serve, 3)
    time.sleep(0.5)
    started = time.monotonic()
    assert serve.stop(signal.SIGTERM, timeout=30) == 0
    elapsed = time.monotonic() - started
    for stream in streams:
        assert stream.closed.wait(5)
        assert "server shutting down; reconnect to continue" in stream.text, stream.text
    assert elapsed < 4.0, (elapsed, serve.log)  # uvicorn's grace period is 5 s
    assert "Traceback" not in serve.log and "ERROR" not in serve.log, serve.log
    assert "closing 3 progress stream(s) for shutdown" in serve.log
