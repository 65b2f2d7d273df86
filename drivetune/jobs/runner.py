"""The runner: one run of a study is one seeded optimiser call on the engine's batch objective.

:func:`execute_run` is pure computation (no database) and the only code that computes a run:
the queue workers (``worker.py``, the Dask executor), :func:`run_study_in_process`
(``drivetune tune``) and the repeatability benchmark
(:mod:`drivetune.reports.repeatability.study`, every cell of which is a study) all call it.
It builds the problem, derives the run's generator from the study seed
(:mod:`drivetune.jobs.seeds`), runs the optimiser with the callback the caller gives (the
worker uses it for heartbeats, progress and cancellation), and evaluates the best gains
(metrics at T2n, 3·T2n, 5·T2n and the stability sweep) unless the caller only wants the
optimisation (the benchmark, which reads J and the history). :func:`run_study_in_process`
runs every run of a study in this process and summarises them the same way the queue does.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from drivetune.engine.parameters import STRUCTURES
from drivetune.jobs.chunks import chunked_objective
from drivetune.jobs.errors import InvalidJobArgument, RunStopped
from drivetune.jobs.models import RunStatus
from drivetune.jobs.outcome import RunMetrics, RunOutcome
from drivetune.jobs.problems import ProblemInfo, box_of, describe_problem, optimizer_mismatch
from drivetune.jobs.seeds import run_rng, run_seed
from drivetune.jobs.selection import Candidate
from drivetune.jobs.spec import StudySpec, parse_spec
from drivetune.jobs.summary import StudySummary, feasible_summary
from drivetune.jobs.threads import engine_threads

if TYPE_CHECKING:
    from drivetune.engine.evaluation import GainEvaluation

log = logging.getLogger(__name__)


class ProgressLike(Protocol):
    """What an optimiser callback receives (``drivetune.optimizers.Progress``), read-only."""

    @property
    def iteration(self) -> int: ...
    @property
    def nfev(self) -> int: ...
    @property
    def best_x(self) -> np.ndarray: ...
    @property
    def best_f(self) -> float: ...


RunCallback = Callable[[ProgressLike], bool | None]
"""Called once per optimiser iteration; returning True stops the run."""


@runtime_checkable
class RenewingCallback(Protocol):
    """A run callback that can also be asked, without progress, whether to stop.

    The worker's :class:`~drivetune.jobs.worker.LeaseKeeper` is one: :func:`execute_run` then
    scores every batch in chunks and calls ``renew()`` before each (:mod:`drivetune.jobs.chunks`),
    so a cancel, a lost lease or a shutdown stops the run inside a long iteration.
    """

    def __call__(self, progress: ProgressLike, /) -> bool | None: ...

    def renew(self) -> bool:
        """Renew or check the lease when due; True to stop the run."""
        ...


Executor = Callable[[StudySpec | Mapping[str, Any], int, RunCallback | None], RunOutcome]
"""The signature of :func:`execute_run` (the worker accepts any executor of this shape)."""


def execute_run(
    spec: StudySpec | Mapping[str, Any],
    run_index: int,
    callback: RunCallback | None = None,
    *,
    evaluate: bool = True,
) -> RunOutcome:
    """Run one independent optimiser run of a study and evaluate its best gains.

    Parameters
    ----------
    spec
        The study spec (validated again here, against the hard limits only).
    run_index
        Which run, ``0 <= run_index < spec.runs``; its generator is
        ``default_rng(SeedSequence(spec.seed).spawn(spec.runs)[run_index])``.
    callback
        Called with the optimiser's progress once per iteration; returning True stops the run.
        A :class:`RenewingCallback` is also asked before every chunk of a batch.
    evaluate
        False to skip the evaluation of the best gains: ``stable`` is then None and
        ``metrics`` and ``stability`` are empty; everything else is bit-identical.

    Returns
    -------
    RunOutcome
        Gains, J, nfev, nit, history, metrics, stability.

    Raises
    ------
    RunStopped
        When the callback stopped the run, at the end of an iteration or (a
        :class:`RenewingCallback`) inside one; nothing is evaluated then.
    ValueError
        For a bad problem or optimiser configuration, naming the field.
    """
    # one function: a third is its docstring; parse, optimise, evaluate, in order
    from drivetune.engine.evaluation import evaluate_gains
    from drivetune.engine.problem import Problem
    from drivetune.optimizers import Budget, get_optimizer, minimize

    parsed = parse_spec(spec, operator_limits=False)
    if not 0 <= run_index < parsed.runs:
        raise InvalidJobArgument("run_index", f"must be in [0, {parsed.runs}), got {run_index}")
    # Rebuilt per run on purpose: the JSON spec is what crosses to the worker processes (pickling
    # a Problem and its arrays would not be cheaper) and the build is 0.05 ms against 0.16 s for
    # one run of the paper's problem at 5,000 evaluations (0.03 %, measured on Zen 5, S1 and S3).
    problem = Problem.from_dict(dict(parsed.problem))
    optimizer = get_optimizer(parsed.optimizer.name)
    mismatch = optimizer_mismatch(optimizer.name, optimizer.multi_objective, problem.objectives)
    if mismatch is not None:
        raise InvalidJobArgument(*mismatch)
    stopped_at: list[int] = []

    def relay(progress: ProgressLike) -> bool:
        if callback is not None and callback(progress):
            stopped_at.append(progress.iteration)
            return True
        return False

    threads = engine_threads(default=1)  # workers scale by processes, one core each

    objective = chunked_objective(
        problem,
        threads=threads,
        should_stop=callback.renew if isinstance(callback, RenewingCallback) else None,
    )

    result = minimize(
        parsed.optimizer.name,
        objective,
        box_of(problem),
        budget=Budget(parsed.budget.max_evals),
        rng=run_rng(parsed.seed, parsed.runs, run_index),
        config=dict(parsed.optimizer.config) or None,
        callback=relay,
    )
    if stopped_at:
        raise RunStopped(f"run {run_index} stopped by its callback at iteration {stopped_at[0]}")
    evaluation = (
        evaluate_gains(problem, np.asarray(result.x, dtype=np.float64)) if evaluate else None
    )
    front = front_points(problem, result.front_x, result.front_f)
    J = float(result.fun)
    if front is not None and problem.objectives[0] == "min_damping":
        J = -J  # the recommended point's first objective, in the user's sense
    return RunOutcome(
        index=run_index,
        seed=run_seed(parsed.seed, parsed.runs, run_index),
        gains={name: float(v) for name, v in zip(problem.gain_names, result.x, strict=True)},
        J=J,
        front=front,
        hypervolume=result.hypervolume,
        nfev=int(result.nfev),
        nit=int(result.nit),
        history=tuple((int(i), int(n), float(f)) for i, n, f in result.history),
        stable=None if evaluation is None else evaluation.stable,
        metrics=RunMetrics() if evaluation is None else run_metrics(evaluation),
        stability=None if evaluation is None else evaluation.stability,
        message=str(result.message),
        config=dict(result.config),
    )


def front_points(
    problem: Any, front_x: np.ndarray | None, front_f: np.ndarray | None
) -> list[dict[str, Any]] | None:
    """A run's non-dominated set as stored and sent: ``[{"gains", "objectives"}, ...]``, the
    objectives in the user's sense; None for a single-objective run."""
    if front_x is None or front_f is None:
        return None
    from drivetune.engine.objectives import from_minimised

    names = problem.objectives
    values = from_minimised(names, front_f)
    return [
        {
            "gains": {g: float(v) for g, v in zip(problem.gain_names, x, strict=True)},
            "objectives": {n: float(v) for n, v in zip(names, f, strict=True)},
        }
        for x, f in zip(front_x, values, strict=True)
    ]


