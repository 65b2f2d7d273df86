"""Rankings across studies: the leaderboard of a problem and the samples a comparison tests."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from sqlalchemy import bindparam, func, select

from drivetune.engine.parameters import measure_of
from drivetune.jobs.models import TERMINAL_RUN_STATUSES, Run, RunStatus, Study
from drivetune.reports.stats import Sample
from drivetune.service.queries import AnyRow, AnySelect, Reader
from drivetune.service.queries.studies import get_studies


@lru_cache(maxsize=8)
def default_problem_hash(structure: int) -> str:
    """Return the hash of the paper's default problem of ``structure`` (all fields defaulted)."""
    from drivetune.jobs.problems import describe_problem

    return describe_problem({"structure": structure}).problem_hash


#: A run's total normalised limit violation (``metrics.limits.violation``, 0 when its gains meet
#: the problem's limits or the problem has none): Deb's rules across runs, as the optimisers'
#: driver ranks candidates — every feasible run before any infeasible one, the feasible by J, the
#: infeasible by their violation (then J).
VIOLATION = func.coalesce(Run.metrics[("limits", "violation")].as_float(), 0.0)


@lru_cache(maxsize=2)
def _leaderboard(by_optimizer: bool) -> AnySelect:
    query = (
        select(
            Run.id,
            Run.study_id,
            Run.index.label("run_index"),
            Run.gains,
            Run.J.label("J"),
            Run.hypervolume,
            Run.nfev,
            Run.stable,
            Run.metrics,
            VIOLATION.label("violation"),
            Study.name.label("study_name"),
            Study.optimizer,
        )
        .join(Study, Run.study_id == Study.id)
        .where(
            Study.structure == bindparam("structure"),
            Study.problem_hash == bindparam("problem_hash"),
            Run.status == RunStatus.SUCCEEDED.value,
            Run.J.is_not(None),
        )
        # feasibility first (Deb's rules); then several objectives (issue 22): the largest
        # hypervolume first; one objective: every hypervolume is NULL and the order is J's
        .order_by(VIOLATION, Run.hypervolume.is_(None), Run.hypervolume.desc(), Run.J, Run.id)
        .limit(bindparam("limit"))
    )
    if by_optimizer:
        query = query.where(Study.optimizer == bindparam("optimizer"))
    return query


def leaderboard(
    session: Reader,
    *,
    structure: int,
    problem_hash: str,
    optimizer: str | None = None,
    limit: int = 20,
) -> list[AnyRow]:
    """Return the best succeeded runs of every study of one problem: rows of the run's ``id``,
    ``study_id``, ``run_index``, ``gains``, ``J``, ``hypervolume``, ``nfev``, ``stable``,
    ``metrics``, ``violation`` and its study's ``study_name`` and ``optimizer``.

    Feasible runs (violation 0: the gains meet the problem's limits) come first, lowest J first
    (for a multi-objective problem, largest hypervolume first); then the infeasible, least
    violation first (:data:`VIOLATION`). Ties are broken by J, then by run id (the earlier run
    ranks first), so the order is stable.
    """
    parameters: dict[str, Any] = {
        "structure": structure,
        "problem_hash": problem_hash,
        "limit": limit,
    }
    if optimizer is not None:
        parameters["optimizer"] = optimizer
    return list(session.execute(_leaderboard(optimizer is not None), parameters))


@dataclass(frozen=True)
class StudySample:
    """A study (a row of :func:`~drivetune.service.queries.studies.get_studies`) with the J of
    its succeeded runs — the hypervolumes of their fronts when the study is multi-objective,
    ``measure`` says which — and how many of its runs have finished."""

    study: AnyRow
    sample: Sample
    measure: str = "J"


_RUN_RESULTS = select(Run.study_id, Run.status, Run.J, Run.hypervolume).where(
    Run.study_id.in_(bindparam("ids", expanding=True))
)
_PROBLEMS = select(Study.id, Study.problem).where(Study.id.in_(bindparam("ids", expanding=True)))


def _measures(session: Reader, study_ids: Sequence[int]) -> dict[int, str]:
    """``"hypervolume"`` for a study whose problem names several objectives, else ``"J"``."""

    return {
        study_id: measure_of(problem or {})
        for study_id, problem in session.execute(_PROBLEMS, {"ids": list(study_ids)})
    }


def study_samples(session: Reader, study_ids: Sequence[int]) -> list[StudySample]:
    """Return the J sample of each study (a multi-objective study's: its runs' hypervolumes),
    in the order given (StudyNotFound for a missing one)."""
    studies = get_studies(session, study_ids)
    measures = _measures(session, study_ids)
    rows = session.execute(_RUN_RESULTS, {"ids": list(study_ids)}).all()
    values: dict[int, list[float]] = {i: [] for i in study_ids}
    finished: dict[int, int] = dict.fromkeys(study_ids, 0)
    for study_id, status, J, hypervolume in rows:
        if status in TERMINAL_RUN_STATUSES and status != RunStatus.CANCELLED.value:
            finished[study_id] += 1
        value = hypervolume if measures[study_id] == "hypervolume" else J
        if status == RunStatus.SUCCEEDED.value and value is not None:
            values[study_id].append(float(value))
    return [
        StudySample(
            study=study,
            sample=Sample(str(study.id), tuple(sorted(values[study.id])), finished[study.id]),
            measure=measures[study.id],
        )
        for study in studies
    ]
