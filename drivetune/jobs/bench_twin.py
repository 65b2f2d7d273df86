"""The bench's digital twin as a bench study's policy sees it: predictions and the safety gate.

A twin predicts what a trial's gains do on the bench in the trial's experiment: the bench
objective J (:func:`drivetune.engine.metrics.bench_objective`, the same function that scores the
measured traces) and the peaks |me| and |ms| over its parameter uncertainty, worst case. The
safety gate (:func:`gate`) refuses a candidate whose predicted worst-case peak exceeds the study's
limits.

Two twins: :class:`ModelTwin`, the study's problem (the model) as it was submitted, whose only
uncertainty is the problem's own load-inertia range (``inertia``, nominal and robust T2), which
gates the identification trial; and :class:`IdentifiedTwin`, built from the calibration
(:mod:`drivetune.jobs.bench_calibration`: every effect the engine models fitted to the
identification trial's traces, each with its standard error), which gates and predicts every
later trial worst case over the corners of the identified ranges.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from drivetune.engine.metrics import expected_measured_bench_objective
from drivetune.engine.parameters import Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import Response, simulate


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

    def response(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Response:
        """The closed-loop response the twin predicts at its nominal parameters."""
        ...


def step_scenario(experiment: Mapping[str, Any], base: Scenario) -> Scenario:
    """The engine's scenario of an experiment: ``base``'s effects (noise, encoders, delay) with
    the experiment's load, horizon and Ts, and its reference when that is a step (a number; a
    reference per sample is :func:`experiment_reference`'s, and the scenario keeps its last
    value)."""
    wref = experiment["wref"]
    return replace(
        base,
        horizon=float(experiment["horizon"]),
        Ts=float(experiment["Ts"]),
        wref=float(wref[-1] if isinstance(wref, list | tuple) else wref),
        load=float(experiment["load"]),
        load_time=float(experiment["load_time"]),
    )


def experiment_reference(experiment: Mapping[str, Any]) -> np.ndarray | None:
    """The experiment's reference per sample, or None for a step."""
    wref = experiment["wref"]
    return np.asarray(wref, dtype=np.float64) if isinstance(wref, list | tuple) else None


@dataclass(frozen=True)
class ModelTwin:
    """The study's problem as the twin: nominal T2 for J, both inertias for the peaks."""

    problem: Problem

    @property
    def Tc(self) -> float:
        return self.problem.plant.Tc

    def predict(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Prediction:
        J, torque, shaft = _simulated(self.problem, gains, experiment, self.problem.inertia)
        return Prediction(J=J, torque_peak=torque, shaft_torque_peak=shaft)

    def response(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Response:
        return _response(self.problem, gains, experiment, self.problem.inertia[:1])


@dataclass(frozen=True)
class IdentifiedTwin:
    """The identified twin: J at the fitted parameters, the peaks worst case over the corners
    of the identified ranges.

    ``nominal`` is the twin's problem at the fitted parameters (its second lane, unused for J,
    at T2 + 2σ); ``corners`` the same at every combination of T1, Tc and Ti at ±2σ (clipped to
    positive values), each simulated at T2 ± 2σ, so the gate judges 2⁴ = 16 corners plus the
    nominal twin.
    """

    nominal: Problem
    corners: tuple[Problem, ...]
    t2_scales: tuple[float, float]

    @property
    def Tc(self) -> float:
        return self.nominal.plant.Tc

    def predict(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Prediction:
        J, torque, shaft = _simulated(self.nominal, gains, experiment, (1.0,))
        for corner in self.corners:
            _, corner_torque, corner_shaft = _simulated(corner, gains, experiment, self.t2_scales)
            torque, shaft = max(torque, corner_torque), max(shaft, corner_shaft)
        return Prediction(J=J, torque_peak=torque, shaft_torque_peak=shaft)

    def response(self, gains: Mapping[str, float], experiment: Mapping[str, Any]) -> Response:
        return _response(self.nominal, gains, experiment, (1.0,))


def _response(
    problem: Problem,
    gains: Mapping[str, float],
    experiment: Mapping[str, Any],
    scales: tuple[float, ...],
) -> Response:
    return simulate(
        problem.structure,
        gains,
        t2_scales=scales,
        plant=problem.plant,
        observer=problem.observer,
        scenario=step_scenario(experiment, problem.scenario),
        options=problem.options,
        reference=experiment_reference(experiment),
    )


def _simulated(
    problem: Problem,
    gains: Mapping[str, float],
    experiment: Mapping[str, Any],
    scales: tuple[float, ...],
) -> tuple[float, float, float]:
    """J in the first lane and the peaks over all lanes of ``problem`` for one step
    experiment.

    J is predicted like for like with what the service measures: the bench objective of the
    traces a bench would *record*, whose speeds carry the measurement noise (the problem's
    ``noise_sigma``: the identified noise level for an identified twin), in expectation
    (:func:`~drivetune.engine.metrics.expected_measured_bench_objective`). Scored on the twin's
    noise-free states instead, every measurement sat 1–3 % above its prediction.
    """
    response = _response(problem, gains, experiment, scales)
    J = expected_measured_bench_objective(
        response.wref,
        response.omega_motor[0],
        response.omega_load[0],
        response.torque_motor[0],
        response.load,
        problem.scenario.noise_sigma,
        problem.weights,
    )
    return (
        J if np.isfinite(J) else float("inf"),
        _peak(response.torque_motor),
        _peak(response.torque_shaft),
    )


def _peak(signal: np.ndarray) -> float:
    peak = float(np.max(np.abs(signal)))
    return peak if np.isfinite(peak) else float("inf")


def _over(value: float, limit: float) -> str:
    """``value`` (above ``limit``) with the fewest digits, from 4, that still read above it."""
    for digits in range(4, 18):
        text = f"{value:.{digits}g}"
        if float(text) > limit:
            return text
    return repr(value)


def gate(prediction: Prediction, limits: Limits) -> str | None:
    """The safety gate: None to send the candidate, else the reason it is refused."""
    reasons = []
    if not np.isfinite(prediction.J):
        reasons.append("the twin predicts a diverging response")
    if prediction.torque_peak > limits.torque_peak:
        reasons.append(
            f"predicted peak |me| {_over(prediction.torque_peak, limits.torque_peak)} p.u. "
            "exceeds the limit "
            f"{limits.torque_peak:g}"
        )
    if prediction.shaft_torque_peak > limits.shaft_torque_peak:
        reasons.append(
            f"predicted peak |ms| {_over(prediction.shaft_torque_peak, limits.shaft_torque_peak)} "
            "p.u. exceeds the limit "
            f"{limits.shaft_torque_peak:g}"
        )
    return "; ".join(reasons) or None
