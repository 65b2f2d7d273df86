"""Runs computed on a Dask distributed cluster while this process keeps their leases.

``drivetune worker --executor dask --scheduler tcp://HOST:8786`` claims runs from the database as
usual, one per thread of this process (``--concurrency``: runs in flight, by default the
cluster's thread count). Each thread is an ordinary :class:`~drivetune.jobs.worker.Worker` whose
executor is a :class:`DaskExecutor`: the run's :func:`~drivetune.jobs.runner.execute_run` is
submitted to the cluster, and while it is in flight the thread wakes every ``tick_seconds`` to
hand the latest remote progress to the lease keeper, or just to renew the lease (so a run waiting
for a free cluster thread, or loading its kernels, keeps its lease too). When the keeper says
stop (lease lost, study cancelled, worker shutting down) the remote run is told to stop at its
next progress report and its future is cancelled; the worker then releases the run or leaves it
to its new owner, exactly as for a local run. Results come back as the future's value and are
written through the same fenced queue calls: the database stays the source of truth, and the
cluster holds nothing that a lost lease cannot recompute from the run's seed.

Progress travels from the cluster as Dask events (``worker.log_event`` on the topic
:data:`PROGRESS_TOPIC`, at most every ``report_seconds``); the stop request as a
``distributed.Event`` per run, cleared by the remote side when it sees it.

A run the cluster cancels (the client lost its scheduler and is reconnecting; someone cancelled
the task) is submitted again under the same lease. When the client gives up on its scheduler
for good, every thread stops and releases its run, and the process exits with 1 for its
supervisor to restart it.
"""

from __future__ import annotations

import concurrent.futures
import logging
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np
from distributed import Client, Event, Future, get_worker

from drivetune.jobs.db import make_engine
from drivetune.jobs.errors import InvalidJobArgument, RunStopped
from drivetune.jobs.executors.unavailable import ExecutorUnavailable
from drivetune.jobs.outcome import RunOutcome
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import Executor, ProgressLike, RunCallback, execute_run
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.jobs.signals import install_signal_handlers, restore_signal_handlers
from drivetune.jobs.spec import StudySpec
from drivetune.jobs.worker import (
    Worker,
    configure_process_logging,
)

log = logging.getLogger(__name__)

PROGRESS_TOPIC = "drivetune-run-progress"
"""Dask event topic of the progress reports of remote runs."""


def stop_event_name(channel: str) -> str:
    """The name of the ``distributed.Event`` that asks the remote run ``channel`` to stop."""
    return f"drivetune-stop-{channel}"


@dataclass(frozen=True)
class RemoteProgress:
    """The latest progress a remote run reported (``drivetune.optimizers.Progress``'s fields)."""

    iteration: int
    nfev: int
    best_x: np.ndarray
    best_f: float


def run_remote(
    function: Executor,
    spec: StudySpec | Mapping[str, Any],
    run_index: int,
    channel: str,
    report_seconds: float,
) -> RunOutcome:
    """Compute one run on a Dask worker (the task :class:`DaskExecutor` submits).

    Parameters
    ----------
    function
        The run executor (:func:`~drivetune.jobs.runner.execute_run`).
    spec, run_index
        The run, as for :func:`~drivetune.jobs.runner.execute_run`.
    channel
        The run's name in progress reports and in its stop event.
    report_seconds
        Least time between two progress reports (and stop checks).

    Returns
    -------
    RunOutcome
        The run's result.

    Raises
    ------
    RunStopped
        When the submitting worker asked the run to stop.
    """
    worker = get_worker()
    stop = Event(stop_event_name(channel))
    next_report = [0.0]

    def callback(progress: ProgressLike) -> bool:
        now = time.monotonic()
        if now < next_report[0]:
            return False
        next_report[0] = now + report_seconds
        report = {
            "channel": channel,
            "iteration": int(progress.iteration),
            "nfev": int(progress.nfev),
            "best_f": float(progress.best_f),
            "best_x": [float(v) for v in np.asarray(progress.best_x).ravel()],
        }
        worker.log_event(PROGRESS_TOPIC, report)
        if stop.is_set():
            stop.clear()  # also frees the event on the scheduler
            return True
        return False

    return function(spec, run_index, callback)


