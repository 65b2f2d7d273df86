"""Multi-objective problems: which objectives a problem may name and how a batch scores them.

``"objectives": ["J", "aggregate"]`` (two or three names of :data:`OBJECTIVES`) turns a problem
into a multi-objective one; its limits stay constraints. The objectives:

- ``"J"``: eq. (23) over the problem's inertia pair at the problem's plant (with a scenario set
  too: the nominal objective the set is compared against);
- ``"aggregate"``: the score of the problem's scenario set (worst, mean or CVaR of each
  scenario's one-configuration part of eq. (23), :mod:`.scenario_set`); needs ``scenarios``
  with an aggregate other than ``"paper"``;
- ``"shaft_torque_peak"``, ``"torque_peak"``: the worst peak ``|ms|``, ``|me|`` over the
  problem's lanes (p.u.; the definitions of :mod:`.limits`);
- ``"min_damping"``: the least damping ratio of the sampled loop over the lanes, *maximised*
  (the optimisers see it negated; every value a user reads is the damping itself).

A candidate the engine flags unstable scores ``penalty + min(max(value, 0), penalty)`` in every
objective, in the minimised sense (``2·penalty`` when not finite), so it is dominated by every
stable one.

``reference_point`` is the hypervolume's reference point, one value per objective in the user's
units (and sense: a damping, not its negation). Its default, per objective
(:data:`DEFAULT_REFERENCE`): 1.0 for ``J`` and ``aggregate`` (the score of the zero-gain loop is
about 0.8), the torque limit for the two peaks (the largest torque peak a saturated drive can
show) and 0.0 for ``min_damping`` (only damped loops count).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetune.engine.errors import EngineError
from drivetune.engine.limits import LIMIT_KINDS, Limits, total_violation
from drivetune.engine.parameters import check_finite

if TYPE_CHECKING:
    from drivetune.engine.problem import Problem

#: Every objective a problem may name, with its sense.
OBJECTIVES: dict[str, str] = {
    "J": "min",
    "aggregate": "min",
    "shaft_torque_peak": "min",
    "torque_peak": "min",
    "min_damping": "max",
}
#: How many objectives a multi-objective problem names.
OBJECTIVE_COUNTS = (2, 3)
#: The limits an objective is measured through (:mod:`.limits`).
_MEASURED = ("shaft_torque_peak", "torque_peak", "min_damping")
#: A bound no candidate violates, for measuring an objective that is not also a limit.
_LOOSE_BOUND = {"shaft_torque_peak": 100.0, "torque_peak": 100.0, "min_damping": -1.0}


def check_objectives(names: Any) -> tuple[str, ...]:
    """Validate ``problem.objectives``: two or three distinct names of :data:`OBJECTIVES`."""
    if names is None or (isinstance(names, list | tuple) and len(names) == 0):
        return ()
    if not isinstance(names, list | tuple) or not all(isinstance(n, str) for n in names):
        raise EngineError("objectives", f"must be a list of names of {list(OBJECTIVES)}")
    unknown = [name for name in names if name not in OBJECTIVES]
    if unknown:
        raise EngineError(
            "objectives", f"unknown objective {unknown[0]!r} (known: {list(OBJECTIVES)})"
        )
    if len(set(names)) != len(names):
        raise EngineError("objectives", f"each objective at most once, got {list(names)}")
    if len(names) not in OBJECTIVE_COUNTS:
        raise EngineError("objectives", f"name two or three objectives, got {len(names)}")
    return tuple(names)


def default_reference(name: str, torque_limit: float) -> float:
    """The documented default of one objective's hypervolume reference (module docstring)."""
    if name in ("torque_peak", "shaft_torque_peak"):
        return float(torque_limit)
    return 0.0 if name == "min_damping" else 1.0


