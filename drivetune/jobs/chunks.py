"""Scoring one batch in chunks, so a run stops inside a long iteration (issue 27).

The optimisers check their callback once per iteration, and one iteration is one batch: a
population of 10,000 on a 20 s horizon at Ts = 1e-5 is minutes of one core. The objective the
jobs layer hands the optimiser (:func:`chunked_objective`) therefore scores the batch in chunks
of about :data:`CHUNK_WORK` simulated samples and asks ``should_stop`` before each one; a stop
raises :class:`~drivetune.jobs.errors.RunStopped`, which leaves the optimiser (scipy's loops
too: :mod:`drivetune.optimizers.unwind` re-raises it unchanged) and the run, so nothing partial
is stored. A candidate's score does not depend on its batch (docs/architecture.md, Engine), so a
run that is not stopped is bit-identical to one scored in whole batches.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from drivetune.jobs.errors import RunStopped

if TYPE_CHECKING:
    from drivetune.engine.problem import Problem
    from drivetune.optimizers import Constrained, MultiObjective

CHUNK_WORK = 2**27
"""Samples × inertias simulated per chunk and engine thread: ≈0.35 s of one core at the
engine's ≈3.6·10^8 sample-inertias per second on 32 candidates (bench/results/stop_latency.txt),
so a stop takes effect within about a second even on a shared core. At the default scenario
(4,000 samples, two inertias) a chunk is 16,776 candidates, more than any admissible population,
and nothing changes."""

CHUNK_MULTIPLE = 8
"""Chunks are a multiple of this many candidates: the compiled loop advances candidates in
vectors (measured: 4 candidates cost as much as 8 on the 2·10^6-sample horizon)."""


def chunk_candidates(problem: Problem, *, threads: int, work: int = CHUNK_WORK) -> int:
    """Candidates per chunk: ``work`` samples per engine thread, at least one candidate.

    Rounded down to a multiple of :data:`CHUNK_MULTIPLE` when at least that many fit.

    Parameters
    ----------
    problem
        The run's problem; a candidate costs ``scenario.steps`` samples in each of its lanes
        (eq. (23)'s two inertias, or a scenario set's plants).
    threads
        Engine threads a chunk runs on (each gets ``work``).
    work
        Samples × inertias per thread and chunk.
    """
    per_candidate = problem.scenario.steps * len(problem.lanes[0])
    fits = work * threads // per_candidate
    return max(fits - fits % CHUNK_MULTIPLE, min(fits, CHUNK_MULTIPLE), 1)


def ranking_offset(problem: Problem) -> float:
    """The ``Constrained`` offset of ``problem``'s scores: ``2·penalty + 1``, above every J (J
    never exceeds ``2·penalty``), so an infeasible candidate ranks as this plus its violation."""
    return 2.0 * problem.penalty + 1.0


def chunked_objective(
    problem: Problem,
    *,
    threads: int,
    should_stop: Callable[[], bool] | None,
    chunk: int | None = None,
) -> Callable[[np.ndarray], np.ndarray | Constrained | MultiObjective]:
    """The batch objective of ``problem``, scored in chunks with a stop check before each.

    With the problem's limits (issue 21) it returns the optimisers' ``Constrained`` scores: J,
    the total normalised violation, and ``2·penalty + 1`` as the offset (J never exceeds
    ``2·penalty``), which the shared driver ranks feasibility-first. With several objectives
    (issue 22) it returns ``MultiObjective`` scores: every objective in the minimised sense
    (:func:`drivetune.engine.objectives.score_objectives`), the violation of the limits and the
    problem's reference point.

    Parameters
    ----------
    problem
        The run's problem (:meth:`~drivetune.engine.problem.Problem.batch_objective`).
    threads
        Engine threads.
    should_stop
        Asked before every chunk; True stops the run. None: the whole batch in one chunk.
    chunk
        Candidates per chunk (default :func:`chunk_candidates`).

    Returns
    -------
    callable
        ``(n, d) -> (n,)``, bitwise equal to ``problem.batch_objective`` (with limits, the
        ``Constrained`` scores of ``problem.evaluate``, and the function declared
        :class:`~drivetune.optimizers.WithLimits`).

    Raises
    ------
    RunStopped
        From the returned function, when ``should_stop`` answered True (before a chunk).
    """
    from drivetune.engine.objectives import score_objectives, to_minimised
    from drivetune.optimizers import Constrained, MultiObjective, WithLimits

    size = chunk_candidates(problem, threads=threads) if chunk is None else chunk
    names = problem.objectives

    def objective(X: np.ndarray) -> np.ndarray | Constrained | MultiObjective:
        n = X.shape[0]
        scores = np.empty(n) if not names else np.empty((n, len(names)))
        violation = np.zeros(n)
        for start in range(0, n, n if should_stop is None else size):
            if should_stop is not None and should_stop():
                raise RunStopped(
                    f"stopped inside a batch of {n} candidates, {start} of them scored"
                )
            stop = min(start + size, n) if should_stop is not None else n
            if names:
                vectors = score_objectives(problem, X[start:stop], threads=threads)
                scores[start:stop] = to_minimised(names, vectors.values)
                violation[start:stop] = vectors.violation
            elif problem.limits is None:
                scores[start:stop] = problem.batch_objective(X[start:stop], threads=threads)
            else:
                scored = problem.evaluate(X[start:stop], threads=threads)
                assert scored.limits is not None
                scores[start:stop] = scored.J
                violation[start:stop] = scored.limits.violation
        if names:
            assert problem.reference_point is not None
            reference = to_minimised(names, np.array(problem.reference_point))
            return MultiObjective(scores, violation, reference)
        if problem.limits is None:
            return scores
        return Constrained(scores, violation, ranking_offset(problem))

    if problem.limits is not None and not names:
        return WithLimits(objective)  # declared: an optimiser may plan on it (``auto``)
    return objective
