"""Stopping a run inside one long iteration: the batch is scored in chunks (issue 27).

A study of population 10,000 on a 2 s horizon at Ts = 1e-5 makes one batch of ~10 s of one
core; cancel, graceful stop and lease loss must take effect at the next chunk (328 candidates,
≈0.35 s of one core), not at the end of the batch. The tests count the chunks the engine starts
after the stop (a stop lands within the chunk being scored: none, or one if it came between a
check and its chunk), so a loaded machine makes them slower, never wrong; the 2-s target is
``bench/stop_latency.py``'s.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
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


@dataclass
class Stopped:
    """What happened around a stop: chunks scored before and after it, candidates scored."""

    chunks_before: int
    chunks_after: int
    scored: int


def run_and_stop(
    queue: JobQueue,
    stop: Callable[[Worker, int], None],
    study_id: int,
    monkeypatch: pytest.MonkeyPatch,
) -> Stopped:
    """Process the study's run; call ``stop`` once the third chunk starts.

    Counts the chunks the engine started after ``stop`` returned: the worker asks before
    every chunk, so none should (one at most, if the stop landed between its check and its
    start). No wall-clock limit: the machine may be shared; the timing target is measured by
    ``bench/stop_latency.py``.
    """
    warm_up()
    worker = Worker(queue, owner="w1")
    lease = queue.claim("w1")
    assert lease is not None
    chunks: list[tuple[int, bool]] = []  # (candidates, started after the stop)
    stopped = threading.Event()
    original = Problem.batch_objective

    def counting(self: Problem, X: np.ndarray, *, threads: int = 1) -> np.ndarray:
        chunks.append((X.shape[0], stopped.is_set()))
        if len(chunks) == 3:
            stop(worker, study_id)
            stopped.set()
        return original(self, X, threads=threads)

    monkeypatch.setattr(Problem, "batch_objective", counting)
    worker.process(lease)
    assert stopped.is_set(), "the run ended before it was stopped"
    after = sum(1 for _, late in chunks if late)
    return Stopped(len(chunks) - after, after, sum(n for n, _ in chunks))


def assert_stopped_inside_the_batch(stopped: Stopped) -> None:
    assert stopped.chunks_before == 3
    assert stopped.chunks_after <= 1, f"{stopped.chunks_after} chunks scored after the stop"
    assert stopped.scored < 10_000 / 2  # 328 per chunk: nowhere near the whole batch


def test_cancel_stops_a_run_inside_one_long_batch(
    queue: JobQueue, monkeypatch: pytest.MonkeyPatch
) -> None:
    study_id = queue.enqueue(long_study()).study_id
    stopped = run_and_stop(queue, lambda _w, sid: queue.cancel(sid), study_id, monkeypatch)
    assert_stopped_inside_the_batch(stopped)
    run = stored_run(queue, study_id)
    assert run.status == "cancelled" and run.J is None


def test_graceful_stop_releases_a_run_inside_one_long_batch(
    queue: JobQueue, monkeypatch: pytest.MonkeyPatch
) -> None:
    study_id = queue.enqueue(long_study()).study_id
    stopped = run_and_stop(queue, lambda worker, _sid: worker.request_stop(), study_id, monkeypatch)
    assert_stopped_inside_the_batch(stopped)
    run = stored_run(queue, study_id)
    assert run.status == "queued" and run.attempts == 0 and run.J is None


def test_lost_lease_stops_a_run_inside_one_long_batch(
    queue: JobQueue, monkeypatch: pytest.MonkeyPatch
) -> None:
    study_id = queue.enqueue(long_study()).study_id
    leases: list[Any] = []
    original_claim = queue.claim

    def claim(owner: str, study_ids: Any = None) -> Any:
        leases.append(original_claim(owner, study_ids))
        return leases[-1]

    monkeypatch.setattr(queue, "claim", claim)
    # another party ends the lease (as a sweep would after an expiry)
    stopped = run_and_stop(queue, lambda _w, _sid: queue.release(leases[0]), study_id, monkeypatch)
    assert_stopped_inside_the_batch(stopped)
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
