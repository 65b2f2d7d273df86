"""A real ``drivetune serve`` under abuse (issue 13): a body that never arrives, and a flood of
expensive analyses while ``/healthz`` must stay fast and CPU must go back to idle."""

from __future__ import annotations

import asyncio
import logging
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import numpy as np
import psutil
import pytest

from tests.helpers.service import API, GAINS
from testsupport.process import ServeProcess

log = logging.getLogger(__name__)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

ANALYSIS_LIMIT = 2.0  # DRIVETUNE_ANALYSIS_TIMEOUT_SECONDS of the flood test
STUDY = {
    "problem": {"structure": 1},
    "optimizer": {"name": "random"},
    "budget": {"max_evals": 100},
    "runs": 1,
}


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[ServeProcess]:
    server = ServeProcess(
        tmp_path,
        workers=0,
        env={
            "DRIVETUNE_API_TOKEN": "",
            "DRIVETUNE_BODY_TIMEOUT_SECONDS": "1",
            "DRIVETUNE_HEADER_TIMEOUT_SECONDS": "1",
            "DRIVETUNE_SSE_KEEPALIVE_SECONDS": "0.2",
            "DRIVETUNE_ANALYSIS_TIMEOUT_SECONDS": str(ANALYSIS_LIMIT),
            "DRIVETUNE_POLES_MAX_WORK": "1e12",  # admit the flood: the pool must bound it
        },
    )
    server.start()
    try:
        yield server
    finally:
        server.stop()


def _address(server: ServeProcess) -> tuple[str, int]:
    url = httpx.URL(server.url or "")
    return url.host, url.port or 80


@pytest.mark.parametrize("path", [f"{API}/studies", f"{API}/poles"])
def test_a_body_that_never_arrives_is_answered_408_and_the_connection_closed(
    serve: ServeProcess, path: str
) -> None:
    with socket.create_connection(_address(serve), timeout=10.0) as connection:
        connection.sendall(
            f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            "Content-Length: 100\r\n\r\n{".encode()
        )
        started = time.monotonic()
        received = b""
        while chunk := connection.recv(65536):  # until the server closes the connection
            received += chunk
        elapsed = time.monotonic() - started
    assert received.startswith(b"HTTP/1.1 408 "), received[:200]
    assert b"application/problem+json" in received
    assert elapsed < 5.0
    assert httpx.get(f"{serve.url}/healthz", timeout=5.0).status_code == 200


def _closed_after(connection: socket.socket, started: float) -> tuple[bytes, float]:
    """Read until the server closes ``connection``; what arrived and when, from ``started``."""
    received = b""
    try:
        while chunk := connection.recv(65536):
            received += chunk
    except ConnectionResetError:
        pass  # closed while our unread bytes were in its buffer: a reset instead of an EOF
    return received, time.monotonic() - started


def _dribble(connection: socket.socket) -> None:
    connection.sendall(b"GET /healthz HTTP/1.1\r\nHost: test\r\n")
    for byte in b"X-Slow: 1\r\n" * 2:
        connection.sendall(bytes([byte]))
        time.sleep(0.25)  # the slowness is the attack tested, not an ordering


@pytest.mark.parametrize(
    "send",
    [
        pytest.param(lambda connection: None, id="nothing"),
        pytest.param(
            lambda connection: connection.sendall(b"GET /healthz HTTP/1.1\r\nHost: te"),
            id="half a head",
        ),
        pytest.param(_dribble, id="a head dribbled byte by byte"),
    ],
)
def test_a_request_head_that_never_completes_has_its_connection_closed(
    serve: ServeProcess, send: Callable[[socket.socket], None]
) -> None:
    """Slowloris: without a deadline for the request head, every such connection is held
    forever (uvicorn arms none), until the server runs out of descriptors."""
    with socket.create_connection(_address(serve), timeout=15.0) as connection:
        started = time.monotonic()
        try:
            send(connection)
        except OSError:
            pass  # the server may close the connection while the head is still dribbling
        received, elapsed = _closed_after(connection, started)
    assert received == b""
    assert elapsed < 4.0  # DRIVETUNE_HEADER_TIMEOUT_SECONDS=1, however slowly the bytes come
    assert httpx.get(f"{serve.url}/healthz", timeout=5.0).status_code == 200


