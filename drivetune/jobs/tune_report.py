"""The report of ``drivetune tune`` (Table 1 and the study summary), built in one place.

:func:`tune_report` builds it from the runs of a study computed in this process
(:class:`~drivetune.jobs.outcome.RunOutcome`) or read from the database
(:class:`~drivetune.jobs.models.Run`); the CLI prints it as text or ``--json``, and
:meth:`drivetune.TuneResult.to_dict` gives the same JSON from Python.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, cast

from drivetune.jobs.models import Run
from drivetune.jobs.outcome import RunOutcome
from drivetune.jobs.summary import STATISTICS, StudySummary

__all__ = ["STATISTICS", "ReportRun", "TuneReport", "tune_report"]


@dataclass(frozen=True)
class ReportRun:
    """One row of Table 1: a run's gains, J and evaluations (and its front, issue 22)."""

    index: int
    seed: int
    gains: Mapping[str, float]
    J: float
    nfev: int
    front: list[dict[str, Any]] | None = None
    hypervolume: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """``{"index", "seed", "gains", "J", "nfev"}`` and, with a front, ``"front"`` and
        ``"hypervolume"``."""
        out: dict[str, Any] = {
            "index": self.index,
            "seed": self.seed,
            "gains": self.gains,
            "J": self.J,
            "nfev": self.nfev,
        }
        if self.front is not None:
            out |= {"front": self.front, "hypervolume": self.hypervolume}
        return out


@dataclass(frozen=True)
class TuneReport:
    """The runs of a study in index order and its summary."""

    runs: tuple[ReportRun, ...]
    summary: StudySummary

    def to_dict(self) -> dict[str, Any]:
        """The ``tune --json`` document: ``{"runs": [...], "summary": {...}}``."""
        return {"runs": [r.to_dict() for r in self.runs], "summary": self.summary.to_dict()}


def tune_report(runs: Iterable[RunOutcome | Run], summary: StudySummary) -> TuneReport:
    """The report of a study's runs (computed or stored, in index order) and summary."""
    return TuneReport(
        runs=tuple(
            ReportRun(
                index=r.index,
                seed=r.seed,
                gains=cast(Mapping[str, float], r.gains),
                J=cast(float, r.J),
                nfev=cast(int, r.nfev),
                front=r.front,
                hypervolume=r.hypervolume,
            )
            for r in runs
        ),
        summary=summary,
    )
