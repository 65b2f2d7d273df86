"""Rankings across studies: the leaderboard of a problem and the samples a comparison tests."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from sqlalchemy import Row, select
from sqlalchemy.orm import Session

from drivetune.jobs.models import TERMINAL_RUN_STATUSES, Run, RunStatus, Study
from drivetune.reports.stats import Sample
from drivetune.service.queries.studies import get_studies


@lru_cache(maxsize=8)
def default_problem_hash(structure: int) -> str:
    """Return the hash of the paper's default problem of ``structure`` (all fields defaulted)."""
    from drivetune.jobs.problems import describe_problem

    return describe_problem({"structure": structure}).problem_hash


def leaderboard(
    session: Session,
    *,
    structure: int,
    problem_hash: str,
    optimizer: str | None = None,
    limit: int = 20,
) -> list[Row[Any]]:
    """Return the best succeeded runs of every study of one problem, lowest J first: rows of
    the run's ``id``, ``study_id``, ``run_index``, ``gains``, ``J``, ``nfev``, ``stable``,
    ``metrics`` and its study's ``study_name`` and ``optimizer``.

    Ties are broken by run id (the earlier run ranks first), so the order is stable.
    """
    query = (
        select(
            Run.id,
            Run.study_id,
            Run.index.label("run_index"),
            Run.gains,
            Run.J,
            Run.nfev,
            Run.stable,
            Run.metrics,
            Study.name.label("study_name"),
            Study.optimizer,
        )
        .join(Study, Run.study_id == Study.id)
        .where(
            Study.structure == structure,
            Study.problem_hash == problem_hash,
            Run.status == RunStatus.SUCCEEDED.value,
            Run.J.is_not(None),
        )
        .order_by(Run.J, Run.id)
        .limit(limit)
    )
    if optimizer is not None:
        query = query.where(Study.optimizer == optimizer)
    return list(session.execute(query))


@dataclass(frozen=True)
class StudySample:
    """A study (a row of :func:`~drivetune.service.queries.studies.get_studies`) with the J of
    its succeeded runs and how many of its runs have finished."""

    study: Row[Any]
    sample: Sample


def study_samples(session: Session, study_ids: Sequence[int]) -> list[StudySample]:
    """Return the J sample of each study, in the order given (StudyNotFound for a missing one)."""
    studies = get_studies(session, study_ids)
    rows = session.execute(
        select(Run.study_id, Run.status, Run.J).where(Run.study_id.in_(study_ids))
    ).all()
    values: dict[int, list[float]] = {i: [] for i in study_ids}
    finished: dict[int, int] = dict.fromkeys(study_ids, 0)
    for study_id, status, J in rows:
        if status in TERMINAL_RUN_STATUSES and status != RunStatus.CANCELLED.value:
            finished[study_id] += 1
        if status == RunStatus.SUCCEEDED.value and J is not None:
            values[study_id].append(float(J))
    return [
        StudySample(
            study=study,
            sample=Sample(str(study.id), tuple(sorted(values[study.id])), finished[study.id]),
        )
        for study in studies
    ]
