"""Load shedding (issue 27): a bounded backlog answered 503 + Retry-After when full, waiting
requests of clients that left never computed, and a connection limit below the file
descriptors, answered 503 and logged once."""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest

from drivetune.service.api.admission import Admission
from drivetune.service.http_protocol import FD_RESERVE, connection_limit
from tests.helpers.service import API, PROBLEM_JSON
from testsupport.process import ServeProcess


def _scope(path: str = "/api/v1/studies", method: str = "GET") -> dict[str, Any]:
    return {"type": "http", "path": path, "method": method, "headers": []}


def test_a_waiting_request_whose_client_left_is_not_computed() -> None:
    computed: list[str] = []
    gate = asyncio.Event()

    async def app(scope: Any, receive: Any, send: Any) -> None:
        computed.append(scope["path"])
        await gate.wait()
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    async def scenario() -> tuple[list[int], list[str], int]:
        admission = Admission(app, max_active=1, backlog=4, wait_seconds=5.0)
        statuses: list[int] = []

        async def send(message: Any) -> None:
            if message["type"] == "http.response.start":
                statuses.append(message["status"])

        async def stays() -> Any:
            await asyncio.sleep(3600)

        leaves = asyncio.Event()

        async def leaving() -> Any:
            if not leaves.is_set():
                await leaves.wait()
            return {"type": "http.disconnect"}

        first = asyncio.create_task(admission(_scope("/first"), stays, send))
        await asyncio.sleep(0.05)
        second = asyncio.create_task(admission(_scope("/gone"), leaving, send))
        await asyncio.sleep(0.05)
        leaves.set()  # the second client disconnects while it waits
        await asyncio.wait_for(second, 2)
        gate.set()
        await asyncio.wait_for(first, 2)
        return statuses, computed, admission.dropped

    statuses, computed, dropped = asyncio.run(scenario())
    assert computed == ["/first"] and dropped == 1 and statuses == [200]


def test_a_full_backlog_and_a_long_wait_are_503_with_retry_after() -> None:
    gate = asyncio.Event()

    async def app(scope: Any, receive: Any, send: Any) -> None:
        await gate.wait()
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    async def scenario() -> list[tuple[int, dict[bytes, bytes], float]]:
        admission = Admission(app, max_active=2, backlog=3, wait_seconds=0.3)
        answers: list[tuple[int, dict[bytes, bytes], float]] = []
        started = time.monotonic()

        async def never() -> Any:
            await asyncio.sleep(3600)

        def sender() -> Any:
            async def send(message: Any) -> None:
                if message["type"] == "http.response.start":
                    headers = dict(message["headers"])
                    answers.append((message["status"], headers, time.monotonic() - started))

            return send

        tasks = [asyncio.create_task(admission(_scope(), never, sender())) for _ in range(10)]
        await asyncio.sleep(0.6)  # the 3 waiting ones time out, the 5 beyond were refused
        gate.set()
        await asyncio.wait_for(asyncio.gather(*tasks), 2)
        again: list[tuple[int, dict[bytes, bytes], float]] = []
        answers, collected = again, answers
        await asyncio.wait_for(admission(_scope(), never, sender()), 2)  # no backlog is left
        return collected + again

    answers = asyncio.run(scenario())
    statuses = [status for status, _, _ in answers]
    assert statuses.count(200) == 3 and statuses.count(503) == 8 and statuses[-1] == 200
    for status, headers, seconds in answers:
        if status == 503:
            assert headers[b"retry-after"] == b"1"
            assert headers[b"content-type"] == PROBLEM_JSON.encode()
            assert seconds < 0.5  # refused at once, or after the 0.3 s wait


