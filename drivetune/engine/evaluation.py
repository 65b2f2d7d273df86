"""Everything a study stores about one gain set: J, metrics at three inertias, stability sweep.

:func:`evaluate_gains` is the one way to evaluate a gain set; it scores through
:meth:`Problem.evaluate <drivetune.engine.problem.Problem.evaluate>`, the one way to score.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.engine.metrics import Metrics, response_metrics
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import Response, gain_matrix
from drivetune.engine.stability import StabilitySweep, stability_sweep

#: The inertias of the paper's metric comparison (Fig. 8), as labels and multiples of T2n.
METRIC_INERTIAS: dict[str, float] = {"T2n": 1.0, "3T2n": 3.0, "5T2n": 5.0}
#: The stability sweep of Fig. 9: T2 from T2n to 5·T2n.
SWEEP_SCALES: tuple[float, ...] = tuple(float(s) for s in np.linspace(1.0, 5.0, 9))


@dataclass(frozen=True)
class GainEvaluation:
    """What a study stores about one gain set of a problem.

    Attributes
    ----------
    gains
        The gain set by name, in the problem's gain order.
    J, stable
        Eq. (23) and the stability flag, exactly as the optimiser saw them.
    metrics
        Metrics (MODEL.md §8) at each inertia of :data:`METRIC_INERTIAS`, keyed by its label.
    stability
        The stability sweep over :data:`SWEEP_SCALES` (Fig. 9, MODEL.md §10).
    limits
        With the problem's limits: each limit's worst value over the scenarios, its bound and
        margin, the total normalised violation and ``feasible`` (1.0/0.0)
        (:meth:`drivetune.engine.limits.LimitValues.of`); None without limits.
    """

    gains: dict[str, float]
    J: float
    stable: bool
    metrics: dict[str, Metrics]
    stability: StabilitySweep
    limits: Metrics | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"gains", "J", "stable", "metrics", "stability"}`` and, with
        limits, ``"limits"``."""
        out: dict[str, Any] = {
            "gains": dict(self.gains),
            "J": self.J,
            "stable": self.stable,
            "metrics": {label: dict(m) for label, m in self.metrics.items()},
            "stability": self.stability.to_dict(),
        }
        if self.limits is not None:
            out["limits"] = dict(self.limits)
        return out


def metrics_by_inertia(response: Response, labels: Sequence[str]) -> dict[str, Metrics]:
    """Metrics of each inertia row of a response, keyed by ``labels``."""
    return {
        label: response_metrics(
            response.t,
            response.wref,
            response.omega_motor[row],
            response.omega_load[row],
            response.torque_motor[row],
            response.torque_shaft[row],
            load_step_index=response.load_step_index,
            torque_limit=response.torque_limit,
            Ts=response.Ts,
        )
        for row, label in enumerate(labels)
    }


def evaluate_gains(problem: Problem, x: np.ndarray | Sequence[float]) -> GainEvaluation:
    """Evaluate one candidate of ``problem`` (a vector in gain order)."""
    vector = gain_matrix(problem.structure, x)[0]
    gains = {name: float(v) for name, v in zip(problem.gain_names, vector, strict=True)}
    scored = problem.evaluate(vector[None, :])
    response = problem.simulate(gains, t2_scales=tuple(METRIC_INERTIAS.values()))
    return GainEvaluation(
        gains=gains,
        J=float(scored.J[0]),
        stable=bool(scored.stable[0]),
        limits=(
            None
            if scored.limits is None or problem.limits is None
            else dict(scored.limits.of(problem.limits, 0))
        ),
        metrics=metrics_by_inertia(response, tuple(METRIC_INERTIAS)),
        stability=stability_sweep(
            problem.structure,
            gains,
            t2_scales=SWEEP_SCALES,
            plant=problem.plant,
            observer=problem.observer,
            Ts=problem.scenario.Ts,
            delay=problem.delay,
            ideal_feedback=problem.ideal_feedback,
        ),
    )
