"""``drivetune serve``'s safety checks: loopback unless a token is set; the database it uses."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from drivetune.service.serve import (
    ServeError,
    bind_socket,
    check_bind_allowed,
    is_loopback,
    resolve_database_url,
)
from testsupport.process import drivetune_command


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.2", "::1", "[::1]", "localhost"])
def test_loopback_addresses(host: str) -> None:
    assert is_loopback(host)


@pytest.mark.parametrize(
    "host", ["0.0.0.0", "::", "192.168.1.10", "10.0.0.1", "no-such-host.invalid"]
)
def test_non_loopback_addresses(host: str) -> None:
    assert not is_loopback(host)


def test_a_non_loopback_host_needs_a_token() -> None:
    with pytest.raises(ServeError, match="DRIVETUNE_API_TOKEN"):
        check_bind_allowed("0.0.0.0", None)
    check_bind_allowed("0.0.0.0", STRONG_TOKEN)  # allowed with a strong token
    check_bind_allowed("127.0.0.1", None)


STRONG_TOKEN = "f3b1c9e07a5d4c2b8e6f1a0d9c7b5e3a"  # 32 hex characters, as openssl rand -hex 16


@pytest.mark.parametrize(
    ("token", "reason"),
    [
        ("x", "1 characters, fewer than 32"),
        ("a-token", "7 characters"),
        ("f3b1c9e07a5d4c2b8e6f1a0d9c7b5e3", "31 characters"),
        ("ab" * 32, "2 distinct characters, fewer than 10"),
    ],
)
def test_a_non_loopback_host_needs_a_strong_token(token: str, reason: str) -> None:
    with pytest.raises(ServeError, match="too weak") as refused:
        check_bind_allowed("0.0.0.0", token)
    assert reason in str(refused.value)
    check_bind_allowed("127.0.0.1", token)  # loopback: any token will do


def test_serve_refuses_a_non_loopback_host_without_a_token(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            *drivetune_command(),
            "serve",
            "--host",
            "0.0.0.0",
            "--port",
            "0",
            "--data-dir",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": "/usr/bin:/bin", "DRIVETUNE_API_TOKEN": ""},
    )
    assert done.returncode == 2
    assert "refusing to listen on a non-loopback address without DRIVETUNE_API_TOKEN" in done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []  # refused before migrating anything


def test_a_busy_port_is_refused_before_anything_starts() -> None:
    first = bind_socket("127.0.0.1", 0)
    try:
        port = first.getsockname()[1]
        with pytest.raises(ServeError, match=f"127.0.0.1:{port}"):
            bind_socket("127.0.0.1", port)
    finally:
        first.close()


def test_database_url_precedence(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DRIVETUNE_DATABASE_URL", raising=False)
    assert (
        resolve_database_url(None, tmp_path) == f"sqlite:///{tmp_path.resolve()}/drivetune.sqlite"
    )
    monkeypatch.setenv("DRIVETUNE_DATABASE_URL", "postgresql+psycopg://db/x")
    assert resolve_database_url(None, tmp_path) == "postgresql+psycopg://db/x"
    assert resolve_database_url("sqlite:///other.sqlite", tmp_path) == "sqlite:///other.sqlite"