def run_metrics(evaluation: GainEvaluation) -> RunMetrics:
    """A run's metrics from the evaluation of its gains: per inertia label and its limits."""
    return RunMetrics(by_inertia=dict(evaluation.metrics), limits=evaluation.limits)


@dataclass(frozen=True)
class StudyResult:
    """All runs of a study computed in-process, with the study summary."""

    runs: tuple[RunOutcome, ...]
    summary: StudySummary

    @property
    def preferred_run_index(self) -> int | None:
        """Index of the preferred run (MODEL.md §9)."""
        return self.summary.preferred_run_index


StudyProgress = Callable[[int, ProgressLike], None]
"""``progress(run_index, optimiser_progress)`` once per iteration of every run."""


def run_study_in_process(
    spec: StudySpec | Mapping[str, Any],
    progress: StudyProgress | None = None,
    *,
    execute: Executor = execute_run,
    info: ProblemInfo | None = None,
) -> StudyResult:
    """Run every run of a study in this process, one after the other, without a database.

    Parameters
    ----------
    spec
        The study spec.
    progress
        Optional per-iteration progress report (e.g. a progress bar).
    execute
        The run executor (:func:`execute_run`).
    info
        The spec's problem as the engine described it (for the bounds of the preferred-run
        rule), from :func:`drivetune.jobs.submission.validate_submission`; described here when
        omitted.

    Returns
    -------
    StudyResult
        The runs in index order and the summary (best, median, worst, mean, std of J, best and
        preferred run), computed exactly as the queue computes it for a stored study.
    """
    parsed = parse_spec(spec)
    if info is None:
        info = describe_problem(parsed.problem)
    outcomes: list[RunOutcome] = []
    for index in range(parsed.runs):
        callback = None if progress is None else _report_to(progress, index)
        outcomes.append(execute(parsed, index, callback))
        log.debug("run %d of %d: J %.6g", index + 1, parsed.runs, outcomes[-1].J)
    candidates = [
        Candidate(index=o.index, J=o.J, gains=o.gains, hypervolume=o.hypervolume) for o in outcomes
    ]
    summary = feasible_summary(
        candidates,
        [o.metrics.feasible for o in outcomes],
        info.gain_bounds,
        tolerance=parsed.selection.tolerance,
        rule=parsed.selection.rule,
        run_counts={s.value: len(outcomes) if s is RunStatus.SUCCEEDED else 0 for s in RunStatus},
    )
    return StudyResult(runs=tuple(outcomes), summary=summary)


def _report_to(progress: StudyProgress, index: int) -> RunCallback:
    def callback(p: ProgressLike) -> None:
        progress(index, p)

    return callback


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) the kernels of every structure.

    Both the batch objective and the evaluation of a result (metrics, stability sweep) are run
    once on the middle of the default box.

    Called once when a worker process starts, before it claims anything, so the first run's
    lease is not spent compiling.
    """
    from drivetune.engine.evaluation import evaluate_gains
    from drivetune.engine.problem import Problem

    for structure in STRUCTURES:
        problem = Problem.from_dict({"structure": structure})
        middle = np.asarray(box_of(problem), dtype=np.float64).mean(axis=1)
        problem.batch_objective(middle[None, :])
        evaluate_gains(problem, middle)
    log.info("engine kernels ready")
