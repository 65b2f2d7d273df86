"""The robustness map of one gain set: its score and every limit over an inertia × Tc grid.

Each grid point is one scenario of a :mod:`.scenario_set` grid (``inertia`` × ``plant.Tc``),
simulated in one batch in the kernel's lanes: the per-scenario score
``0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL|``, whether the run is stable there
(no divergence, no torque held at the limit in the tail, no growth of the linear loop), and the
value of each of the problem's limits, so that a user sees where gains fail before putting them
on a drive (issue 21, item 4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from drivetune.engine.errors import EngineError
from drivetune.engine.limits import (
    LIMIT_KINDS,
    LIMIT_UNITS,
    Limits,
    lane_min_damping,
    limit_margin,
    limit_values,
)
from drivetune.engine.parameters import FIELD_RANGES
from drivetune.engine.problem import Problem
from drivetune.engine.scenario_set import ScenarioSet
from drivetune.engine.simulation import (
    controller_coefficients,
    gain_matrix,
    lane_matrices,
    linear_stability,
    run_batch,
)


@dataclass(frozen=True)
class RobustnessMap:
    """Scores and limit values over the grid: arrays of shape ``(len(inertia), len(tc))``."""

    inertia: tuple[float, ...]
    tc_factor: tuple[float, ...]
    J: np.ndarray
    stable: np.ndarray
    limits: dict[str, np.ndarray]
    bounds: dict[str, float]
    margins: dict[str, np.ndarray]
    feasible: np.ndarray

    def broken(self, name: str) -> np.ndarray:
        """Where limit ``name`` breaks the problem's bound (all False when it has none)."""
        if name not in self.margins:
            return np.zeros(self.J.shape, dtype=bool)
        result: np.ndarray = self.margins[name] < 0.0
        return result

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: the axes and one row-major nested list per quantity.

        ``margins`` holds the problem's limits only (bound − value for an upper bound,
        value − bound for ``min_damping``; ≥ 0 met); ``feasible`` is stable and every margin
        met. Non-finite numbers (a diverged plant) become ``None``.
        """
        return {
            "inertia": list(self.inertia),
            "tc_factor": list(self.tc_factor),
            "J": _json_grid(self.J),
            "stable": self.stable.tolist(),
            "feasible": self.feasible.tolist(),
            "limits": {name: _json_grid(values) for name, values in self.limits.items()},
            "units": {name: LIMIT_UNITS[name] for name in self.limits},
            "bounds": dict(self.bounds),
            "margins": {name: _json_grid(values) for name, values in self.margins.items()},
        }


def _json_grid(values: np.ndarray) -> list[list[float | None]]:
    return [[float(v) if np.isfinite(v) else None for v in row] for row in values.tolist()]


def _shaft_constants(problem: Problem, tc_factor: Sequence[float]) -> list[float]:
    """``factor·Tc`` for each factor; one outside the engine's Tc range raises naming the
    factor given (``tc``), not the product."""
    low, high = FIELD_RANGES["plant.Tc"]
    tcs = [factor * problem.plant.Tc for factor in tc_factor]
    for factor, Tc in zip(tc_factor, tcs, strict=True):
        if not low <= Tc <= high:
            raise EngineError(
                "tc",
                f"the factor {factor:g} gives Tc = {Tc:.3g} s, outside plant.Tc's "
                f"[{low:g}, {high:g}] s (the problem's Tc is {problem.plant.Tc:g} s)",
            )
    return tcs


DEFAULT_TC_FACTORS = (0.5, 1.0, 2.0)
"""The map's shaft Tc factors when none are given (1 alone with ideal feedback)."""


def tc_factors(problem: Problem, given: Sequence[float] | None) -> tuple[float, ...]:
    """The map's Tc factors: ``given``, else :data:`DEFAULT_TC_FACTORS`, or the factor 1
    alone where the problem feeds ideal derivatives (:func:`_tc_axis`)."""
    if given is not None:
        return tuple(float(v) for v in given)
    return (1.0,) if problem.ideal_feedback else DEFAULT_TC_FACTORS


