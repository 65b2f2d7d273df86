"""Reading ``docker-compose.yml`` and the ``Dockerfile`` the way Docker would, without Docker.

:func:`interpolate` implements Compose's variable substitution (``${VAR}``, ``${VAR:-default}``,
``${VAR-default}``, ``${VAR:?error}``, ``${VAR?error}``, ``$$``), so a test can resolve a
service's environment exactly as ``docker compose up`` would for a given shell environment, and
see a required variable refused. :class:`ServiceProcess` starts a service's own command as a
local process (the "compose-equivalent" test).
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from testsupport.process import drivetune_command

ROOT = Path(__file__).resolve().parents[2]
COMPOSE_FILE = ROOT / "docker-compose.yml"
DOCKERFILE = ROOT / "Dockerfile"

_VARIABLE = re.compile(
    r"\$(?:(?P<escaped>\$)|\{(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"(?:(?P<op>:?[-?])(?P<arg>[^}]*))?\}|(?P<bare>[A-Za-z_][A-Za-z0-9_]*))"
)


class MissingVariable(ValueError):
    """A ``${VAR:?error}`` variable is unset (or empty): Compose refuses to start."""


def load_compose(path: Path = COMPOSE_FILE) -> dict[str, Any]:
    """Parse the compose file (anchors and ``<<`` merge keys resolved)."""
    return yaml.safe_load(path.read_text())


def interpolate(text: str, env: Mapping[str, str]) -> str:
    """Substitute variables in ``text`` as Compose does.

    Raises
    ------
    MissingVariable
        For ``${VAR:?error}`` with VAR unset or empty, ``${VAR?error}`` with VAR unset.
    """

    def substitute(match: re.Match[str]) -> str:
        if match["escaped"]:
            return "$"
        name = match["name"] or match["bare"]
        op, arg = match["op"], match["arg"] or ""
        value = env.get(name)
        missing = value is None or (value == "" and op is not None and op.startswith(":"))
        if op in (":-", "-"):
            return arg if missing else str(value)
        if op in (":?", "?"):
            if missing:
                raise MissingVariable(f"{name}: {arg}")
            return str(value)
        return "" if value is None else value

    return _VARIABLE.sub(substitute, text)


def service_environment(
    compose: Mapping[str, Any], service: str, env: Mapping[str, str]
) -> dict[str, str]:
    """The environment ``service`` gets, for the shell environment ``env``."""
    raw = compose["services"][service].get("environment") or {}
    return {str(k): interpolate(str(v), env) for k, v in raw.items()}


def service_command(compose: Mapping[str, Any], service: str) -> list[str]:
    """The command of ``service`` as an argument list."""
    command = compose["services"][service]["command"]
    return shlex.split(command) if isinstance(command, str) else [str(a) for a in command]


def with_options(command: Sequence[str], **values: str) -> list[str]:
    """Return ``command`` with the values of existing ``--option value`` pairs replaced.

    ``with_options(cmd, port="0")`` replaces the argument after ``--port``; an option the
    command does not have is an error (the test would silently run something else).
    """
    result = list(command)
    for name, value in values.items():
        flag = f"--{name.replace('_', '-')}"
        if flag not in result:
            raise ValueError(f"{flag} is not part of {command}")
        result[result.index(flag) + 1] = value
    return result


@dataclass(frozen=True)
class Dockerfile:
    """The instructions of a Dockerfile that the tests check."""

    base_images: tuple[str, ...]
    user: str | None
    env: dict[str, str]
    volumes: tuple[str, ...]
    run: tuple[str, ...]
    cmd: tuple[str, ...]


def read_dockerfile(path: Path = DOCKERFILE) -> Dockerfile:
    """Parse ``FROM``, ``USER``, ``ENV``, ``VOLUME``, ``RUN`` and ``CMD`` (JSON form) lines."""
    import json

    logical = re.sub(r"\\\n", " ", path.read_text())
    lines = [line.strip() for line in logical.splitlines()]
    instructions = [line.split(None, 1) for line in lines if line and not line.startswith("#")]
    bases, volumes, runs, env = [], [], [], {}
    user, cmd = None, ()
    for keyword, rest in ((i[0].upper(), i[1] if len(i) > 1 else "") for i in instructions):
        if keyword == "FROM":
            bases.append(rest.split()[0])
        elif keyword == "USER":
            user = rest.strip()
        elif keyword == "ENV":
            env.update(dict(pair.split("=", 1) for pair in shlex.split(rest)))
        elif keyword == "VOLUME":
            volumes.extend(json.loads(rest))
        elif keyword == "RUN":
            runs.append(rest)
        elif keyword == "CMD":
            cmd = tuple(json.loads(rest))
    return Dockerfile(tuple(bases), user, env, tuple(volumes), tuple(runs), cmd)


@dataclass
class ServiceProcess:
    """One compose service's command running as a local process, its output in a log file."""

    name: str
    argv: list[str]
    env: dict[str, str]
    log_path: Path
    process: subprocess.Popen[bytes] | None = field(default=None, repr=False)

    @classmethod
    def of(
        cls,
        compose: Mapping[str, Any],
        service: str,
        *,
        name: str,
        shell_env: Mapping[str, str],
        overrides: Mapping[str, str],
        options: Mapping[str, str] | None = None,
        log_dir: Path,
    ) -> ServiceProcess:
        """The process of ``service``: its command (``drivetune`` = this environment's script,
        ``options`` replaced) with its interpolated environment plus ``overrides``."""
        command = with_options(service_command(compose, service), **(options or {}))
        if command[0] != "drivetune":
            raise ValueError(f"{service} does not run drivetune: {command}")
        env = {
            **os.environ,
            **service_environment(compose, service, shell_env),
            **overrides,
        }
        return cls(name, [*drivetune_command(), *command[1:]], env, log_dir / f"{name}.log")

    def start(self) -> ServiceProcess:
        """Start the process."""
        with self.log_path.open("wb") as log:
            self.process = subprocess.Popen(
                self.argv, stdout=log, stderr=subprocess.STDOUT, env=self.env
            )
        return self

    @property
    def pid(self) -> int:
        """The process id."""
        assert self.process is not None
        return self.process.pid

    def wait(self, timeout: float) -> int:
        """Wait for the exit code."""
        assert self.process is not None
        return self.process.wait(timeout)

    def stop(self, sig: signal.Signals = signal.SIGTERM, timeout: float = 60.0) -> int:
        """Send ``sig`` (if still running) and return the exit code; SIGKILL after ``timeout``."""
        assert self.process is not None
        if self.process.poll() is None:
            self.process.send_signal(sig)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            raise

    @property
    def log(self) -> str:
        """Everything the process wrote."""
        return self.log_path.read_text(errors="replace")
