"""Worker processes watched by their parent: started, restarted when they die, stopped.

``drivetune serve`` (its embedded workers) and ``drivetune worker --concurrency N`` both keep
their worker processes here. A worker that exits without being asked to (killed, crashed) is
started again in its slot after a backoff, with one log line for the exit and one for the
restart; its run returns to the queue when its lease expires and is recomputed identically.
"""

from __future__ import annotations

import logging
import multiprocessing.connection
import multiprocessing.process
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.runner import Executor, execute_run
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.jobs.signals import install_signal_handlers, restore_signal_handlers
from drivetune.jobs.worker import (
    start_worker_process,
    worker_process_main,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class WorkerCounts:
    """Worker processes: alive now, expected (one per slot), restarted so far."""

    alive: int
    expected: int
    restarts: int = 0


StartWorker = Callable[[str], multiprocessing.process.BaseProcess]
"""Starts one worker process with the given name."""

#: Wait before the first restart of a worker that exited unexpectedly; it doubles per restart
#: up to :data:`RESTART_MAX_SECONDS`, and starts again from here once a worker lived that long.
RESTART_FIRST_SECONDS = 0.5
RESTART_MAX_SECONDS = 30.0


class Supervisor:
    """The worker processes of one parent: started, watched, restarted, stopped.

    A worker that exits without being asked to (killed, crashed) is started again in its slot
    after a backoff (:data:`RESTART_FIRST_SECONDS`, doubling up to :data:`RESTART_MAX_SECONDS`),
    with one log line for the exit and one for the restart; its run returns to the queue when
    its lease expires. ``on_change`` gets the :class:`WorkerCounts` after every start, exit
    and restart (``serve`` publishes them for ``/readyz``).

    A Ctrl-C in a terminal reaches the whole process group, so the workers usually stop on their
    own; :meth:`stop` gives them a moment to do so and only then sends SIGTERM, once, to those
    still running (when only this process was signalled). Signalling a worker twice in quick
    succession is avoided: a second signal arriving while its handler runs can re-enter it.

    Parameters
    ----------
    processes
        The started workers, one per slot.
    start
        Starts a replacement by name; without it, exited workers are not replaced.
    on_change
        Called with the counts whenever they change.
    restart_clean_exits
        Replace a worker that exited with code 0 unasked too (False for workers that exit on
        their own once the queue is empty).
    monotonic
        The clock of the backoff.
    """

    def __init__(
        self,
        processes: Sequence[multiprocessing.process.BaseProcess],
        *,
        start: StartWorker | None = None,
        on_change: Callable[[WorkerCounts], None] | None = None,
        restart_clean_exits: bool = True,
        monotonic: Callable[[], float] = time.monotonic,
    ) -> None:
        self.processes = list(processes)
        self.stop_requested = False  # a plain flag: set from a signal handler
        self.restarts = 0
        self._start = start
        self._on_change = on_change
        self._restart_clean_exits = restart_clean_exits
        self._monotonic = monotonic
        self._nice = 0
        self._signalled: set[int] = set()
        now = monotonic()
        self._started_at = [now] * len(self.processes)
        self._backoff = [RESTART_FIRST_SECONDS] * len(self.processes)
        # one reaper at a time: two threads polling one child race for its exit status
        self._reap = threading.RLock()
        self._watcher = threading.Thread(target=self._watch, name="worker-watch", daemon=True)

    @classmethod
    def start(
        cls,
        url: str,
        count: int,
        *,
        settings: JobSettings | None = None,
        execute: Executor = execute_run,
        exit_when_idle: bool = False,
        log_level: int = logging.INFO,
        on_change: Callable[[WorkerCounts], None] | None = None,
    ) -> Supervisor:
        """Start ``count`` workers ``worker-1`` … on ``url`` (none for 0), replaced as they die.

        Parameters
        ----------
        url, settings, execute, exit_when_idle, log_level
            As for :func:`~drivetune.jobs.worker.start_worker_process`.
        count
            Worker processes.
        on_change
            Called with the counts whenever they change (once right away).
        """

        def start_one(name: str) -> multiprocessing.process.BaseProcess:
            return start_worker_process(
                url,
                name,
                settings=settings,
                execute=execute,
                exit_when_idle=exit_when_idle,
                log_level=log_level,
            )

        processes = [start_one(f"worker-{number + 1}") for number in range(count)]
        supervisor = cls(
            processes,
            start=start_one,
            on_change=on_change,
            restart_clean_exits=not exit_when_idle,
        )
        supervisor.publish()
        return supervisor

    def counts(self) -> WorkerCounts:
        """Workers alive now, expected, restarted so far."""
        with self._reap:
            alive = sum(process.is_alive() for process in self.processes)
        return WorkerCounts(alive=alive, expected=len(self.processes), restarts=self.restarts)

    def publish(self) -> None:
        """Hand :meth:`counts` to ``on_change`` (when there is one)."""
        if self._on_change is not None:
            self._on_change(self.counts())

    def start_watching(self) -> None:
        """Watch the workers: log every exit, restart those that were not asked to stop."""
        if self.processes:
            self._watcher.start()

    def _watch(self) -> None:
        watched = {p.sentinel: slot for slot, p in enumerate(self.processes)}
        due: dict[int, float] = {}  # slot -> when to restart it
        while watched or (due and not self.stop_requested):
            timeout = 0.5
            if due:
                timeout = max(0.0, min(timeout, min(due.values()) - self._monotonic()))
            for sentinel in multiprocessing.connection.wait(list(watched), timeout=timeout):
                slot = watched.pop(cast(int, sentinel))  # sentinels are ints
                when = self._exited(slot)
                if when is not None:
                    due[slot] = when
            for slot, when in list(due.items()):
                if self.stop_requested:
                    due.clear()
                elif self._monotonic() >= when:
                    del due[slot]
                    process = self._restart(slot)
                    if process is not None:
                        watched[process.sentinel] = slot

    def wait(self) -> None:
        """Return once every worker has exited for good (stopped, or done when idle)."""
        if self._watcher.is_alive():
            self._watcher.join()
        with self._reap:
            for process in self.processes:
                process.join()

    def _exited(self, slot: int) -> float | None:
        """Reap the worker of ``slot``; return when to restart it (None: not at all)."""
        process = self.processes[slot]
        with self._reap:
            process.join()
        self.publish()
        if self.stop_requested or (process.exitcode == 0 and not self._restart_clean_exits):
            log.info("%s stopped (exit code %s)", process.name, process.exitcode)
            return None
        if self._start is None:
            log.error("%s exited unexpectedly (exit code %s)", process.name, process.exitcode)
            return None
        now = self._monotonic()
        if now - self._started_at[slot] >= RESTART_MAX_SECONDS:
            self._backoff[slot] = RESTART_FIRST_SECONDS  # it had been working for a while
        wait = self._backoff[slot]
        self._backoff[slot] = min(2 * wait, RESTART_MAX_SECONDS)
        log.error(
            "%s exited unexpectedly (exit code %s); restarting it in %.1f s (its run returns to "
            "the queue when its lease expires)",
            process.name,
            process.exitcode,
            wait,
        )
        return now + wait

    def _restart(self, slot: int) -> multiprocessing.process.BaseProcess | None:
        assert self._start is not None
        name = self.processes[slot].name
        with self._reap:
            if self.stop_requested:
                return None
            try:
                process = self._start(name)
            except OSError as exc:  # no memory or processes left: the next exit check retries
                log.error("cannot restart %s: %s", name, exc)
                return None
            self.processes[slot] = process
            self._started_at[slot] = self._monotonic()
            self.restarts += 1
        self._renice_one(process)
        log.info("%s restarted (pid %s, restart %d)", name, process.pid, self.restarts)
        self.publish()
        return process

    def renice(self, increment: int) -> None:
        """Lower the CPU priority of every worker, and of every replacement, by ``increment``."""
        self._nice = max(0, increment)
        for process in self.processes:
            self._renice_one(process)

    def _renice_one(self, process: multiprocessing.process.BaseProcess) -> None:
        if self._nice <= 0 or process.pid is None:
            return
        try:
            current = os.getpriority(os.PRIO_PROCESS, process.pid)
            os.setpriority(os.PRIO_PROCESS, process.pid, min(19, current + self._nice))
        except OSError as exc:
            log.warning("cannot lower the priority of %s: %s", process.name, exc)

    def signal_all(self) -> None:
        """Ask every live worker, once, to stop (SIGTERM: finish the iteration, release)."""
        self.stop_requested = True
        with self._reap:
            for process in self.processes:
                pid = process.pid
                if pid is None or pid in self._signalled or not process.is_alive():
                    continue
                self._signalled.add(pid)
                try:
                    os.kill(pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass

    def stop(self, timeout: float, *, grace: float = 2.0) -> bool:
        """Stop every worker; kill those still alive after ``timeout`` seconds.

        Workers get ``grace`` seconds to stop on their own (they received the terminal's
        SIGINT too), then SIGTERM.

        Returns
        -------
        bool
            True when every worker exited without being killed here.
        """
        self.stop_requested = True
        self._join_all(time.monotonic() + grace)
        self.signal_all()
        self._join_all(time.monotonic() + timeout)
        clean = True
        with self._reap:
            for process in self.processes:
                if process.is_alive():
                    log.warning("%s did not stop within %.0f s; killing it", process.name, timeout)
                    process.kill()
                    process.join()
                    clean = False
                elif process.exitcode not in (0, -signal.SIGTERM):
                    # -SIGTERM: the process was not running a run (starting up, or exiting)
                    clean = False
        self.publish()
        return clean

    def _join_all(self, deadline: float) -> None:
        for process in self.processes:
            with self._reap:
                process.join(max(0.0, deadline - time.monotonic()))


def run_workers(
    db_url: str,
    concurrency: int = 1,
    *,
    settings: JobSettings | None = None,
    execute: Executor = execute_run,
    exit_when_idle: bool = False,
    log_level: int = logging.INFO,
) -> int:
    """Run workers until they stop: in this process for 1, else N supervised child processes.

    Children that die unasked are restarted (:class:`Supervisor`). SIGTERM/SIGINT are forwarded
    to the children, which stop gracefully; the call returns once all of them have exited.

    Returns
    -------
    int
        0 when every worker exited cleanly, else the first non-zero exit code.
    """
    if concurrency == 1:
        worker_process_main(
            db_url,
            (settings or get_settings()).model_dump(),
            execute=execute,
            exit_when_idle=exit_when_idle,
            log_level=log_level,
        )
        return 0
    if concurrency < 1:
        raise InvalidJobArgument("concurrency", f"must be >= 1, got {concurrency}")
    supervisor = Supervisor.start(
        db_url,
        concurrency,
        settings=settings,
        execute=execute,
        exit_when_idle=exit_when_idle,
        log_level=log_level,
    )
    previous = install_signal_handlers(supervisor.signal_all)
    try:
        supervisor.start_watching()
        supervisor.wait()
    finally:
        restore_signal_handlers(previous)
    codes = [process.exitcode or 0 for process in supervisor.processes]
    return next((code for code in codes if code not in (0, -signal.SIGTERM)), 0)