def test_the_head_deadline_does_not_cut_a_long_response_or_a_kept_alive_connection(
    serve: ServeProcess,
) -> None:
    """The deadline covers the head only: a progress stream that goes on for three deadlines,
    then two requests on one kept-alive connection with a pause between them, all answered."""
    with httpx.Client(base_url=serve.url or "", timeout=30.0) as http:
        study = http.post(f"{API}/studies", json=STUDY).raise_for_status().json()  # stays queued
        started = time.monotonic()
        late_chunks = 0
        with http.stream("GET", f"{API}/studies/{study['id']}/events") as stream:
            assert stream.status_code == 200
            for _chunk in stream.iter_bytes():
                if time.monotonic() - started > 1.5:  # after the 1 s head deadline
                    late_chunks += 1
                if time.monotonic() - started > 3.0:
                    break
        assert late_chunks >= 2  # keep-alive comments every 0.2 s kept arriving
        assert http.get("/healthz").status_code == 200
        time.sleep(0.6)  # idle on the kept-alive connection, below the head deadline
        assert http.get("/healthz").status_code == 200


def _tree_cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system) used so far by ``pid`` and every live descendant."""
    root = psutil.Process(pid)
    total = 0.0
    for process in [root, *root.children(recursive=True)]:
        try:
            times = process.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += times.user + times.system
    return total


PROBER = """
import socket, sys, time
host, port, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
connection = socket.create_connection((host, port))
request = f"GET /healthz HTTP/1.1\\r\\nHost: {host}\\r\\n\\r\\n".encode()
until = time.monotonic() + seconds
while time.monotonic() < until:
    started = time.perf_counter()
    connection.sendall(request)
    data = b""
    while not (b"\\r\\n\\r\\n" in data and data.endswith(b"}")):
        data += connection.recv(4096)
    assert data.startswith(b"HTTP/1.1 200"), data
    print(1000.0 * (time.perf_counter() - started), flush=True)
    time.sleep(0.02)
"""
"""A separate process polls ``/healthz`` (minimal client, one connection), so the latencies are
the server's, not this process's event loop busy with the flood."""


async def _flood(url: str, clients: int, seconds: float) -> dict[int, int]:
    """``clients`` clients posting expensive poles requests back to back for ``seconds`` (after
    a 503 they wait its ``Retry-After``... in part: 0.5 s); then every client leaves at once,
    their connections closed mid-request. Returns the analyses' statuses."""
    expensive = {
        "structure": 3,
        "delay": "transport",
        "gains": {**GAINS[3], "td": 0.75},  # 1510 states: seconds of eigenvalues per request
    }
    statuses: dict[int, int] = {}

    async def client() -> None:
        async with httpx.AsyncClient(base_url=url, timeout=60.0) as http:
            while True:
                response = await http.post(f"{API}/poles", json=expensive)
                statuses[response.status_code] = statuses.get(response.status_code, 0) + 1
                if response.status_code == 503:
                    await asyncio.sleep(0.5)

    tasks = [asyncio.ensure_future(client()) for _ in range(clients)]
    await asyncio.sleep(seconds)
    for task in tasks:
        task.cancel()  # the clients leave mid-request
    await asyncio.gather(*tasks, return_exceptions=True)
    return statuses


def test_a_flood_of_expensive_analyses_leaves_healthz_fast_and_cpu_idle_after(
    serve: ServeProcess,
) -> None:
    assert serve.url is not None
    warm = httpx.post(
        f"{serve.url}{API}/poles",
        json={"structure": 3, "delay": "transport", "gains": {**GAINS[3], "td": 0.01}},
        timeout=60.0,
    )  # the analysis processes' server is up
    assert warm.status_code == 200, warm.text
    host, port = _address(serve)
    prober = subprocess.Popen(
        [sys.executable, "-c", PROBER, host, str(port), "6.5"], stdout=subprocess.PIPE, text=True
    )
    assert prober.stdout is not None
    first = prober.stdout.readline()  # the prober is connected and has had its first answer
    statuses = asyncio.run(_flood(serve.url, clients=32, seconds=6.0))
    left = time.monotonic()
    output, _ = prober.communicate(timeout=30)
    assert prober.returncode == 0
    health = [float(line) for line in (first + output).split()]
    assert statuses.get(503, 0) > 0, statuses  # the pool was full and said so
    assert set(statuses) <= {200, 503}, statuses
    p99 = float(np.percentile(health, 99))
    assert len(health) > 50 and p99 < 100.0, f"/healthz p99 {p99:.1f} ms over {len(health)}"
    # Within the per-request limit of the clients leaving, the analyses have stopped: the
    # sleeps are that limit elapsing and the window the idle CPU is measured over.
    time.sleep(max(0.0, left + ANALYSIS_LIMIT - time.monotonic()))
    before = _tree_cpu_seconds(serve.pid)
    time.sleep(2.0)
    busy = (_tree_cpu_seconds(serve.pid) - before) / 2.0
    log.info("flood: %s; /healthz p99 %.1f ms over %d; CPU after %.1f%%", statuses, p99,
             len(health), 100 * busy)  # fmt: skip
    assert busy < 0.1, f"serve still uses {busy:.0%} of a core after the clients left"
