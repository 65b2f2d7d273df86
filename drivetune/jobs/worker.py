"""The worker: claim a run, compute it outside any transaction, store the result; repeat.

The optimiser callback is the worker's only hook into a running computation. Once per iteration
it checks that the lease is still held (so a cancelled study or a swept lease stops the run at the
next iteration), renews the lease and writes progress every ``heartbeat_seconds``, and stops the
run when a shutdown was requested. On SIGTERM/SIGINT the current iteration ends, the run is
released back to the queue without counting an attempt (or stored, if it had just finished), and
the process exits: nothing is lost, since a run is recomputed bit for bit from its seed.

``--concurrency N`` starts N separate worker processes (multiprocessing "spawn"), each warming up
numba's kernels once from the on-disk cache before it claims anything; their parent restarts
one that dies (:mod:`drivetune.jobs.supervisor`).

Database errors never end a worker: see :class:`Worker` and :mod:`drivetune.jobs.connectivity`.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

from sqlalchemy.exc import SQLAlchemyError

from drivetune.jobs.connectivity import DatabaseLink, describe_error, is_outage
from drivetune.jobs.db import make_engine
from drivetune.jobs.errors import InvalidJobArgument, RunStopped
from drivetune.jobs.outcome import HistoryRow
from drivetune.jobs.queue import JobQueue, Lease, ProgressUpdate
from drivetune.jobs.repeating import repeating
from drivetune.jobs.runner import Executor, ProgressLike, execute_run, warm_up
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.jobs.signals import install_signal_handlers, restore_signal_handlers

if TYPE_CHECKING:
    from drivetune.jobs.bench_work import BenchWork

log = logging.getLogger(__name__)

T = TypeVar("T")


def default_owner() -> str:
    """Return a worker identity unique across hosts and processes: ``host:pid:random``."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:6]}"


@dataclass
class LeaseKeeper:
    """The optimiser callback of one claimed run: heartbeat, progress, stop conditions.

    Called once per optimiser iteration (:meth:`__call__`); :meth:`beating` also renews the
    lease on a timer while the run computes something without callbacks (its final evaluation,
    a long iteration, a remote run) and while its result is being stored. The two share one
    lock, so the database sees one lease call at a time.

    When the database is unavailable the keeper cannot tell whether the lease is still held:
    the run computes on, and the first call that reaches the database again decides (a lease
    that expired but was not swept yet is still the run's lease). Attempts back off as the
    worker's :class:`~drivetune.jobs.connectivity.DatabaseLink` says, which logs the outage once.

    Attributes
    ----------
    check_seconds
        Least time between two lease checks (reads) between heartbeats (settings
        ``lease_check_seconds``); 0 checks at every iteration, so a cancellation stops the run
        at its next iteration.
    link
        The worker's view of the database (a private one when None).
    lost
        Set when the lease turned out lost (swept, taken over or the study cancelled).
    shutting_down
        Set when the run was stopped because the worker is shutting down.
    """

    queue: JobQueue
    lease: Lease
    stop: threading.Event
    heartbeat_seconds: float
    check_seconds: float = 0.1
    monotonic: Callable[[], float] = time.monotonic
    link: DatabaseLink | None = None
    lost: bool = False
    shutting_down: bool = False
    _pending: list[HistoryRow] = field(default_factory=list)
    _latest: HistoryRow | None = None
    _last_beat: float = 0.0
    _last_check: float = 0.0
    _retry_at: float = 0.0
    _io: threading.Lock = field(default_factory=threading.Lock)
    _rows: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self._last_beat = self._last_check = self.monotonic()
        if self.link is None:
            self.link = DatabaseLink(self.queue.settings.db_retry_seconds)

    def __call__(self, progress: ProgressLike) -> bool:
        """Record one iteration's progress; return True to stop the optimiser."""
        with self._rows:
            self._latest = (int(progress.iteration), int(progress.nfev), float(progress.best_f))
            self._pending.append(self._latest)
        return self.renew()

    def renew(self) -> bool:
        """Heartbeat (with the progress recorded so far) or check the lease, when due.

        Called by :meth:`__call__` at every iteration, and on a timer by executors that compute
        elsewhere (:mod:`drivetune.jobs.executors`), so the lease lives on between their
        progress reports.

        Returns
        -------
        bool
            True to stop the run: the lease is lost or the worker is shutting down.
        """
        if self.stop.is_set():
            self.shutting_down = True
            return True
        with self._io:
            self._talk(check=True)
        return self.lost

    def _talk(self, *, check: bool) -> None:
        """One heartbeat or lease check, when due and not backing off (holding ``_io``)."""
        if self.lost:
            return
        now = self.monotonic()
        if now < self._retry_at:
            return
        beat = now - self._last_beat >= self.heartbeat_seconds
        if not beat and not (check and now - self._last_check >= self.check_seconds):
            return
        rows: tuple[HistoryRow, ...] = ()
        try:
            if beat:
                update = None
                with self._rows:
                    if self._latest is not None:
                        rows = tuple(self._pending)
                        update = ProgressUpdate(*self._latest, rows)
                held = self.queue.heartbeat(self.lease, update)
            else:
                held = self.queue.holds(self.lease)
        except SQLAlchemyError as exc:
            assert self.link is not None
            doing = f"renewing the lease of run {self.lease.run_id}"
            self._retry_at = now + self.link.failed(exc, doing)
            return
        assert self.link is not None
        self.link.succeeded()
        self._last_check = now
        if not held:
            self.lost = True
        elif beat:
            self._last_beat = now
            with self._rows:
                del self._pending[: len(rows)]

    @contextmanager
    def beating(self) -> Iterator[None]:
        """Renew the lease on a timer while the body runs.

        The optimiser's callback renews the lease between iterations; nothing does while the run
        computes without callbacks: kernels warming up, a long iteration, the final evaluation of
        the best gains (simulations and the stability sweep over the T2 scales), or while its
        result waits for the database. This thread heartbeats whenever a heartbeat is due then.
        """

        def beat() -> None:
            with self._io:
                self._talk(check=False)

        with repeating(self.heartbeat_seconds / 4, beat, f"lease-run-{self.lease.run_id}"):
            yield


