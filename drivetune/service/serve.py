"""``drivetune serve``: migrations, the API (uvicorn, in this process) and N worker processes.

Start-up order: refuse a non-loopback address without a token, apply the migrations, bind the
listening socket (so a busy port fails before anything else starts), start the workers with the
jobs layer's supervisor (:class:`drivetune.jobs.supervisor.Supervisor`, which restarts a worker
that dies and tells ``/readyz`` how many are alive), then serve HTTP in the main thread.
SIGINT/SIGTERM stop the workers first (:mod:`drivetune.service.shutdown`): each gets one
SIGTERM from here, stops claiming, ends its current chunk of work (:mod:`drivetune.jobs.chunks`,
well under a second of a core) and releases its run back to the queue without using an attempt,
or stores the result it was finishing; one still running after ``shutdown_seconds`` is killed.
Then uvicorn closes the listening socket and gives open connections 5 s. Workers run at a lower
CPU priority, so the API stays responsive while they compute.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import signal
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from drivetune.jobs import migrate
from drivetune.jobs.errors import DatabaseConfigurationError
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.jobs.supervisor import Supervisor, WorkerCounts
from drivetune.service.settings import ServiceSettings, get_service_settings
from drivetune.service.worker_status import write_counts

log = logging.getLogger(__name__)

DATABASE_FILE = "drivetune.sqlite"


class ServeError(ValueError):
    """``serve`` refuses to start; the message says why."""


@dataclass(frozen=True)
class ServeOptions:
    """What ``drivetune serve`` was asked to do.

    Attributes
    ----------
    host, port
        Listening address; port 0 picks a free port.
    database_url
        SQLAlchemy URL; see :func:`resolve_database_url` when None.
    workers
        Embedded worker processes; None means one per CPU core, 0 none (external workers).
    data_dir
        Directory of the default SQLite database.
    worker_nice
        Niceness added to the worker processes (0 keeps the API's priority).
    shutdown_seconds
        How long workers get to release their runs before they are killed.
    access_log
        Log one line per HTTP request.
    api_processes
        HTTP server processes sharing the listening socket; 1 serves in this process. More
        than one run in children that read their settings from the environment (uvicorn's
        process supervisor, which restarts a child that dies).
    """

    host: str = "127.0.0.1"
    port: int = 8000
    database_url: str | None = None
    workers: int | None = None
    data_dir: Path = Path("data")
    worker_nice: int = 10
    shutdown_seconds: float = 30.0
    access_log: bool = False
    api_processes: int = 1


def is_loopback(host: str) -> bool:
    """Return True when every address ``host`` resolves to is a loopback address."""
    name = host.strip("[]")
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(name, None)
    except socket.gaierror:
        return False
    return bool(infos) and all(ipaddress.ip_address(info[4][0]).is_loopback for info in infos)


MIN_TOKEN_LENGTH = 32
"""Shortest bearer token accepted for an address other machines reach."""
MIN_TOKEN_DISTINCT = 10
"""Fewest distinct characters in such a token (``aaaa…`` or ``1212…`` is not a secret)."""


def token_weakness(token: str) -> str | None:
    """Why ``token`` is too weak to guard an address other machines reach, or None.

    The bar: at least :data:`MIN_TOKEN_LENGTH` characters of which at least
    :data:`MIN_TOKEN_DISTINCT` distinct — what ``openssl rand -hex 32`` (64 characters) or
    ``python -c "import secrets; print(secrets.token_urlsafe(32))"`` (43) give, about 256 bits.
    """
    if len(token) < MIN_TOKEN_LENGTH:
        return f"it has {len(token)} characters, fewer than {MIN_TOKEN_LENGTH}"
    if len(set(token)) < MIN_TOKEN_DISTINCT:
        return f"it has {len(set(token))} distinct characters, fewer than {MIN_TOKEN_DISTINCT}"
    return None


def check_bind_allowed(host: str, token: str | None) -> None:
    """Refuse a non-loopback address unless writes need a strong token.

    Raises
    ------
    ServeError
        When ``host`` is reachable from other machines and no token is configured, or one
        :func:`token_weakness` refuses.
    """
    if is_loopback(host):
        return
    if token is None:
        raise ServeError(
            f"--host {host}: refusing to listen on a non-loopback address without "
            "DRIVETUNE_API_TOKEN (anyone could submit studies); set a token or use 127.0.0.1"
        )
    weakness = token_weakness(token)
    if weakness is not None:
        raise ServeError(
            f"--host {host}: DRIVETUNE_API_TOKEN is too weak for a non-loopback address: "
            f"{weakness}; generate one with `openssl rand -hex 32`"
        )


def resolve_database_url(database_url: str | None, data_dir: Path) -> str:
    """Return ``--db``, else ``DRIVETUNE_DATABASE_URL``, else SQLite in ``data_dir``."""
    if database_url:
        return database_url
    if os.environ.get("DRIVETUNE_DATABASE_URL"):
        return os.environ["DRIVETUNE_DATABASE_URL"]
    return f"sqlite:///{(data_dir / DATABASE_FILE).resolve()}"


def bind_socket(host: str, port: int) -> socket.socket:
    """Bind and listen on ``host:port`` (IPv4 or IPv6) and return the socket.

    Raises
    ------
    ServeError
        When the address cannot be bound (port in use, unknown host).
    """
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host.strip("[]"), port, type=socket.SOCK_STREAM
        )[0]
        sock = socket.socket(family, kind, proto)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(2048)
    except OSError as exc:
        raise ServeError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.set_inheritable(True)
    return sock


def _install_stop_handlers(supervisor: Supervisor) -> None:
    def handler(signum: int, _frame: FrameType | None) -> None:
        if not supervisor.stop_requested:
            log.info("received %s: stopping", signal.Signals(signum).name)
        supervisor.stop_requested = True  # uvicorn stops itself; the workers follow in stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def serve(
    options: ServeOptions,
    *,
    job_settings: JobSettings | None = None,
    service_settings: ServiceSettings | None = None,
) -> int:
    """Run the API and its workers until SIGINT or SIGTERM.

    Parameters
    ----------
    options
        Address, database, workers.
    job_settings, service_settings
        The environment's when omitted.

    Returns
    -------
    int
        0 when everything stopped cleanly, 1 otherwise.

    Raises
    ------
    ServeError
        Before anything starts: a non-loopback host without a token, a database URL the server
        refuses (a database that is down is waited for), a port that cannot be bound.
    """
    # one function: the start and stop order is kept in one place
    import uvicorn

    from drivetune.service.api import create_app
    from drivetune.service.http_protocol import connection_limit, head_limit_protocol
    from drivetune.service.shutdown import (
        WorkersFirstMultiprocess,
        WorkersFirstServer,
        WorkersOnce,
    )

    jobs = job_settings or get_settings()
    service = service_settings or get_service_settings()
    check_bind_allowed(options.host, service.token)
    if options.workers is not None and options.workers < 0:
        raise ServeError(f"--workers: must be >= 0, got {options.workers}")
    if options.api_processes < 1:
        raise ServeError(f"--api-processes: must be >= 1, got {options.api_processes}")
    workers = options.workers if options.workers is not None else (os.cpu_count() or 1)
    url = resolve_database_url(options.database_url, options.data_dir)
    logging.getLogger("alembic").setLevel(logging.WARNING)  # one line of ours instead
    log.info("applying migrations to %s", _redacted(url))
    try:  # waits for a database that is down (one log line each way); a refused URL is fatal
        migrated = migrate.upgrade_when_reachable_unless_signalled(url)
    except DatabaseConfigurationError as exc:
        raise ServeError(str(exc)) from None
    if not migrated:
        log.info("stopped while waiting for the database")
        return 0
    sock = bind_socket(options.host, options.port)
    host, port = sock.getsockname()[:2]
    status_file = _worker_status_file()
    service = service.model_copy(update={"worker_status_file": status_file})
    common: dict[str, Any] = {
        "host": host,
        "port": port,
        "log_config": None,
        "access_log": options.access_log,
        "timeout_graceful_shutdown": 5,
        "lifespan": "on",
        "http": head_limit_protocol(
            service.header_timeout_seconds,
            service.max_head_bytes,
            service.max_headers,
            connection_limit(service.max_connections),
        ),
    }
    if options.api_processes == 1:
        app = create_app(url, job_settings=jobs, service_settings=service, tune_gc=True)
        config = uvicorn.Config(app, **common)
    else:
        os.environ["DRIVETUNE_DATABASE_URL"] = url  # the children build their app from it
        os.environ["DRIVETUNE_WORKER_STATUS_FILE"] = str(status_file)
        config = uvicorn.Config(
            "drivetune.service.api.app:create_app_from_environment",
            factory=True,
            workers=options.api_processes,
            **common,
        )
    supervisor = Supervisor.start(
        url, workers, settings=jobs, on_change=lambda counts: _publish(status_file, counts)
    )
    supervisor.renice(options.worker_nice)
    supervisor.start_watching()
    _install_stop_handlers(supervisor)

    def stop_workers() -> bool:
        if supervisor.processes:
            log.info("stopping: the workers release their runs, then HTTP closes")
        # grace 0: stop claiming now (a Ctrl-C reached the workers too; a second signal is safe,
        # their handler only starts a thread)
        return supervisor.stop(options.shutdown_seconds, grace=0.0)

    workers_stopped = WorkersOnce(stop_workers)
    log.info(
        "serving http://%s:%d with %d API process(es) and %d worker process(es)",
        _display(host),
        port,
        options.api_processes,
        workers,
    )
    try:
        if supervisor.stop_requested:  # a signal may have come during start-up
            pass
        elif options.api_processes == 1:
            WorkersFirstServer(config, workers_stopped, app.state.progress.close).run(
                sockets=[sock]
            )
        else:  # its own SIGINT/SIGTERM handling; returns once its children stopped
            WorkersFirstMultiprocess(config, [sock], workers_stopped).run()
    finally:
        sock.close()
        clean = workers_stopped()  # already done when a signal stopped the server
        status_file.unlink(missing_ok=True)
        log.info("stopped%s", "" if clean else " (some workers did not exit cleanly)")
    return 0 if clean else 1


def _publish(status_file: Path, counts: WorkerCounts) -> None:
    try:
        write_counts(status_file, counts)
    except OSError as exc:
        log.warning("cannot write the worker status to %s: %s", status_file, exc)


def _worker_status_file() -> Path:
    """A fresh file for the supervisor's worker counts (``/readyz`` reads it)."""
    descriptor, name = tempfile.mkstemp(prefix="drivetune-workers-", suffix=".json")
    os.close(descriptor)
    return Path(name)


def _redacted(url: str) -> str:
    from sqlalchemy.engine import make_url

    return make_url(url).render_as_string(hide_password=True)


def _display(host: str) -> str:
    return f"[{host}]" if ":" in host else host
