"""Stopping a run inside one long iteration: the batch is scored in chunks (issue 27).

A study of population 10,000 on a 2 s horizon at Ts = 1e-5 makes one batch of ~20 s of one
core; cancel, graceful stop and lease loss must take effect within about a second of it. The
tests judge "about a second" against this machine's own time for one chunk (measured first), so
a loaded machine makes them slower, not wrong: a stop must land within the chunk being scored
and the next one, never at the end of the batch (the 2-s target is `bench/stop_latency.py`'s).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from sqlalchemy import select

from drivetune.engine.problem import Problem
from drivetune.jobs.chunks import CHUNK_WORK, chunk_candidates, chunked_objective
from drivetune.jobs.db import read_session
from drivetune.jobs.errors import RunStopped
from drivetune.jobs.models import Run
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import ProgressLike, execute_run, warm_up
from drivetune.jobs.worker import Worker
from tests.helpers.specs import study_spec

LONG_PROBLEM = {"structure": 1, "scenario": {"horizon": 2.0, "Ts": 1e-5, "load_time": 1.0}}
"""2·10^5 samples at two inertias: ~2 ms of one core per candidate."""


def long_study(**extra: Any) -> dict[str, Any]:
    return study_spec(
        runs=1,
        problem=LONG_PROBLEM,
        optimizer={"name": "random", "config": {"batch_size": 10_000}},
        max_evals=10_000,
        **extra,
    )


def stored_run(queue: JobQueue, study_id: int) -> Run:
    with read_session(queue.engine) as session:
        return session.execute(select(Run).where(Run.study_id == study_id)).scalar_one()


def chunk_seconds() -> float:
    """This machine's time, now, to score one chunk of the long problem on one thread."""
    problem = Problem.from_dict(LONG_PROBLEM)
    X = np.tile(problem.bounds_array.mean(axis=1), (chunk_candidates(problem, threads=1), 1))
    start = time.monotonic()
    problem.batch_objective(X)
    return time.monotonic() - start


def within_two_chunks(to_stop: float, chunk: float) -> bool:
    """A stop that landed inside the chunk being scored or the next (plus 0.5 s of bookkeeping)."""
    return to_stop < 2.0 * chunk + 0.5


def run_and_stop(
    queue: JobQueue, stop: Callable[[Worker, int], None], study_id: int
) -> tuple[float, float]:
    """Process the study's run; call ``stop`` 1 s into it; (seconds to stop, one chunk's time)."""
    warm_up()
    chunk = chunk_seconds()
    worker = Worker(queue, owner="w1")
    lease = queue.claim("w1")
    assert lease is not None
    stopped_at: list[float] = []

    def later() -> None:
        time.sleep(1.0)
        stopped_at.append(time.monotonic())
        stop(worker, study_id)

    timer = threading.Thread(target=later)
    start = time.monotonic()
    timer.start()
    worker.process(lease)
    end = time.monotonic()
    timer.join()
    assert stopped_at, "the run ended before it was stopped"
    assert end - start < 10 * chunk, "the run scored its whole batch"
    return end - stopped_at[0], chunk


def test_cancel_stops_a_run_inside_one_long_batch(queue: JobQueue) -> None:
    study_id = queue.enqueue(long_study()).study_id
    to_stop, chunk = run_and_stop(queue, lambda _w, sid: queue.cancel(sid), study_id)
    assert within_two_chunks(to_stop, chunk), (
        f"the run went on {to_stop:.1f} s after its study was cancelled (a chunk: {chunk:.2f} s)"
    )
    run = stored_run(queue, study_id)
    assert run.status == "cancelled" and run.J is None


def test_graceful_stop_releases_a_run_inside_one_long_batch(queue: JobQueue) -> None:
    study_id = queue.enqueue(long_study()).study_id
    to_stop, chunk = run_and_stop(queue, lambda worker, _sid: worker.request_stop(), study_id)
    assert within_two_chunks(to_stop, chunk), (
        f"the run went on {to_stop:.1f} s after the stop request (a chunk: {chunk:.2f} s)"
    )
    run = stored_run(queue, study_id)
    assert run.status == "queued" and run.attempts == 0 and run.J is None


