"""The bench's digital twin as a bench study's policy sees it: predictions and the safety gate.

A twin predicts what a trial's gains do on the bench in the trial's experiment: the bench
objective J (:func:`drivetune.engine.metrics.bench_objective`, the same function that scores the
measured traces) and the peaks |me| and |ms| over its parameter uncertainty, worst case. The
safety gate (:func:`gate`) refuses a candidate whose predicted worst-case peak exceeds the study's
limits.

What is here today is :class:`ModelTwin`: the study's problem (the model) as it was submitted,
whose only uncertainty is the problem's own load-inertia range (``inertia``, nominal and robust
T2). Still to come (issue 20, item 2): the identified twin. :func:`drivetune.identify.identify`
already fits T1, T2, Tc (and the current-loop lag and delay) with standard errors to
:class:`drivetune.identify.Traces` — what :func:`drivetune.jobs.bench_traces.parse_traces`
returns for every result — and the closed loop on the twin needs the engine's model of the
bench's imperfections (friction, damping, lag, delay), which is being added. That twin
implements the same :class:`Twin` protocol (``predict`` taking the worst case over its
identified ranges and ``Tc`` for the shaft-torque estimate), and
:func:`drivetune.jobs.bench_policy.decide` takes it in place of the model's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from drivetune.engine.metrics import bench_objective
from drivetune.engine.parameters import Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import simulate


@dataclass(frozen=True)
class Limits:
    """The study's limits on the peak |me| and |ms| of any experiment (p.u.)."""

    torque_peak: float
    shaft_torque_peak: float

    def to_dict(self) -> dict[str, float]:
        return {"torque_peak": self.torque_peak, "shaft_torque_peak": self.shaft_torque_peak}


@dataclass(frozen=True)
class Prediction:
    """What a twin predicts for one trial: J at its nominal parameters, worst-case peaks."""

    J: float
    torque_peak: float
    shaft_torque_peak: float

    def to_dict(self) -> dict[str, float]:
        return {
            "J": self.J,
            "torque_peak": self.torque_peak,
            "shaft_torque_peak": self.shaft_torque_peak,
        }


class Twin(Protocol):
    """A model of the bench a policy predicts and gates with."""

    @property
    def Tc(self) -> float:
        """The shaft time constant (s) the measured shaft torque is estimated with."""
        ...

    def predict(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Prediction:
        """J at the nominal parameters and the worst-case peaks over the uncertainty."""
        ...


def step_scenario(experiment: Mapping[str, Any], base: Scenario) -> Scenario:
    """The engine's scenario of a step experiment (``wref`` a number): ``base``'s effects
    (noise, encoders, delay) with the experiment's reference, load, horizon and Ts."""
    return replace(
        base,
        horizon=float(experiment["horizon"]),
        Ts=float(experiment["Ts"]),
        wref=float(experiment["wref"]),
        load=float(experiment["load"]),
        load_time=float(experiment["load_time"]),
    )


@dataclass(frozen=True)
class ModelTwin:
    """The study's problem as the twin: nominal T2 for J, both inertias for the peaks."""

    problem: Problem

    @property
    def Tc(self) -> float:
        return self.problem.plant.Tc

    def predict(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Prediction:
        problem = self.problem
        response = simulate(
            problem.structure,
            gains,
            t2_scales=problem.inertia,
            plant=problem.plant,
            observer=problem.observer,
            scenario=step_scenario(experiment, problem.scenario),
            options=problem.options,
        )
        J = bench_objective(
            response.wref,
            response.omega_motor[0],
            response.omega_load[0],
            response.torque_motor[0],
            response.load,
            problem.weights,
        )
        return Prediction(
            J=J if np.isfinite(J) else float("inf"),
            torque_peak=_peak(response.torque_motor),
            shaft_torque_peak=_peak(response.torque_shaft),
        )


def _peak(signal: np.ndarray) -> float:
    peak = float(np.max(np.abs(signal)))
    return peak if np.isfinite(peak) else float("inf")


def gate(prediction: Prediction, limits: Limits) -> str | None:
    """The safety gate: None to send the candidate, else the reason it is refused."""
    reasons = []
    if not np.isfinite(prediction.J):
        reasons.append("the twin predicts a diverging response")
    if prediction.torque_peak > limits.torque_peak:
        reasons.append(
            f"predicted peak |me| {prediction.torque_peak:.4g} p.u. exceeds the limit "
            f"{limits.torque_peak:g}"
        )
    if prediction.shaft_torque_peak > limits.shaft_torque_peak:
        reasons.append(
            f"predicted peak |ms| {prediction.shaft_torque_peak:.4g} p.u. exceeds the limit "
            f"{limits.shaft_torque_peak:g}"
        )
    return "; ".join(reasons) or None