class DaskExecutor:
    """An :data:`~drivetune.jobs.runner.Executor` that computes runs on a Dask cluster.

    Thread-safe: the threads of one process share one executor and one client.

    Parameters
    ----------
    client
        A connected ``distributed.Client``; the executor subscribes to :data:`PROGRESS_TOPIC`
        on it.
    function
        What the cluster runs (:func:`~drivetune.jobs.runner.execute_run`; tests pass doubles).
        It must be importable on the cluster's workers.
    tick_seconds
        How often an in-flight run's lease keeper is called.
    report_seconds
        Least time between two progress reports of a remote run (and its stop checks).
    resubmits
        How many times a run the cluster cancelled is submitted again.
    on_lost
        Called when the client has lost its scheduler for good (the worker loop stops).
    """

    def __init__(
        self,
        client: Client,
        *,
        function: Executor = execute_run,
        tick_seconds: float = 0.2,
        report_seconds: float = 0.5,
        resubmits: int = 3,
        on_lost: Callable[[], None] | None = None,
    ) -> None:
        if tick_seconds <= 0 or report_seconds <= 0:
            raise InvalidJobArgument(
                "tick_seconds" if tick_seconds <= 0 else "report_seconds", "must be > 0"
            )
        self.client = client
        self.function = function
        self.tick_seconds = tick_seconds
        self.report_seconds = report_seconds
        self.resubmits = resubmits
        self.on_lost = on_lost
        self._latest: dict[str, RemoteProgress | None] = {}
        self._lock = threading.Lock()
        client.subscribe_topic(PROGRESS_TOPIC, self._on_progress)

    def _on_progress(self, event: tuple[float, dict[str, Any]]) -> None:
        _, report = event
        channel = report.get("channel")
        progress = RemoteProgress(
            iteration=int(report["iteration"]),
            nfev=int(report["nfev"]),
            best_x=np.asarray(report["best_x"], dtype=np.float64),
            best_f=float(report["best_f"]),
        )
        with self._lock:
            if channel in self._latest:  # a run of ours still in flight
                self._latest[channel] = progress

    def _latest_of(self, channel: str) -> RemoteProgress | None:
        with self._lock:
            return self._latest.get(channel)

    def __call__(
        self,
        spec: StudySpec | Mapping[str, Any],
        run_index: int,
        callback: RunCallback | None = None,
    ) -> RunOutcome:
        """Compute run ``run_index`` of ``spec`` on the cluster; same contract as ``execute_run``.

        ``callback`` gets every new remote progress report; between reports its ``renew()``
        method, when it has one (:class:`~drivetune.jobs.worker.LeaseKeeper`), is called every
        ``tick_seconds``. Either returning True stops the run. A run the cluster cancels (the
        client lost its scheduler and is reconnecting, or someone cancelled the task) is
        submitted again, up to ``resubmits`` times, under the same lease.

        Raises
        ------
        RunStopped
            When the callback stopped the run, or the cluster cancelled it once too often or
            the client is closed: the lease is then released by a stopping worker, or expires
            and the sweeper re-queues the run.
        """
        for submission in range(self.resubmits + 1):
            if self.client.status not in _USABLE:
                self._give_up(run_index, callback, f"the Dask client is {self.client.status}")
            try:
                return self._compute(spec, run_index, callback)
            except concurrent.futures.CancelledError as exc:
                reason = " ".join(str(exc).split())
                if submission == self.resubmits or self.client.status not in _USABLE:
                    self._give_up(run_index, callback, reason, exc)
                log.warning(
                    "run %d was cancelled on the cluster (%s): submitting it again",
                    run_index,
                    reason,
                )
                # a scheduler that came back knows nothing of this client's subscriptions
                self.client.subscribe_topic(PROGRESS_TOPIC, self._on_progress)
        raise AssertionError("unreachable")  # pragma: no cover

    def _give_up(
        self,
        run_index: int,
        callback: RunCallback | None,
        reason: str,
        cause: BaseException | None = None,
    ) -> NoReturn:
        """Stop a run the cluster cannot compute; with a closed client, stop the worker too.

        ``on_lost`` asks the workers to stop, and the run's lease keeper then sees the stop
        (``renew()``), so the worker releases the run instead of leaving it to expire.
        """
        log.warning("run %d was cancelled on the cluster (%s)", run_index, reason)
        if self.client.status not in _USABLE and self.on_lost is not None:
            self.on_lost()
            renew = getattr(callback, "renew", None)
            if renew is not None:
                renew()
        raise RunStopped(f"run {run_index} was cancelled on the cluster: {reason}") from cause

    def _compute(
        self, spec: StudySpec | Mapping[str, Any], run_index: int, callback: RunCallback | None
    ) -> RunOutcome:
        channel = uuid.uuid4().hex
        with self._lock:
            self._latest[channel] = None
        future = self.client.submit(
            run_remote,
            self.function,
            spec,
            run_index,
            channel,
            self.report_seconds,
            key=f"drivetune-run-{run_index}-{channel}",
            pure=False,
        )
        try:
            self._follow(future, run_index, channel, callback)
            return future.result()
        finally:
            with self._lock:
                self._latest.pop(channel, None)
            _best_effort(future.release)

    def _follow(
        self, future: Future[RunOutcome], run_index: int, channel: str, callback: RunCallback | None
    ) -> None:
        """Wait for ``future``, calling the lease keeper every tick; stop the run if it says so."""
        done = threading.Event()
        future.add_done_callback(lambda _future: done.set())
        renew = getattr(callback, "renew", None)
        delivered = -1
        while not done.wait(self.tick_seconds):
            if callback is None:
                continue
            progress = self._latest_of(channel)
            if progress is not None and progress.iteration > delivered:
                delivered = progress.iteration
                stop = bool(callback(progress))
            else:
                stop = bool(renew()) if renew is not None else False
            if stop:
                _best_effort(Event(stop_event_name(channel), client=self.client).set)
                _best_effort(future.cancel)
                raise RunStopped(f"run {run_index} stopped by its callback on the cluster")


