"""The safety gate over the identified twin's uncertainty (issue 20, item 4), without a database.

The bench here has five times the model's load inertia (T2 = 5·T2n): the model, whose worst case
is its own robust inertia 3.6·T2n, predicts the model's optimum within a shaft-torque limit of
3.8 p.u.; the identified twin predicts 3.75 at its fitted parameters and more at the corners of
its ±2σ ranges, so with a few per cent of uncertainty the gate must refuse what the model would
have sent.
"""

from __future__ import annotations

from typing import Any

import pytest

from drivetune.engine.problem import Problem
from drivetune.identify import TwinParameters
from drivetune.jobs.bench_calibration import identified_twin
from drivetune.jobs.bench_policy import StudyState, TrialState, decide
from drivetune.jobs.bench_twin import Limits, ModelTwin, gate

EXPERIMENT = {"Ts": 5e-4, "horizon": 2.0, "wref": 1.0, "load": 1.0, "load_time": 1.0}
LIMITS = Limits(torque_peak=3.0, shaft_torque_peak=3.8)
MODEL_OPTIMUM = {"kp": 30.0, "ki": 146.1, "k1": 0.3229, "k4": 0.01129}
HEAVY = TwinParameters(T2=0.285 * 5.0)
PROBLEM = Problem(structure=1)


def calibration(twin: TwinParameters, relative_std: float) -> dict[str, Any]:
    estimates = {
        name: {"value": getattr(twin, name), "std_error": relative_std * getattr(twin, name)}
        for name in ("T1", "T2", "Tc")
    }
    return {
        "identification": {"twin": twin.to_dict(), "estimates": estimates, "residual_rms": 0.0},
        "twin_optimum": dict(MODEL_OPTIMUM),
        "twin_J": 0.3,
    }


def test_the_model_would_send_what_the_identified_twin_refuses() -> None:
    model = ModelTwin(PROBLEM).predict(MODEL_OPTIMUM, EXPERIMENT)
    assert gate(model, LIMITS) is None  # the model's worst case (3.6·T2n) is within the limit
    exact = identified_twin(PROBLEM, EXPERIMENT, calibration(HEAVY, 0.0))
    nominal = exact.predict(MODEL_OPTIMUM, EXPERIMENT)
    assert model.shaft_torque_peak < nominal.shaft_torque_peak < LIMITS.shaft_torque_peak
    assert gate(nominal, LIMITS) is None
    uncertain = identified_twin(PROBLEM, EXPERIMENT, calibration(HEAVY, 0.05))
    worst = uncertain.predict(MODEL_OPTIMUM, EXPERIMENT)
    assert worst.J == nominal.J  # J at the fitted parameters; only the peaks take the worst case
    refusal = gate(worst, LIMITS)
    assert refusal is not None
    assert "predicted peak |ms|" in refusal and "exceeds the limit 3.8" in refusal


@pytest.mark.parametrize("relative_std", [0.0, 0.01, 0.05])
def test_the_worst_case_covers_the_fitted_twin_and_grows_with_the_uncertainty(
    relative_std: float,
) -> None:
    twin = identified_twin(PROBLEM, EXPERIMENT, calibration(HEAVY, relative_std))
    # T1 ± 2σ × Tc ± 2σ (Ti: not fitted here), each simulated at T2 ± 2σ
    assert len(twin.corners) == (1 if relative_std == 0 else 4)
    nominal = identified_twin(PROBLEM, EXPERIMENT, calibration(HEAVY, 0.0))
    worst = twin.predict(MODEL_OPTIMUM, EXPERIMENT)
    fitted = nominal.predict(MODEL_OPTIMUM, EXPERIMENT)
    assert worst.shaft_torque_peak >= fitted.shaft_torque_peak
    assert worst.torque_peak >= fitted.torque_peak
    if relative_std:
        assert worst.shaft_torque_peak > fitted.shaft_torque_peak


def test_after_the_identification_the_policy_sends_nothing_the_gate_refuses() -> None:
    state = StudyState(
        problem=PROBLEM,
        experiment=EXPERIMENT,
        limits=LIMITS,
        max_experiments=6,
        seed=1,
        model_optimum=MODEL_OPTIMUM,
        trials=(TrialState("identification", "measured", MODEL_OPTIMUM, 0.5, 0.5),),
        calibration=calibration(HEAVY, 0.05),
    )
    twin = identified_twin(PROBLEM, EXPERIMENT, state.calibration or {})
    decision = decide(state, twin)
    verification, *rest = decision.proposals
    assert verification.kind == "verification" and verification.refusal is not None
    assert "|ms|" in verification.refusal
    for proposal in rest:  # the refinement goes on from the model's optimum, every candidate gated
        assert proposal.kind == "tuning"
        assert (proposal.refusal is None) == (gate(proposal.predicted, LIMITS) is None)
    assert not decision.done


def test_the_gates_refusal_prints_a_peak_just_over_its_limit_as_over_it() -> None:
    """A peak of 2.50003 against a limit of 2.5 read 'peak |me| 2.5 p.u. exceeds the limit 2.5'."""
    from drivetune.jobs.bench_twin import Limits, Prediction, gate

    refusal = gate(
        Prediction(J=0.4, torque_peak=2.50003, shaft_torque_peak=3.8000001), Limits(2.5, 3.8)
    )
    assert refusal is not None
    assert "peak |me| 2.50003 p.u. exceeds the limit 2.5" in refusal
    assert "peak |ms| 3.8000001 p.u. exceeds the limit 3.8" in refusal
    assert "peak |me| 3.1 p.u." in str(gate(Prediction(0.4, 3.1, 1.0), Limits(2.5, 3.8)))
