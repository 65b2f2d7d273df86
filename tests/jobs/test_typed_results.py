"""The typed results' dict forms reproduce what the runner, queue and CLI wrote as dicts."""

from __future__ import annotations

from typing import Any

import numpy as np

from drivetune.engine.evaluation import evaluate_gains
from drivetune.engine.problem import Problem
from drivetune.jobs.outcome import RunMetrics
from drivetune.jobs.runner import execute_run, run_study_in_process
from drivetune.jobs.tune_report import tune_report
from tests.helpers.specs import study_spec

LIMITED = {"structure": 1, "limits": {"shaft_torque_peak": 3.0}}


def _spec(problem: dict[str, Any], runs: int = 1) -> dict[str, Any]:
    return study_spec(
        runs=runs,
        problem=problem,
        optimizer={"name": "bioa", "config": {"population": 10}},
        budget={"max_evals": 40},
    )


def _dict_metrics(problem: Problem, gains: dict[str, float]) -> dict[str, Any]:
    """The metrics dict the runner stored before it carried typed metrics."""
    evaluation = evaluate_gains(problem, [gains[name] for name in problem.gain_names])
    metrics: dict[str, Any] = dict(evaluation.metrics)
    if evaluation.limits is not None:
        metrics["limits"] = dict(evaluation.limits)
    return metrics


def test_run_outcome_json_is_the_former_dict_form() -> None:
    problem = Problem.from_dict(dict(LIMITED))
    outcome = execute_run(_spec(LIMITED), 0)
    evaluation = evaluate_gains(problem, [outcome.gains[n] for n in problem.gain_names])
    data = outcome.to_json_dict()
    assert data["metrics"] == _dict_metrics(problem, outcome.gains)
    assert "limits" in data["metrics"] and outcome.metrics.limits is not None
    assert data["stability"] == evaluation.stability.to_dict()
    assert list(data) == [
        "index", "seed", "gains", "J", "nfev", "nit", "stable", "history",
        "metrics", "stability", "message", "config",
    ]  # fmt: skip
    assert outcome.metrics.feasible is (outcome.metrics.limits["feasible"] == 1.0)
    assert RunMetrics.from_dict(data["metrics"]) == outcome.metrics


def test_unevaluated_outcome_stores_empty_metrics_and_stability() -> None:
    outcome = execute_run(_spec({"structure": 1}), 0, evaluate=False)
    assert outcome.metrics == RunMetrics() and outcome.stability is None
    data = outcome.to_json_dict()
    assert data["metrics"] == {} and data["stability"] == {}
    assert RunMetrics.from_dict(None) == RunMetrics() and RunMetrics().feasible
    assert not RunMetrics(limits={"feasible": 0.0}).feasible


def test_tune_report_is_the_former_hand_built_report() -> None:
    result = run_study_in_process(_spec({"structure": 1}, runs=2))
    by_hand = {
        "runs": [
            {"index": o.index, "seed": o.seed, "gains": o.gains, "J": o.J, "nfev": o.nfev}
            for o in result.runs
        ],
        "summary": result.summary.to_dict(),
    }
    assert tune_report(result.runs, result.summary).to_dict() == by_hand
    summary = by_hand["summary"]
    assert list(summary) == [
        "count", "best", "median", "worst", "mean", "std", "measure", "best_run_index",
        "preferred_run_index", "selection", "runs", "infeasible_runs", "no_feasible_gains",
    ]  # fmt: skip
    assert summary["best"] == min(o.J for o in result.runs)
    assert summary["infeasible_runs"] == [] and summary["no_feasible_gains"] is False
    assert np.isfinite(summary["std"])
