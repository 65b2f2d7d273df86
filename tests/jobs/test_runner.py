"""The runner on the real engine and optimisers: determinism, stopping, outcome contents."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetune.engine.evaluation import evaluate_gains
from drivetune.engine.problem import Problem
from drivetune.jobs.errors import RunStopped
from drivetune.jobs.problems import describe_problem
from drivetune.jobs.runner import execute_run, run_study_in_process
from drivetune.jobs.selection import Candidate, select_preferred_run
from tests.helpers.specs import study_spec


def small_spec(structure: int = 1, **overrides: object) -> dict[str, object]:
    spec = study_spec(
        runs=3,
        problem={"structure": structure},
        optimizer={"name": "bioa", "config": {"population": 10}},
        budget={"max_evals": 200},
    )
    spec.update(overrides)
    return spec


@pytest.mark.parametrize("structure", [1, 2, 3])
def test_execute_run_is_deterministic_and_complete(structure: int) -> None:
    spec = small_spec(structure)
    first, again, other = execute_run(spec, 1), execute_run(spec, 1), execute_run(spec, 2)
    assert first == again
    assert first.gains != other.gains and first.seed != other.seed
    names = {
        1: ["kp", "ki", "k1", "k4"],
        2: ["kp", "ki", "k1", "k7"],
        3: ["kp", "ki", "k1", "k7", "td"],
    }
    assert list(first.gains) == names[structure]
    assert math.isfinite(first.J) and 0 < first.nfev <= 200
    assert first.history[-1][1] == first.nfev and first.history[-1][2] == first.J
    assert [h[2] for h in first.history] == sorted((h[2] for h in first.history), reverse=True)
    assert set(first.metrics.by_inertia) == {"T2n", "3T2n", "5T2n"}
    # the outcome carries exactly the engine's evaluation of its best gains
    problem = Problem.from_dict({"structure": structure})
    evaluation = evaluate_gains(problem, [first.gains[name] for name in problem.gain_names])
    assert first.stable is evaluation.stable
    assert first.stability == evaluation.stability
    assert first.stored_stability == evaluation.stability.to_dict()
    assert first.metrics.by_inertia == evaluation.metrics and first.metrics.limits is None
    assert first.config["population"] == 10


def test_callback_sees_every_iteration_and_can_stop_the_run() -> None:
    spec = small_spec()
    seen: list[tuple[int, int, float]] = []

    def record(progress: object) -> None:
        seen.append((progress.iteration, progress.nfev, progress.best_f))  # type: ignore[attr-defined]

    outcome = execute_run(spec, 0, record)
    assert seen == list(outcome.history)
    with pytest.raises(RunStopped, match="iteration 2"):
        execute_run(spec, 0, lambda p: p.iteration == 2)


def test_bad_optimizer_configuration_and_index_are_value_errors() -> None:
    with pytest.raises(ValueError, match="population"):
        execute_run(small_spec(optimizer={"name": "bioa", "config": {"population": 0}}), 0)
    with pytest.raises(ValueError, match="run_index"):
        execute_run(small_spec(), 3)


def test_run_study_summarises_all_runs() -> None:
    spec = small_spec()
    calls: list[int] = []
    result = run_study_in_process(spec, progress=lambda index, _p: calls.append(index))
    assert [r.index for r in result.runs] == [0, 1, 2]
    assert sorted(set(calls)) == [0, 1, 2]
    J = [r.J for r in result.runs]
    assert result.summary.best == min(J) and result.summary.worst == max(J)
    assert result.summary.std == pytest.approx(float(np.std(J, ddof=1)))
    candidates = [Candidate(index=r.index, J=r.J, gains=r.gains) for r in result.runs]
    bounds = describe_problem({"structure": 1}).gain_bounds
    assert result.preferred_run_index == select_preferred_run(candidates, bounds)
    assert result.summary.best_run_index == int(np.argmin(J))
    assert result.runs[1] == execute_run(spec, 1)