def check_reference_point(
    value: Any, objectives: tuple[str, ...], torque_limit: float
) -> tuple[float, ...] | None:
    """Validate ``problem.reference_point`` (``None``: the defaults, filled in)."""
    if not objectives:
        if value is not None:
            raise EngineError("reference_point", "only for a problem with objectives")
        return None
    if value is None:
        return tuple(default_reference(name, torque_limit) for name in objectives)
    if not isinstance(value, list | tuple) or len(value) != len(objectives):
        raise EngineError(
            "reference_point", f"one value per objective {list(objectives)}, got {value!r}"
        )
    return tuple(
        check_finite(f"reference_point.{name}", v)
        for name, v in zip(objectives, value, strict=True)
    )


def to_minimised(objectives: Sequence[str], values: np.ndarray) -> np.ndarray:
    """``(..., m)`` values in the user's sense → the optimisers' (maximised ones negated)."""
    signs = np.array([-1.0 if OBJECTIVES[name] == "max" else 1.0 for name in objectives])
    result: np.ndarray = np.asarray(values, dtype=np.float64) * signs
    return result


def from_minimised(objectives: Sequence[str], values: np.ndarray) -> np.ndarray:
    """The inverse of :func:`to_minimised` (the negation is its own inverse)."""
    return to_minimised(objectives, values)


@dataclass(frozen=True)
class ObjectiveScores:
    """A batch scored by every objective of a problem.

    Attributes
    ----------
    values : numpy.ndarray
        ``(n, m)`` in the user's sense and units, finite (penalised when unstable).
    stable : numpy.ndarray
        ``(n,)`` the engine's stability flags (unstable in any of the evaluations).
    violation : numpy.ndarray
        ``(n,)`` total normalised violation of the problem's own limits (0 without limits).
    """

    values: np.ndarray
    stable: np.ndarray
    violation: np.ndarray


def score_objectives(problem: Problem, X: np.ndarray, *, threads: int = 1) -> ObjectiveScores:
    """Score ``(n, d)`` candidates by every objective of ``problem`` (module docstring).

    One evaluation of the problem (its lanes, its limits and the measured objectives as loose
    limits) and, when the problem has a scenario set and names ``"J"``, one of eq. (23)'s pair.
    """
    names = problem.objectives
    if not names:
        raise EngineError("objectives", "the problem names none")
    measured = [name for name in _MEASURED if name in names]
    own = problem.limits.bounds if problem.limits is not None else ()
    merged = dict(own)
    for name in measured:
        merged.setdefault(name, _LOOSE_BOUND[name])
    ordered = tuple((name, merged[name]) for name in LIMIT_KINDS if name in merged)
    limits = Limits(ordered) if ordered else None
    scored = replace(problem, objectives=(), reference_point=None, limits=limits).evaluate(
        X, threads=threads
    )
    stable = scored.stable.copy()
    columns: dict[str, np.ndarray] = {}
    if "aggregate" in names:
        columns["aggregate"] = scored.J
    if "J" in names:
        if problem.scenarios is None:
            columns["J"] = scored.J
        else:
            pair = replace(
                problem, objectives=(), reference_point=None, scenarios=None, limits=None
            ).evaluate(X, threads=threads)
            columns["J"] = pair.J
            stable &= pair.stable
    if measured:
        assert scored.limits is not None
        for name in measured:
            columns[name] = scored.limits.values[name]
    violation = (
        np.zeros(X.shape[0])
        if problem.limits is None or scored.limits is None
        else total_violation(problem.limits, scored.limits.margins)
    )
    penalty = problem.penalty
    values = np.empty((X.shape[0], len(names)))
    for j, name in enumerate(names):
        raw = np.asarray(columns[name], dtype=np.float64)
        finite = np.isfinite(raw)
        sign = -1.0 if OBJECTIVES[name] == "max" else 1.0  # penalised in the minimised sense
        seen = np.clip(np.where(finite, sign * raw, 0.0), 0.0, penalty)
        penalised = sign * np.where(finite, penalty + seen, 2.0 * penalty)
        values[:, j] = np.where(stable & finite, raw, penalised)
    return ObjectiveScores(values=values, stable=stable, violation=violation)
