"""``drivetune serve`` started while its PostgreSQL is unreachable waits for it (one log line
when it finds it down, one when it is back), then serves; a URL the server refuses is one line
and exit 2. The outage is a TCP proxy between serve and the real server that is cut from the
start (docker-compose starting the service before its database is the everyday case)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from sqlalchemy.engine import make_url

from tests.helpers.databases import postgres_base_url
from testsupport.process import ServeProcess
from testsupport.tcp_proxy import TcpProxy, postgres_proxy
from testsupport.waiting import wait_until

pytestmark = [pytest.mark.slow, pytest.mark.postgres, pytest.mark.timeout(240)]


@pytest.fixture
def proxy() -> Iterator[TcpProxy]:
    with postgres_proxy() as tcp:
        yield tcp


def test_serve_waits_for_an_unreachable_database_then_serves(
    postgres_url: str, proxy: TcpProxy, tmp_path: Path
) -> None:
    proxy.cut()  # down before serve starts
    url = make_url(postgres_url).set(host="127.0.0.1", port=proxy.port)
    server = ServeProcess(
        tmp_path,
        workers=1,
        args=["--db", url.render_as_string(hide_password=False)],
        env={"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_DB_RETRY_SECONDS": "0.2"},
    )
    started: list[str] = []
    failure: list[BaseException] = []

    def start() -> None:
        try:
            started.append(server.start(timeout=120))
        except BaseException as exc:  # reported below, in the test's thread
            failure.append(exc)

    starter = threading.Thread(target=start, daemon=True)
    starter.start()
    try:
        wait_until(lambda: "database unavailable while" in server.log or failure, 60, "the outage")
        assert not failure, failure
        time.sleep(2.0)
        assert server._process is not None and server._process.poll() is None  # waiting
        proxy.restore()
        starter.join(120)
        assert not failure, failure
        assert httpx.get(f"{started[0]}/readyz").json()["status"] == "ready"
    finally:
        code = server.stop()
    assert code == 0
    assert server.log.count("database unavailable while applying the migrations") == 1
    assert server.log.count("database reachable again after") == 1
    assert "Traceback" not in server.log


def test_serve_exits_2_on_a_database_that_does_not_exist(tmp_path: Path) -> None:
    url = make_url(postgres_base_url()).set(database=f"nosuch_{uuid.uuid4().hex[:8]}")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "drivetune.cli",
            "serve",
            "--port",
            "0",
            "--workers",
            "0",
            "--data-dir",
            str(tmp_path),
            "--db",
            url.render_as_string(hide_password=False),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    (line,) = [line for line in done.stderr.splitlines() if "error" in line]
    assert line.startswith("drivetune serve: error: ") and "does not exist" in line
    assert "Traceback" not in done.stderr
