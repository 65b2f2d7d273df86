"""Scenario sets and limits through the API (issue 21): bad sets refused before anything is
written; a study with a limit run by the real worker stores each limit's value and margin, and a
study whose limit nothing meets says so instead of naming an infeasible best run."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from drivetune.jobs.db import make_engine
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.worker import Worker
from tests.helpers.service import API, assert_problem, count_rows
from tests.helpers.specs import study_spec

SHORT = {"horizon": 1.0, "load_time": 0.5}


@pytest.mark.parametrize(
    ("scenarios", "field"),
    [
        ({}, "scenarios"),
        ({"inertia": [1.0], "plant.T9": [0.1]}, "scenarios.plant.T9"),
        ({"inertia": [1.0 + i / 1000 for i in range(1000)], "plant.Tc": [0.002] * 1000},
         "scenarios"),
        ({"inertia": [1.0, 2.0], "sampling": "latin-hypercube", "count": 10**6},
         "scenarios.count"),
    ],
)  # fmt: skip
def test_bad_sets_are_refused_with_422_naming_the_field_and_nothing_written(
    client: TestClient, db_url: str, scenarios: dict, field: str
) -> None:
    spec = study_spec(problem={"structure": 1, "scenarios": scenarios})
    body = assert_problem(client.post(f"{API}/studies", json=spec), 422)
    text = body["detail"] + " ".join(str(e) for e in body.get("errors") or [])
    assert f"problem.{field}" in text or field in text
    assert count_rows(db_url) == (0, 0)


def _run_all(db_url: str) -> None:
    engine = make_engine(db_url)
    try:
        Worker(JobQueue(engine), owner="limits-test").run(exit_when_idle=True)
    finally:
        engine.dispose()


@pytest.mark.slow
def test_a_study_with_a_limit_over_a_set_stores_feasible_gains_and_margins(
    client: TestClient, db_url: str
) -> None:
    problem = {
        "structure": 1,
        "scenario": SHORT,
        "scenarios": {"inertia": [1.0, 2.0], "plant.Tc": [0.0026, 0.0039], "aggregate": "worst"},
        "limits": {"shaft_torque_peak": 2.5},
    }
    spec = study_spec(problem=problem, optimizer="cmaes", max_evals=300, runs=2)
    created = client.post(f"{API}/studies", json=spec)
    assert created.status_code == 202, created.text
    study_id = created.json()["id"]
    _run_all(db_url)
    study = client.get(f"{API}/studies/{study_id}").json()
    assert study["status"] == "succeeded"
    assert study["problem"]["limits"] == {"shaft_torque_peak": 2.5}
    assert study["summary"]["infeasible_runs"] == []
    assert study["summary"]["no_feasible_gains"] is False
    runs = client.get(f"{API}/studies/{study_id}/runs").json()["items"]
    for run in runs:
        limits = run["metrics"]["limits"]
        assert limits["feasible"] == 1.0 and limits["violation"] == 0.0
        assert limits["shaft_torque_peak"] <= 2.5
        assert limits["shaft_torque_peak_margin"] == pytest.approx(
            2.5 - limits["shaft_torque_peak"]
        )


@pytest.mark.slow
def test_a_study_whose_limit_nothing_meets_reports_no_feasible_gains(
    client: TestClient, db_url: str
) -> None:
    # the shaft carries the rated load torque (1 p.u.) after the load step: 0.5 is unreachable
    problem = {"structure": 1, "scenario": SHORT, "limits": {"shaft_torque_peak": 0.5}}
    spec = study_spec(problem=problem, optimizer="pso", max_evals=200, runs=2)
    created = client.post(f"{API}/studies", json=spec)
    assert created.status_code == 202, created.text
    study_id = created.json()["id"]
    _run_all(db_url)
    study = client.get(f"{API}/studies/{study_id}").json()
    assert study["status"] == "succeeded"
    assert study["summary"]["no_feasible_gains"] is True
    assert study["summary"]["infeasible_runs"] == [0, 1]
    assert study["summary"]["best_run_index"] is None
    assert study["preferred_run_index"] is None
    runs = client.get(f"{API}/studies/{study_id}/runs").json()["items"]
    for run in runs:
        assert run["message"].startswith("no feasible gains found")
        assert run["metrics"]["limits"]["feasible"] == 0.0
        assert run["metrics"]["limits"]["shaft_torque_peak_margin"] < 0.0
