"""``drivetune serve`` as a child process: start it on a free port, wait until ready, stop it.

Used by the end-to-end tests and the load benchmark, which must exercise the real command (its
migrations, worker processes and signal handling), not an app object.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import httpx

_SERVING = re.compile(r"serving (http://\S+) with")


def drivetune_command() -> list[str]:
    """The ``drivetune`` console script of this interpreter's environment (or ``-m``)."""
    script = Path(sys.executable).with_name("drivetune")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-m", "drivetune.cli"]


class ServeProcess:
    """One ``drivetune serve`` child listening on loopback.

    Parameters
    ----------
    data_dir
        Where its SQLite database lives (unless ``args`` pass ``--db``).
    workers
        Embedded worker processes.
    args
        Extra ``serve`` arguments.
    env
        Extra environment variables.
    """

    def __init__(
        self,
        data_dir: Path,
        *,
        workers: int = 2,
        args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.data_dir = Path(data_dir)
        self.workers = workers
        self.args = list(args)
        self.env = {**os.environ, **(env or {})}
        self.lines: list[str] = []
        self.url: str | None = None
        self._process: subprocess.Popen[str] | None = None
        self._reader: threading.Thread | None = None
        self._serving = threading.Event()

    @property
    def pid(self) -> int:
        """The process id of ``serve``."""
        assert self._process is not None
        return self._process.pid

    @property
    def log(self) -> str:
        """Everything the process printed so far."""
        return "\n".join(self.lines)

    def start(self, timeout: float = 120.0) -> str:
        """Start the server and wait until ``/readyz`` answers 200; return its base URL.

        Raises
        ------
        RuntimeError
            When the process exits or is not ready within ``timeout`` seconds (with its log).
        """
        command = [
            *drivetune_command(),
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--workers",
            str(self.workers),
            "--data-dir",
            str(self.data_dir),
            *self.args,
        ]
        self._process = subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=self.env,
            start_new_session=True,  # its own process group, as in a terminal of its own
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._process.poll() is not None:
                raise RuntimeError(f"serve exited with {self._process.returncode}:\n{self.log}")
            if self._serving.wait(0.1) and self._ready():
                assert self.url is not None
                return self.url
        raise RuntimeError(f"serve not ready after {timeout} s:\n{self.log}")

    def _read(self) -> None:
        assert self._process is not None and self._process.stdout is not None
        for line in self._process.stdout:
            self.lines.append(line.rstrip("\n"))
            match = _SERVING.search(line)
            if match:
                self.url = match.group(1)
                self._serving.set()

    def _ready(self) -> bool:
        try:
            return httpx.get(f"{self.url}/readyz", timeout=2.0).status_code == 200
        except httpx.HTTPError:
            return False

    def stop(
        self, sig: signal.Signals = signal.SIGTERM, *, group: bool = False, timeout: float = 90.0
    ) -> int:
        """Send ``sig`` (to the whole process group with ``group``, like a terminal's Ctrl-C)
        and wait for the exit code."""
        assert self._process is not None
        if self._process.poll() is None:
            if group:
                os.killpg(self._process.pid, sig)
            else:
                self._process.send_signal(sig)
        try:
            code = self._process.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self._process.pid, signal.SIGKILL)
            self._process.wait()
            raise RuntimeError(f"serve did not stop within {timeout} s:\n{self.log}") from None
        if self._reader is not None:
            self._reader.join(5.0)
        return code

    def __enter__(self) -> ServeProcess:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        if self._process is not None and self._process.poll() is None:
            self.stop()
