"""Summary statistics of a study's runs and the choice of its preferred run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast

import numpy as np

from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.selection import Candidate, is_multi_objective, select_preferred_run


def summarize_fitness(
    values: Sequence[float], *, maximise: bool = False
) -> dict[str, float | int | None]:
    """Return best, median, worst, mean and std of J over the succeeded runs.

    Parameters
    ----------
    values
        J of every succeeded run (finite), or with ``maximise`` a score where larger is
        better (a multi-objective run's hypervolume, issue 22).
    maximise
        ``best`` is then the largest value and ``worst`` the smallest.

    Returns
    -------
    dict
        ``{"count", "best", "median", "worst", "mean", "std"}``; ``std`` is the sample standard
        deviation (``ddof=1``; 0 for a single run); all None but ``count`` when empty.
    """
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return {"count": 0, "best": None, "median": None, "worst": None, "mean": None, "std": None}
    if not np.all(np.isfinite(array)):
        raise InvalidJobArgument("values", "must be finite")
    low, high = float(array.min()), float(array.max())
    return {
        "count": int(array.size),
        "best": high if maximise else low,
        "median": float(np.median(array)),
        "worst": low if maximise else high,
        "mean": float(array.mean()),
        "std": float(array.std(ddof=1)) if array.size > 1 else 0.0,
    }


def is_feasible(metrics: Mapping[str, Any] | None) -> bool:
    """Whether a run's stored metrics say its gains meet the problem's limits (True without
    limits): the runner stores ``metrics["limits"]["feasible"]``, 1.0 or 0.0."""
    limits = (metrics or {}).get("limits")
    return not isinstance(limits, Mapping) or limits.get("feasible", 1.0) != 0.0


def feasible_summary(
    candidates: Sequence[Candidate],
    metrics: Sequence[Mapping[str, Any] | None],
    bounds: Mapping[str, Sequence[float]],
    **selection: Any,
) -> dict[str, Any]:
    """:func:`study_summary` over the runs whose gains meet the problem's limits.

    A run that found no feasible gains is left out of the statistics, the best and the
    preferred run, and listed under ``infeasible_runs``; ``no_feasible_gains`` is True when no
    run found any.
    """
    flags = [is_feasible(m) for m in metrics]
    summary = study_summary(
        [c for c, ok in zip(candidates, flags, strict=True) if ok], bounds, **selection
    )
    summary["infeasible_runs"] = [
        c.index for c, ok in zip(candidates, flags, strict=True) if not ok
    ]
    summary["no_feasible_gains"] = bool(candidates) and not any(flags)
    return summary


def study_summary(
    candidates: Sequence[Candidate],
    bounds: Mapping[str, Sequence[float]],
    *,
    tolerance: float,
    rule: str,
    run_counts: Mapping[str, int] | None = None,
) -> dict[str, Any]:
    """Return the summary of a finished study: J statistics, best and preferred run.

    A multi-objective study (every candidate carries a hypervolume, issue 22) is summarised by
    hypervolume instead: the statistics are of the runs' hypervolumes (``best`` the largest),
    the best run is the one with the largest, and the preferred run is chosen among the runs
    whose hypervolume is within ``tolerance`` of the largest (:attr:`Candidate.score`).

    Parameters
    ----------
    candidates
        The succeeded runs.
    bounds
        Search bounds by gain name (for the preferred-run rule).
    tolerance, rule
        The preferred-run selection (see :func:`drivetune.jobs.selection.select_preferred_run`).
    run_counts
        Runs by status, stored alongside when given.

    Returns
    -------
    dict
        :func:`summarize_fitness` plus ``measure`` (``"J"`` or ``"hypervolume"``: what the
        statistics are of), ``best_run_index``, ``preferred_run_index``, ``selection``
        (tolerance and rule) and ``runs`` (counts by status) when given.
    """
    by_hypervolume = is_multi_objective(candidates)
    values = [c.hypervolume if by_hypervolume else c.J for c in candidates]
    summary: dict[str, Any] = summarize_fitness(
        [float(cast(float, v)) for v in values], maximise=by_hypervolume
    )
    summary["measure"] = "hypervolume" if by_hypervolume else "J"
    best = min(candidates, key=lambda c: (c.score, c.index), default=None)
    summary["best_run_index"] = best.index if best is not None else None
    summary["preferred_run_index"] = select_preferred_run(
        candidates, bounds, tolerance=tolerance, rule=rule
    )
    summary["selection"] = {"tolerance": tolerance, "rule": rule}
    if run_counts is not None:
        summary["runs"] = dict(run_counts)
    return summary