class Worker:
    """A loop over the queue: sweep, claim, execute, finish.

    Database errors never end the loop: the worker waits (backing off, one log line when the
    database goes away and one when it is back) and carries on. A computed result is written
    until the database answers (stored, or refused because the lease was lost); only a stop
    request gives up on it, and then the run is recomputed after its lease expires.

    Parameters
    ----------
    queue
        The queue to work on.
    owner
        The worker's identity in leases (host, pid and a random suffix by default).
    execute
        Computes one run (:func:`drivetune.jobs.runner.execute_run`).
    study_ids
        Work only on the runs of these studies (all studies when None).
    bench
        Bench studies' computations to do when no run is queued
        (:mod:`drivetune.jobs.bench_work`); by default those of the queue's database, unless
        ``study_ids`` restricts the worker to some studies' runs.
    """

    def __init__(
        self,
        queue: JobQueue,
        *,
        owner: str | None = None,
        execute: Executor = execute_run,
        study_ids: tuple[int, ...] | None = None,
        bench: BenchWork | None = None,
    ) -> None:
        self.queue = queue
        if bench is None and study_ids is None:
            from drivetune.jobs.bench_work import BenchWork  # loads the engine: in a worker

            bench = BenchWork(queue.engine, settings=queue.settings, clock=queue.clock)
        self.bench = bench
        self.owner = owner or default_owner()
        self.execute = execute
        self.study_ids = study_ids
        self.stop = threading.Event()
        self.settings = queue.settings
        self.link = DatabaseLink(self.settings.db_retry_seconds, name=f"worker {self.owner}")

    def request_stop(self) -> None:
        """Ask the worker to stop after the current iteration (safe from a signal handler)."""
        self.stop.set()

    def run(self, *, exit_when_idle: bool = False, max_runs: int | None = None) -> int:
        """Work until stopped (or until no run is open, or ``max_runs`` were processed).

        Parameters
        ----------
        exit_when_idle
            Return once no run (of the worker's studies) is queued or running.
        max_runs
            Return after processing this many claimed runs.

        Returns
        -------
        int
            How many runs this worker claimed.
        """
        log.info("worker %s started", self.owner)
        claimed = 0
        sweep_every = max(self.settings.poll_seconds, self.settings.lease_seconds / 4)
        next_sweep = 0.0
        while not self.stop.is_set():
            if time.monotonic() >= next_sweep:
                self._attempt(self.queue.sweep, "sweeping expired leases")
                next_sweep = time.monotonic() + sweep_every
            reached, lease, wait = self._attempt(
                lambda: self.queue.claim(self.owner, self.study_ids), "claiming a run"
            )
            if lease is None and reached and self.bench is not None:
                if self._bench_computation():
                    continue
            if lease is None:
                if reached and exit_when_idle:
                    reached, open_runs, wait = self._attempt(
                        lambda: self.queue.count_open_runs(self.study_ids), "counting open runs"
                    )
                    if open_runs == 0:
                        break
                self.stop.wait(self.settings.poll_seconds if reached else wait)
                continue
            claimed += 1
            self.process(lease)
            if max_runs is not None and claimed >= max_runs:
                break
        log.info("worker %s stopped after %d runs", self.owner, claimed)
        return claimed

    def _bench_computation(self) -> bool:
        """Claim and do one bench study's computation; True when one was claimed."""
        assert self.bench is not None
        bench = self.bench
        reached, lease, _ = self._attempt(
            lambda: bench.claim(self.owner), "claiming a bench computation"
        )
        if lease is None:
            return False
        try:
            bench.process(lease)
        except SQLAlchemyError as exc:  # its lease expires and another claim redoes it
            self.link.failed(exc, f"storing bench study {lease.study_id}'s computation")
        return True

    def _attempt(self, call: Callable[[], T], doing: str) -> tuple[bool, T | None, float]:
        """``(True, call(), 0)``, or ``(False, None, backoff)`` when the database failed."""
        try:
            result = call()
        except SQLAlchemyError as exc:
            return False, None, self.link.failed(exc, doing)
        self.link.succeeded()
        return True, result, 0.0

    def process(self, lease: Lease) -> None:
        """Execute one claimed run and store its result, failure or release."""
        keeper = LeaseKeeper(
            self.queue,
            lease,
            self.stop,
            self.settings.heartbeat_seconds,
            check_seconds=self.settings.lease_check_seconds,
            link=self.link,
        )
        with keeper.beating():
            try:
                outcome = self.execute(lease.spec, lease.index, keeper)
            except RunStopped:
                self._stopped(lease, keeper)
                return
            except Exception as exc:  # any error of the computation fails the run
                error = f"{type(exc).__name__}: {exc}"
                log.error("run %d raised %s", lease.run_id, error)
                log.debug("%s", traceback.format_exc())
                if self._fail(lease, error) is False:
                    log.warning("lease lost on run %d before its failure was stored", lease.run_id)
                return
            try:
                stored = self._write(lease, lambda: self.queue.finish(lease, outcome), "result")
            except SQLAlchemyError as exc:
                log.error("run %d: the database refused its result: %s", lease.run_id, exc)
                stored = self._fail(lease, f"storing the result failed: {describe_error(exc)}")
        if stored is False:
            log.warning(
                "lease lost on run %d: result discarded (%s)", lease.run_id, self._why(lease)
            )

    def _fail(self, lease: Lease, error: str) -> bool | None:
        try:
            return self._write(lease, lambda: self.queue.fail(lease, error), "failure")
        except SQLAlchemyError as exc:
            log.error("run %d: the database refused its failure: %s", lease.run_id, exc)
            return None

    def _write(self, lease: Lease, write: Callable[[], bool], what: str) -> bool | None:
        """Call the fenced ``write`` until the database answers it; back off meanwhile.

        The lease keeper's heartbeat thread keeps the lease meanwhile. The queue's writes are
        idempotent under one lease, so a write whose commit was acknowledged too late to be seen
        is found already done by the next attempt.

        Returns
        -------
        bool or None
            The write's answer (True: stored; False: the lease was lost, nothing written), or
            None when the worker was asked to stop before the database answered.

        Raises
        ------
        SQLAlchemyError
            When the database refused the write itself (not an outage; retrying cannot help).
        """
        failures = 0
        while True:
            try:
                answer = write()
            except SQLAlchemyError as exc:
                if not is_outage(exc):
                    raise
                failures += 1
                wait = self.link.failed(exc, f"storing the {what} of run {lease.run_id}")
                if self.stop.is_set():
                    log.warning(
                        "run %d: stopping with its %s unsaved (database unavailable); the run "
                        "is recomputed once its lease expires",
                        lease.run_id,
                        what,
                    )
                    return None
                self.stop.wait(wait)
                continue
            self.link.succeeded()
            if failures:
                log.info(
                    "run %d: %s written after %d failed attempts (%s)",
                    lease.run_id,
                    what,
                    failures,
                    "stored" if answer else "lease lost",
                )
            return answer

    def _stopped(self, lease: Lease, keeper: LeaseKeeper) -> None:
        if keeper.lost:
            log.warning("lease lost on run %d: stopped (%s)", lease.run_id, self._why(lease))
        elif keeper.shutting_down:
            try:
                released = self._write(lease, lambda: self.queue.release(lease), "release")
            except SQLAlchemyError as exc:
                log.error("run %d: the database refused its release: %s", lease.run_id, exc)
                return
            if released is False:
                log.warning("lease lost on run %d while shutting down", lease.run_id)

    def _why(self, lease: Lease) -> str:
        try:
            status = self.queue.run_status(lease.run_id)
        except (SQLAlchemyError, LookupError) as exc:
            return f"status unknown: {exc}"
        return "study cancelled" if status == "cancelled" else f"run now {status}"