def test_lost_lease_stops_a_run_inside_one_long_batch(queue: JobQueue) -> None:
    study_id = queue.enqueue(long_study()).study_id

    def take_over(_worker: Worker, _sid: int) -> None:
        queue.release(lease_of_w1[0])  # another party ended the lease (as a sweep would)

    lease_of_w1: list[Any] = []
    original_claim = queue.claim

    def claim(owner: str, study_ids: Any = None) -> Any:
        lease = original_claim(owner, study_ids)
        lease_of_w1.append(lease)
        return lease

    queue.claim = claim  # type: ignore[method-assign]
    to_stop, chunk = run_and_stop(queue, take_over, study_id)
    assert within_two_chunks(to_stop, chunk), (
        f"the run went on {to_stop:.1f} s after its lease was lost (a chunk: {chunk:.2f} s)"
    )
    assert stored_run(queue, study_id).J is None


class Renewing:
    """A callback with ``renew()`` that never stops; counts the calls of each."""

    def __init__(self) -> None:
        self.iterations = 0
        self.renewals = 0

    def __call__(self, progress: ProgressLike) -> bool:
        self.iterations += 1
        return False

    def renew(self) -> bool:
        self.renewals += 1
        return False


def test_chunked_objective_scores_bit_identically_and_polls_between_chunks() -> None:
    problem = Problem.from_dict(
        {"structure": 1, "scenario": {"horizon": 0.2, "Ts": 1e-4, "load_time": 0.1}}
    )
    X = problem.bounds_array[:, 0] + np.random.default_rng(3).random(
        (70, len(problem.gain_names))
    ) * np.ptp(problem.bounds_array, axis=1)
    polls: list[int] = []

    def poll() -> bool:
        polls.append(1)
        return False

    objective = chunked_objective(problem, threads=1, should_stop=poll, chunk=16)
    assert np.array_equal(objective(X), problem.batch_objective(X))
    assert len(polls) == 5  # before each of the chunks 16, 16, 16, 16, 6


def test_chunked_objective_raises_run_stopped_and_scores_no_further_chunk() -> None:
    problem = Problem.from_dict({"structure": 1})
    answers = iter([False, False, True])
    scored: list[int] = []

    def poll() -> bool:
        return next(answers)

    objective = chunked_objective(problem, threads=1, should_stop=poll, chunk=4)
    original = problem.batch_objective

    def counting(X: np.ndarray, *, threads: int = 1) -> np.ndarray:
        scored.append(X.shape[0])
        return original(X, threads=threads)

    object.__setattr__(problem, "batch_objective", counting)
    with pytest.raises(RunStopped):
        objective(np.tile(problem.bounds_array.mean(axis=1), (10, 1)))
    assert scored == [4, 4]


def test_chunk_size_follows_the_work_per_candidate() -> None:
    short = Problem.from_dict({"structure": 1})  # 4,000 samples
    long = Problem.from_dict(
        {"structure": 1, "scenario": {"horizon": 20.0, "Ts": 1e-5, "load_time": 1.0}}
    )
    assert CHUNK_WORK // (4_000 * 2) == 16_777  # 2**27 / 8,000
    assert chunk_candidates(short, threads=1) == 16_776  # a multiple of CHUNK_MULTIPLE
    assert CHUNK_WORK // (2_000_000 * 2) == 33
    assert chunk_candidates(long, threads=1) == 32
    assert chunk_candidates(long, threads=2) == 64
    assert chunk_candidates(long, threads=1, work=5 * 4_000_000) == 5  # fewer than 8 fit
    assert chunk_candidates(long, threads=1, work=1) == 1  # at least one candidate


def test_a_renewing_callback_leaves_the_run_bit_identical() -> None:
    spec = study_spec(
        runs=2,
        problem={"structure": 1, "scenario": {"horizon": 10.0, "Ts": 1e-4, "load_time": 1.0}},
        optimizer={"name": "random", "config": {"batch_size": 700}},
        max_evals=1_400,
    )
    callback = Renewing()
    chunked = execute_run(spec, 1, callback, evaluate=False)
    plain = execute_run(spec, 1, evaluate=False)
    # 10^5 samples at two inertias: chunks of 664 and 36 candidates per batch of 700
    assert callback.renewals == 2 * 2 and callback.iterations == 2
    assert chunked.J == plain.J and chunked.gains == plain.gains
    assert chunked.history == plain.history and chunked.nfev == plain.nfev