def _tc_axis(problem: Problem, tc_factor: Sequence[float]) -> dict[str, list[float]]:
    """The grid's ``plant.Tc`` axis; none with ideal feedback, whose true derivatives are
    eq. (1)'s at the problem's own plant (its map is over inertia alone: ``tc`` must be 1)."""
    if not problem.ideal_feedback:
        return {"plant.Tc": _shaft_constants(problem, tc_factor)}
    if list(tc_factor) != [1.0]:
        raise EngineError(
            "tc",
            "with ideal_feedback the map is over inertia alone (the true derivatives are "
            "eq. (1)'s at the problem's Tc): give the one factor 1",
        )
    return {}


def robustness_map(
    problem: Problem,
    x: np.ndarray | Sequence[float],
    inertia: Sequence[float],
    tc_factor: Sequence[float] | None = None,
) -> RobustnessMap:
    """Score the gain vector ``x`` of ``problem`` at every inertia × Tc-factor point.

    ``Tc = factor·problem.plant.Tc`` (:func:`tc_factors`; with ideal feedback only the factor 1).
    Every limit is evaluated (the problem's bounds, where it
    has limits, are returned to mark failures); the scenario set and the limits of ``problem``
    itself are replaced by the grid.
    """
    tc_factor = tc_factors(problem, tc_factor)
    grid = ScenarioSet.from_dict(
        {"inertia": list(inertia), **_tc_axis(problem, tc_factor), "aggregate": "mean"}
    )
    every = Limits(tuple((name, 0.0 if name != "min_damping" else -1.0) for name in LIMIT_KINDS))
    mapped = replace(problem, scenarios=grid, limits=every)
    X = gain_matrix(problem.structure, x)
    out = run_batch(
        problem.structure,
        X,
        **mapped.loop_arguments,
        squared=problem.error == "squared",
        tail_fraction=problem.tail_fraction,
        per_lane=True,
    )
    assert out.lane_sums is not None and out.lane_stats is not None
    w = problem.weights
    terms = out.lane_sums[:, :, 0]
    score = (
        w.tracking * terms[0] + w.torsion * terms[1] + w.effort_nominal * terms[2]
    ) / problem.scenario.steps
    saturated = problem.plant.torque_limit * (1.0 - 1e-12)
    stable = np.isfinite(score) & (out.peak_speed[:, 0] <= problem.divergence_limit)
    if problem.tail_fraction != 0.0:
        stable &= out.tail_torque[:, 0] < saturated
    scales, lanes = mapped.lanes
    if not mapped.bench_effects:
        stable &= linear_stability(
            problem.structure, X, plant=problem.plant, observer=problem.observer,
            Ts=problem.scenario.Ts, scales=scales, options=problem.options, lanes=lanes,
        )[:, 0]  # fmt: skip
    ctrl, delay_steps = controller_coefficients(
        problem.structure, X, problem.scenario.Ts, problem.delay
    )
    damping = lane_min_damping(
        ctrl, delay_steps,
        lane_matrices(problem.plant, problem.observer, problem.scenario.Ts, scales, lanes),
        Ts=problem.scenario.Ts, T1=problem.plant.T1, Tc=problem.plant.Tc,
        transport=problem.delay == "transport",
    )  # fmt: skip
    # every lane as its own "candidate": (5, M, 1) statistics read as (5, 1, M)
    values = limit_values(
        every,
        np.ascontiguousarray(out.lane_stats.transpose(0, 2, 1)),
        problem.scenario.Ts,
        problem.scenario.wref,
        damping.T,
    )
    shape = (len(inertia), len(tc_factor))
    margins: dict[str, np.ndarray] = {}
    feasible = stable.reshape(shape).copy()
    if problem.limits is not None:
        for name, bound in problem.limits.bounds:
            margins[name] = limit_margin(name, bound, values.values[name]).reshape(shape)
            feasible &= margins[name] >= 0.0
    return RobustnessMap(
        inertia=tuple(float(v) for v in inertia),
        tc_factor=tuple(float(v) for v in tc_factor),
        J=score.reshape(shape),
        stable=stable.reshape(shape),
        limits={name: values.values[name].reshape(shape) for name in LIMIT_KINDS},
        bounds={} if problem.limits is None else problem.limits.to_dict(),
        margins=margins,
        feasible=feasible,
    )
