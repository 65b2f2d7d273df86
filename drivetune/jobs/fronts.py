"""Reading stored fronts: a study's union, the recommended point, the best J within a worst case.

A stored front is a run's list of points ``{"gains": {...}, "objectives": {...}}`` in the user's
sense (:mod:`drivetune.engine.objectives`); these functions answer the questions a drive engineer
asks of one front or of the union of a study's fronts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from drivetune.jobs.errors import InvalidJobArgument

Point = Mapping[str, Any]


def minimised(points: Sequence[Point], objectives: Sequence[str]) -> np.ndarray:
    """The front points' objective values in the minimised sense (a damping negated)."""
    from drivetune.engine.objectives import to_minimised

    values = np.array([[p["objectives"][n] for n in objectives] for p in points], dtype=float)
    return to_minimised(objectives, values.reshape(len(points), len(objectives)))


def recommended(points: Sequence[Point], objectives: Sequence[str]) -> Point | None:
    """The recommended point (:data:`drivetune.optimizers.front.RECOMMENDATION`); None if empty."""
    from drivetune.optimizers.front import recommended_index

    if not points:
        return None
    return points[recommended_index(minimised(points, objectives))]


def best_within(points: Sequence[Point], objectives: Sequence[str], within: float) -> Point | None:
    """The point with the best ``J`` whose ``aggregate`` (worst case) is at most ``within``.

    Raises
    ------
    InvalidJobArgument
        Naming ``within`` when the problem does not name both ``J`` and ``aggregate``.
    """
    if "J" not in objectives or "aggregate" not in objectives:
        raise InvalidJobArgument(
            "within", f"needs the objectives J and aggregate; the problem names {list(objectives)}"
        )
    inside = [p for p in points if p["objectives"]["aggregate"] <= within]
    return min(inside, key=lambda p: p["objectives"]["J"]) if inside else None


def union_front(
    fronts: Iterable[tuple[int, Sequence[Point] | None]], objectives: Sequence[str]
) -> list[dict[str, Any]]:
    """Every run's points, each tagged with its ``run_index`` and whether it is non-dominated
    in the union of all of them (``"non_dominated"``)."""
    from drivetune.optimizers.front import non_dominated

    tagged = [{**point, "run_index": index} for index, front in fronts for point in (front or [])]
    if not tagged:
        return []
    keep = set(non_dominated(minimised(tagged, objectives)).tolist())
    return [{**p, "non_dominated": i in keep} for i, p in enumerate(tagged)]