def test_the_connection_limit_defaults_below_the_descriptor_limit() -> None:
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    assert connection_limit(None) == max(16, soft - FD_RESERVE)
    assert connection_limit(40) == 40


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[ServeProcess]:
    server = ServeProcess(
        tmp_path,
        workers=0,
        env={
            "DRIVETUNE_API_TOKEN": "",
            "DRIVETUNE_MAX_CONNECTIONS": "20",
            "DRIVETUNE_MAX_ACTIVE_REQUESTS": "1",
            "DRIVETUNE_REQUEST_BACKLOG": "2",
            "DRIVETUNE_BACKLOG_WAIT_SECONDS": "0.2",
        },
    )
    with server:
        yield server


@pytest.mark.slow
def test_a_real_serve_sheds_a_burst_and_recovers(serve: ServeProcess) -> None:
    """12 clients, connected beforehand, send 5 reads each at the same instant.

    Each client is made (and its connection opened) before a barrier. With a new httpx client
    per request, building it (its SSL context: 0.07 s of CPU alone, more with 12 threads under
    the GIL on a loaded machine) spaced the reads out, each was answered in milliseconds, and
    once in CI nothing was shed (every read 200, 0.2-0.3 s each, client time included).
    """
    clients = 12
    start = threading.Barrier(clients)

    def reads(_: int) -> list[tuple[int, str | None, float]]:
        with httpx.Client(base_url=serve.url or "", timeout=30) as client:
            client.get("/healthz")  # connected; /healthz is never shed
            start.wait(timeout=30)
            answers = []
            for _ in range(5):
                started = time.monotonic()
                response = client.get(f"{API}/studies?limit=200")
                retry = response.headers.get("retry-after")
                answers.append((response.status_code, retry, time.monotonic() - started))
            return answers

    with ThreadPoolExecutor(clients) as pool:
        answers = [answer for batch in pool.map(reads, range(clients)) for answer in batch]
    statuses = {status for status, _, _ in answers}
    assert statuses <= {200, 503} and 503 in statuses, answers
    assert all(retry == "1" for status, retry, _ in answers if status == 503)
    assert max(seconds for _, _, seconds in answers) < 5.0
    assert serve.log.count("shedding load") == 1, serve.log
    assert httpx.get(f"{serve.url}{API}/studies", timeout=5).status_code == 200  # recovered
    assert httpx.get(f"{serve.url}/healthz", timeout=5).status_code == 200


@pytest.mark.slow
def test_connections_beyond_the_limit_are_503_and_logged_once(serve: ServeProcess) -> None:
    url = httpx.URL(serve.url or "")
    idle = [socket.create_connection((url.host, url.port or 80)) for _ in range(25)]
    try:
        time.sleep(0.5)
        refused = []
        for connection in idle[20:]:
            connection.settimeout(5)
            answer = connection.recv(4096)
            refused.append(answer)
        assert all(answer.startswith(b"HTTP/1.1 503") for answer in refused), refused
        assert all(b"retry-after: 1" in answer for answer in refused)
    finally:
        for connection in idle:
            connection.close()
    time.sleep(0.5)
    assert httpx.get(f"{serve.url}/healthz", timeout=5).status_code == 200
    assert serve.log.count("refusing connections with 503") == 1, serve.log


def test_running_out_of_threads_is_a_503_logged_once(caplog: pytest.LogCaptureFixture) -> None:
    from fastapi import FastAPI
    from fastapi.testclient import TestClient

    from drivetune.service.api import errors

    app = FastAPI()
    errors.install_problem_handlers(app)

    @app.get("/threads")
    async def threads() -> None:
        raise RuntimeError("can't start new thread")

    @app.get("/bug")
    async def bug() -> None:
        raise RuntimeError("a bug")

    errors._out_of_threads[0] = False
    with TestClient(app, raise_server_exceptions=False) as client:
        answers = [client.get("/threads") for _ in range(3)]
        failed = client.get("/bug")
    for answer in answers:
        assert answer.status_code == 503 and answer.headers["Retry-After"] == "1"
        assert answer.json()["type"].endswith("out-of-threads")
    assert caplog.text.count("cannot start a thread") == 1
    assert failed.status_code == 500 and failed.json()["type"].endswith("internal")
