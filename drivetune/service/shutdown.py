"""The stop order of ``drivetune serve``: workers first, then HTTP (issue 27).

On SIGTERM or SIGINT the embedded workers are stopped before the HTTP side shuts down: they stop
claiming, end their current chunk of work and release their runs back to the queue (or store a
result they had just computed), and only then does uvicorn close its listening socket and its
connections. Meanwhile the API keeps answering, so a client watching a study sees its runs go
back to ``queued`` rather than a refused connection.

:class:`WorkersFirstServer` does this for one API process (uvicorn's ``Server``: the wait runs
in a thread, the event loop keeps serving); :class:`WorkersFirstMultiprocess` for several
(uvicorn's process supervisor: its children serve while its main thread waits).
"""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Callable

import uvicorn
from uvicorn.supervisors import Multiprocess

StopWorkers = Callable[[], bool]
"""Stops the workers and waits for them; True when every one exited cleanly."""


class WorkersOnce:
    """Calls ``stop_workers`` once, remembering its answer (a signal, then the ``finally``)."""

    def __init__(self, stop_workers: StopWorkers) -> None:
        self._stop_workers = stop_workers
        self.clean: bool | None = None

    def __call__(self) -> bool:
        if self.clean is None:
            self.clean = self._stop_workers()
        return self.clean


class WorkersFirstServer(uvicorn.Server):
    """uvicorn's server, stopping the workers before its own shutdown.

    Parameters
    ----------
    config
        The uvicorn configuration.
    stop_workers
        Stops the workers and waits for them (run in a thread; the API serves meanwhile).
    before_http_shutdown
        Called in the event loop once the workers stopped, before the connections close (the
        app ends its progress streams, which would otherwise hold uvicorn's graceful wait).
    """

    def __init__(
        self,
        config: uvicorn.Config,
        stop_workers: WorkersOnce,
        before_http_shutdown: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(config)
        self.workers = stop_workers
        self.before_http_shutdown = before_http_shutdown

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        """Stop the workers, then close the listening socket and the connections."""
        await asyncio.to_thread(self.workers)
        if self.before_http_shutdown is not None:
            self.before_http_shutdown()
        await super().shutdown(sockets)


class WorkersFirstMultiprocess(Multiprocess):
    """uvicorn's process supervisor, stopping the workers before it stops its API processes.

    Parameters
    ----------
    config, sockets
        As for :class:`uvicorn.supervisors.Multiprocess`.
    stop_workers
        Stops the workers and waits for them (the API processes serve meanwhile).
    """

    def __init__(
        self, config: uvicorn.Config, sockets: list[socket.socket], stop_workers: WorkersOnce
    ) -> None:
        super().__init__(config, sockets=sockets)
        self.workers = stop_workers

    def handle_int(self) -> None:
        """SIGINT: the workers first, then uvicorn's own handling."""
        self.workers()
        super().handle_int()

    def handle_term(self) -> None:
        """SIGTERM: the workers first, then uvicorn's own handling."""
        self.workers()
        super().handle_term()
