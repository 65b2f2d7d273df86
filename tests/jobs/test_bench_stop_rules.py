"""A bench study's stated stop rules (:mod:`drivetune.jobs.bench_policy`): the twin agrees with
the verification, or a refinement generation stopped paying; otherwise it refines on."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from drivetune.engine.problem import Problem
from drivetune.engine.simulation import Response
from drivetune.jobs.bench_policy import (
    AGREEMENT,
    IMPROVEMENT,
    REFINE_POPULATION,
    Decision,
    StudyState,
    TrialState,
    decide,
)
from drivetune.jobs.bench_twin import Limits, Prediction

EXPERIMENT = {"Ts": 5e-4, "horizon": 2.0, "wref": 1.0, "load": 1.0, "load_time": 1.0}
OPTIMUM = {"kp": 30.0, "ki": 146.1, "k1": 0.3229, "k4": 0.01129}
PREDICTED = 0.1


@dataclass(frozen=True)
class SafeTwin:
    """A twin that predicts J = 0.1 and no torque for anything (the rules, not the gate)."""

    Tc: float = 0.0026

    def predict(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Prediction:
        return Prediction(J=PREDICTED, torque_peak=0.0, shaft_torque_peak=0.0)

    def response(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Response:
        raise NotImplementedError


def run(verification_J: float, tuning_J: Callable[[int], float]) -> tuple[Decision, int]:
    """Drive the policy from a measured identification to its end: the verification measures
    ``verification_J``, the n-th tuning trial ``tuning_J(n)``; the decision and trials sent."""
    trials = [TrialState("identification", "measured", OPTIMUM, 0.2, 0.2)]
    calibration = {"twin_optimum": OPTIMUM, "twin_J": PREDICTED}
    while True:
        state = StudyState(
            Problem(structure=1), EXPERIMENT, Limits(3.0, 4.0), 12, 1, OPTIMUM,
            tuple(trials), calibration,
        )  # fmt: skip
        decision = decide(state, SafeTwin())
        if decision.done:
            return decision, len(trials)
        (proposal,) = decision.proposals
        assert proposal.refusal is None
        n = sum(1 for t in trials if t.kind == "tuning")
        J = verification_J if proposal.kind == "verification" else tuning_J(n)
        trials.append(TrialState(proposal.kind, "measured", proposal.gains, J, PREDICTED))


def test_a_verification_that_agrees_with_its_prediction_ends_the_study() -> None:
    decision, sent = run(PREDICTED * (1 + AGREEMENT / 2), lambda n: 0.0)
    assert sent == 2 and "agrees with its prediction" in decision.reason


def test_a_generation_that_does_not_pay_ends_the_refinement() -> None:
    flat = PREDICTED * 1.05  # the twin is 5 % off: refine; no candidate does better
    decision, sent = run(flat, lambda n: flat * (1 - IMPROVEMENT / 2))
    assert sent == 2 + REFINE_POPULATION
    assert decision.reason.startswith("refinement stopped paying: generation 1 lowered")
    assert decision.recommendation is not None
    assert decision.recommendation["J"] == flat * (1 - IMPROVEMENT / 2)


def test_a_refinement_that_pays_goes_on_to_the_budget() -> None:
    start = PREDICTED * 1.05
    decision, sent = run(start, lambda n: start * (1 - 0.01 * (n + 1)))  # 1 % better each
    assert sent == 12 and "12 of 12 experiments sent" in decision.reason
