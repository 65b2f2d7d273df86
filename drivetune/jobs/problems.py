"""What the jobs layer needs to know about a study's problem, asked of the engine."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ProblemInfo:
    """The canonical problem of a study and what is stored with it.

    Attributes
    ----------
    problem
        Canonical problem dict (all defaults filled in, JSON-safe).
    problem_hash
        sha256 hex of the canonical dict: studies of the same problem rank together.
    structure
        Control structure (1, 2 or 3).
    gain_bounds
        Search bounds ``[lo, hi]`` by gain name, in the engine's gain order.
    samples_per_evaluation
        Samples one objective evaluation simulates: the horizon's samples at each of the
        problem's inertias (its cost unit; with a scenario set and the objective ``"J"``, eq.
        (23)'s pair besides).
    objectives
        The objectives of a multi-objective problem (issue 22); empty for one objective.
    """

    problem: dict[str, Any]
    problem_hash: str
    structure: int
    gain_bounds: dict[str, list[float]]
    samples_per_evaluation: int = 0
    objectives: tuple[str, ...] = ()


DescribeProblem = Callable[[Mapping[str, Any]], ProblemInfo]


def describe_problem(problem: Mapping[str, Any]) -> ProblemInfo:
    """Validate a problem dict with the engine and describe it.

    Parameters
    ----------
    problem
        The study's ``problem`` JSON.

    Returns
    -------
    ProblemInfo
        Canonical dict, hash, structure and bounds.

    Raises
    ------
    ValueError
        From the engine, naming the bad field.
    """
    from drivetune.engine import Problem  # the engine pulls in numba: import on first use

    parsed = Problem.from_dict(dict(problem))
    bounds = {
        name: [float(lo), float(hi)]
        for name, (lo, hi) in zip(parsed.gain_names, box_of(parsed), strict=True)
    }
    lanes = len(parsed.lanes[0])
    if "J" in parsed.objectives and parsed.scenarios is not None:
        lanes += len(parsed.inertia)
    return ProblemInfo(
        problem=parsed.to_dict(),
        problem_hash=parsed.problem_hash(),
        structure=int(parsed.structure),
        gain_bounds=bounds,
        samples_per_evaluation=int(parsed.scenario.steps) * lanes,
        objectives=tuple(parsed.objectives),
    )


def optimizer_mismatch(
    optimizer: str, multi_objective: bool, objectives: tuple[str, ...]
) -> tuple[str, str] | None:
    """Why ``optimizer`` cannot run a problem with ``objectives`` (None: it can), as the field a
    user changes and what is wrong: a multi-objective optimiser needs ``problem.objectives``; a
    single-objective one refuses them."""
    if multi_objective and not objectives:
        return (
            "problem.objectives",
            f"{optimizer} searches several objectives; name two or three, "
            'e.g. "objectives": ["J", "aggregate"]',
        )
    if objectives and not multi_objective:
        return (
            "optimizer.name",
            f"{optimizer} searches one objective and the problem names "
            f"{list(objectives)}; use nsga2",
        )
    return None


def box_of(problem: Any) -> np.ndarray:
    """Return the search box of an engine problem as a ``(d, 2)`` array of ``[lo, hi]`` rows.

    The engine's ``Problem.bounds`` holds ``(name, lo, hi)`` triples; ``bounds_array`` is the
    array the optimisers take.
    """
    return np.asarray(problem.bounds_array, dtype=np.float64)