def configure_process_logging(level: int = logging.INFO) -> None:
    """One readable line per event on stderr (used by spawned worker processes)."""
    logging.basicConfig(
        level=level,
        format="%(asctime)s %(levelname)s %(processName)s %(name)s: %(message)s",
    )


def worker_process_main(
    db_url: str,
    settings: dict[str, Any] | None = None,
    *,
    execute: Executor = execute_run,
    exit_when_idle: bool = False,
    log_level: int = logging.INFO,
    handle_signals: bool = True,
) -> int:
    """Entry point of one worker process: warm up, then work until stopped.

    Parameters
    ----------
    db_url
        The study database.
    settings
        Job settings as a dict (the parent's); the environment's when omitted.
    execute
        The run executor; the kernels are warmed up only for the real one.
    exit_when_idle
        Return once no run is open.
    log_level
        Logging level of the process.
    handle_signals
        Install the SIGTERM/SIGINT handlers.

    Returns
    -------
    int
        Runs claimed.
    """
    configure_process_logging(log_level)
    resolved = JobSettings(**settings) if settings is not None else get_settings()
    engine = make_engine(
        db_url,
        busy_timeout_seconds=resolved.sqlite_busy_timeout_seconds,
        application_name="drivetune-worker",
    )
    worker = Worker(JobQueue(engine, settings=resolved), execute=execute)
    previous = install_signal_handlers(worker.request_stop) if handle_signals else {}
    try:
        if execute is execute_run:
            warm_up()
        return worker.run(exit_when_idle=exit_when_idle)
    finally:
        restore_signal_handlers(previous)
        engine.dispose()