_USABLE = ("running", "connecting")
"""Client states in which a submitted task can still run."""


def _best_effort(action: Callable[[], object]) -> None:
    """Run a clean-up step that a closed client may refuse; log why it failed."""
    try:
        action()
    except Exception as exc:  # clean-up must not hide the run's outcome
        log.debug("dask clean-up step failed: %s", exc)


def connect(scheduler: str, *, timeout_seconds: float | None = None) -> Client:
    """Connect to the Dask scheduler at ``scheduler`` (e.g. ``tcp://HOST:8786``).

    Parameters
    ----------
    scheduler
        The scheduler's address.
    timeout_seconds
        How long to try to connect, and later to reconnect; Dask's
        ``distributed.comm.timeouts.connect`` (30 s, or
        ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT``) when None.

    Raises
    ------
    ExecutorUnavailable
        When the scheduler does not answer in time.
    """
    timeout = {} if timeout_seconds is None else {"timeout": timeout_seconds}
    try:
        return Client(scheduler, set_as_default=False, **timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        raise ExecutorUnavailable(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler: {message}"
        ) from None


def cluster_threads(client: Client) -> int:
    """Return the number of worker threads of the cluster right now (at least 1)."""
    threads: int = sum(client.nthreads().values())
    if threads < 1:
        log.warning("the Dask cluster has no workers yet: 1 run in flight (see --concurrency)")
    return max(1, threads)


def run_dask_workers(
    db_url: str,
    scheduler: str,
    concurrency: int | None = None,
    *,
    settings: JobSettings | None = None,
    exit_when_idle: bool = False,
    log_level: int = logging.INFO,
    connect_seconds: float | None = None,
) -> int:
    """Claim runs from ``db_url`` and compute them on the Dask cluster at ``scheduler``.

    One :class:`~drivetune.jobs.worker.Worker` thread per run in flight, sharing one database
    engine and one client; SIGTERM/SIGINT stop every thread after its current tick (its run is
    released back to the queue).

    Parameters
    ----------
    db_url
        The study database.
    scheduler
        Address of the Dask scheduler.
    concurrency
        Runs in flight; the cluster's thread count when None.
    settings
        Job settings; the environment's when omitted.
    exit_when_idle
        Return once no run is queued or running.
    log_level
        Logging level of this process.
    connect_seconds
        How long to wait for the scheduler (see :func:`connect`).

    Returns
    -------
    int
        0 when every thread ended cleanly; 1 when one failed, or the client lost its scheduler
        for good (the runs in flight are then released back to the queue).

    Raises
    ------
    ExecutorUnavailable
        When the scheduler cannot be reached.
    """
    configure_process_logging(log_level)
    resolved = settings or get_settings()
    client = connect(scheduler, timeout_seconds=connect_seconds)
    engine = make_engine(
        db_url,
        busy_timeout_seconds=resolved.sqlite_busy_timeout_seconds,
        application_name="drivetune-dask-worker",
    )
    try:
        in_flight = concurrency if concurrency is not None else cluster_threads(client)
        tick = min(0.2, resolved.heartbeat_seconds / 2)
        workers: list[Worker] = []
        executor = DaskExecutor(client, tick_seconds=tick, on_lost=lambda: _stop(workers))
        queue = JobQueue(engine, settings=resolved)
        workers += [Worker(queue, execute=executor) for _ in range(in_flight)]
        log.info("%d run(s) in flight on the Dask cluster at %s", in_flight, scheduler)
        return _run_threads(
            workers, exit_when_idle=exit_when_idle, connected=lambda: client.status in _USABLE
        )
    finally:
        engine.dispose()
        client.close()


def _stop(workers: list[Worker]) -> None:
    for worker in workers:
        worker.request_stop()


def _run_threads(
    workers: list[Worker], *, exit_when_idle: bool, connected: Callable[[], bool]
) -> int:
    """Run each worker in a thread until all stop; stop them all on a signal or a lost client."""
    failed: list[str] = []
    lost = False

    def work(worker: Worker) -> None:
        try:
            worker.run(exit_when_idle=exit_when_idle)
        except Exception:  # a dead thread must show in the exit code
            log.exception("worker %s stopped on an error", worker.owner)
            failed.append(worker.owner)

    threads = [
        threading.Thread(target=work, args=(worker,), name=f"dask-run-{number + 1}")
        for number, worker in enumerate(workers)
    ]
    previous = install_signal_handlers(lambda: _stop(workers))
    try:
        for thread in threads:
            thread.start()
        while alive := [thread for thread in threads if thread.is_alive()]:
            alive[0].join(0.5)
            if not lost and not connected():
                log.error("lost the Dask scheduler: stopping; runs in flight go back to the queue")
                lost = True
                _stop(workers)
    finally:
        _stop(workers)
        for thread in threads:
            thread.join()
        restore_signal_handlers(previous)
    return 1 if failed or lost else 0
