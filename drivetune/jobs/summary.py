"""Summary statistics of a study's runs and the choice of its preferred run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.selection import Candidate, is_multi_objective, select_preferred_run

#: The statistics of a study's J (or hypervolume), in the order ``drivetune tune`` prints them.
STATISTICS: tuple[str, ...] = ("best", "median", "worst", "mean", "std")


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


@dataclass(frozen=True)
class Selection:
    """The preferred-run rule a summary was chosen by (MODEL.md §9)."""

    tolerance: float
    rule: str


@dataclass(frozen=True)
class StudySummary:
    """The summary of a finished study: statistics, best and preferred run.

    Attributes
    ----------
    count, best, median, worst, mean, std
        :func:`summarize_fitness` of the runs' J (of their hypervolumes when ``measure`` is
        ``"hypervolume"``); all None but ``count`` without runs.
    measure
        ``"J"`` or ``"hypervolume"``: what the statistics are of.
    best_run_index, preferred_run_index
        The run of the best value and the run the selection rule prefers (None without runs).
    selection
        The preferred-run rule.
    runs
        Runs by status, when the summary was given them.
    infeasible_runs, no_feasible_gains
        With :func:`feasible_summary`: the runs left out for missing the problem's limits and
        whether no run found feasible gains; None from :func:`study_summary` alone.
    """

    count: int
    best: float | None
    median: float | None
    worst: float | None
    mean: float | None
    std: float | None
    measure: str
    best_run_index: int | None
    preferred_run_index: int | None
    selection: Selection
    runs: Mapping[str, int] | None = None
    infeasible_runs: tuple[int, ...] | None = None
    no_feasible_gains: bool | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> StudySummary:
        """Read the stored form (:meth:`to_dict`) back."""
        infeasible = data.get("infeasible_runs")
        return cls(
            count=data["count"],
            best=data["best"],
            median=data["median"],
            worst=data["worst"],
            mean=data["mean"],
            std=data["std"],
            measure=data.get("measure", "J"),
            best_run_index=data["best_run_index"],
            preferred_run_index=data["preferred_run_index"],
            selection=Selection(**data["selection"]),
            runs=data.get("runs"),
            infeasible_runs=None if infeasible is None else tuple(infeasible),
            no_feasible_gains=data.get("no_feasible_gains"),
        )

    def statistic(self, name: str) -> float | None:
        """One of the statistics by name (``best``, ``median``, ``worst``, ``mean``, ``std``)."""
        if name not in STATISTICS:
            raise KeyError(name)
        value: float | None = getattr(self, name)
        return value

    def to_dict(self) -> dict[str, Any]:
        """The stored and served form, in this key order; ``runs``, ``infeasible_runs`` and
        ``no_feasible_gains`` only when set."""
        out: dict[str, Any] = {
            "count": self.count,
            "best": self.best,
            "median": self.median,
            "worst": self.worst,
            "mean": self.mean,
            "std": self.std,
            "measure": self.measure,
            "best_run_index": self.best_run_index,
            "preferred_run_index": self.preferred_run_index,
            "selection": {"tolerance": self.selection.tolerance, "rule": self.selection.rule},
        }
        if self.runs is not None:
            out["runs"] = dict(self.runs)
        if self.infeasible_runs is not None:
            out["infeasible_runs"] = list(self.infeasible_runs)
        if self.no_feasible_gains is not None:
            out["no_feasible_gains"] = self.no_feasible_gains
        return out


def feasible_summary(
    candidates: Sequence[Candidate],
    feasible: Sequence[bool],
    bounds: Mapping[str, Sequence[float]],
    **selection: Any,
) -> StudySummary:
    """:func:`study_summary` over the runs whose gains meet the problem's limits.

    ``feasible`` says for each candidate whether its gains meet them
    (:attr:`drivetune.jobs.outcome.RunMetrics.feasible`). A run that found no feasible gains
    is left out of the statistics, the best and the preferred run, and listed under
    ``infeasible_runs``; ``no_feasible_gains`` is True when no run found any.
    """
    flags = list(feasible)
    summary = study_summary(
        [c for c, ok in zip(candidates, flags, strict=True) if ok], bounds, **selection
    )
    return replace(
        summary,
        infeasible_runs=tuple(c.index for c, ok in zip(candidates, flags, strict=True) if not ok),
        no_feasible_gains=bool(candidates) and not any(flags),
    )


def study_summary(
    candidates: Sequence[Candidate],
    bounds: Mapping[str, Sequence[float]],
    *,
    tolerance: float,
    rule: str,
    run_counts: Mapping[str, int] | None = None,
) -> StudySummary:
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
    """
    by_hypervolume = is_multi_objective(candidates)
    values = [c.hypervolume if by_hypervolume else c.J for c in candidates]
    statistics = summarize_fitness([float(cast(float, v)) for v in values], maximise=by_hypervolume)
    best = min(candidates, key=lambda c: (c.score, c.index), default=None)
    return StudySummary(
        count=int(cast(int, statistics["count"])),
        best=statistics["best"],
        median=statistics["median"],
        worst=statistics["worst"],
        mean=statistics["mean"],
        std=statistics["std"],
        measure="hypervolume" if by_hypervolume else "J",
        best_run_index=best.index if best is not None else None,
        preferred_run_index=select_preferred_run(
            candidates, bounds, tolerance=tolerance, rule=rule
        ),
        selection=Selection(tolerance=tolerance, rule=rule),
        runs=None if run_counts is None else dict(run_counts),
    )