def start_worker_process(
    db_url: str,
    name: str,
    *,
    settings: JobSettings | None = None,
    execute: Executor = execute_run,
    exit_when_idle: bool = False,
    log_level: int = logging.INFO,
) -> multiprocessing.process.BaseProcess:
    """Start one worker process called ``name`` (spawned, with its own engine)."""
    context = multiprocessing.get_context("spawn")
    resolved = (settings or get_settings()).model_dump()
    process = context.Process(
        target=worker_process_main,
        args=(db_url, resolved),
        kwargs={"execute": execute, "exit_when_idle": exit_when_idle, "log_level": log_level},
        name=name,
    )
    with _one_blas_thread_per_child():
        process.start()
    return process


def start_worker_processes(
    db_url: str,
    count: int,
    *,
    settings: JobSettings | None = None,
    execute: Executor = execute_run,
    exit_when_idle: bool = False,
    log_level: int = logging.INFO,
) -> list[multiprocessing.process.BaseProcess]:
    """Start ``count`` worker processes ``worker-1`` … ``worker-<count>``."""
    if count < 1:
        raise InvalidJobArgument("concurrency", f"must be >= 1, got {count}")
    return [
        start_worker_process(
            db_url,
            f"worker-{number + 1}",
            settings=settings,
            execute=execute,
            exit_when_idle=exit_when_idle,
            log_level=log_level,
        )
        for number in range(count)
    ]


#: Thread-pool variables of the BLAS/OpenMP libraries numpy and scipy may load.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _one_blas_thread_per_child() -> Iterator[None]:
    """Spawned workers start with one BLAS thread each (unless the operator set a number).

    A worker is one process per core; a BLAS pool per worker oversubscribes the cores (measured
    by bench/scaling.py: 1.1-1.25x instead of 2x from one to two workers on two cores).
    """
    added = [name for name in BLAS_THREAD_VARIABLES if name not in os.environ]
    for name in added:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)
