"""A bench study's model is tuned so that its optimum passes the study's own gate.

Reported failure: the model's ``auto`` tuning ignored the study's limits, and its optimum on
the paper's problem runs the torque into its limit (peak |me| 3.0, |ms| ≈ 3.5 p.u.), so a study
with |me|, |ms| ≤ 2.5 p.u. — limits many safe gains meet — ended at once: "the gate refused
the model's optimum: nothing safe to send". The model is now tuned again under the limits the
gate applies (on the identification experiment, at both inertias) when its optimum would be
refused.
"""

from __future__ import annotations

from typing import Any

import pytest

from drivetune.jobs import bench_studies as bench
from drivetune.jobs.bench_policy import identification_experiment, initial_state
from drivetune.jobs.bench_twin import Limits, ModelTwin, gate

from .test_bench_studies import TWIN_BUDGET, Bench, body

PROBLEM = {"structure": 1}
"""The paper's problem (2 s, the load at 1 s): its optimum saturates the torque."""
EXPERIMENT = {"Ts": 5e-4, "horizon": 2.0, "wref": 1.0, "load": 1.0, "load_time": 1.0}
TIGHT = Limits(torque_peak=2.5, shaft_torque_peak=2.5)
BUDGET = 300


def _changes(limits: Limits) -> dict[str, Any]:
    return {"problem": PROBLEM, "experiment": EXPERIMENT, "limits": limits.to_dict()}


def _request(limits: Limits) -> bench.BenchStudyRequest:
    return bench.parse_request(body(**_changes(limits)), budget=BUDGET, max_model_samples=10**8)


def _gate_of(state: dict[str, Any], limits: Limits, seed: int) -> str | None:
    problem = _request(limits).problem
    twin = ModelTwin(problem)
    experiment = identification_experiment(EXPERIMENT, seed)
    return gate(twin.predict(state["model_optimum"], experiment), limits)


def test_the_unconstrained_model_optimum_is_beyond_tight_limits() -> None:
    request = _request(TIGHT)
    free = initial_state(request.problem, request.seed, BUDGET)
    assert _gate_of(free, TIGHT, request.seed) is not None  # the failure, without the limits


def test_under_the_study_s_limits_the_model_optimum_passes_the_gate() -> None:
    request = _request(TIGHT)
    state = initial_state(
        request.problem, request.seed, BUDGET, experiment=request.experiment, limits=TIGHT
    )
    assert _gate_of(state, TIGHT, request.seed) is None
    assert state["model_limited"] is True
    assert "exceeds the limit 2.5" in state["model_unconstrained"]["refusal"]


def test_limits_the_optimum_already_meets_leave_the_tuning_as_it_was() -> None:
    loose = Limits(torque_peak=3.0, shaft_torque_peak=4.0)
    request = _request(loose)
    free = initial_state(request.problem, request.seed, BUDGET)
    state = initial_state(
        request.problem, request.seed, BUDGET, experiment=request.experiment, limits=loose
    )
    assert state["model_optimum"] == free["model_optimum"]  # bit for bit
    assert state["model_limited"] is False


@pytest.mark.usefixtures("db_url")
def test_a_study_with_tight_limits_sends_its_identification_trial(db_url: str) -> None:
    made = Bench(db_url, None, **_changes(TIGHT))
    assert made.work()  # the model's tuning, as a worker runs it
    got = made.suggest("bench-a")
    assert got.trial is not None, got.reason
    assert got.trial.kind == "identification"
    assert got.trial.predicted["shaft_torque_peak"] <= TIGHT.shaft_torque_peak
    assert got.trial.predicted["torque_peak"] <= TIGHT.torque_peak
    made.engine.dispose()
    assert TWIN_BUDGET == BUDGET  # the study's model budget is the one the pure tests use
