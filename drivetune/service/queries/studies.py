"""Studies as the API sees them: submit, cancel, read one, list a page, count progress.

The reads behind the API's resources select the columns a resource shows and return rows
(attribute access by column name), not ORM entities: no identity map, no JSON column decoded
that the response does not carry (``bench/results/api_profile.txt``). They take a
:data:`~drivetune.service.queries.Reader`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from functools import lru_cache
from typing import Any

from sqlalchemy import bindparam, func, select
from sqlalchemy.orm import Session

from drivetune.jobs.errors import StudyNotFound
from drivetune.jobs.models import TERMINAL_RUN_STATUSES, Run, RunStatus, Study
from drivetune.jobs.studies import EnqueueResult, cancel_study, enqueue_study
from drivetune.jobs.submission import Submission
from drivetune.service.queries import AnyRow, AnySelect, Reader
from drivetune.service.queries.pagination import Page, decode_cursor, page_of


@dataclass(frozen=True)
class StudyProgress:
    """How far a study has come: runs by status and objective evaluations spent."""

    runs_total: int
    runs: dict[str, int]
    evaluations_done: int
    evaluations_total: int

    @property
    def runs_finished(self) -> int:
        """Runs in a terminal state."""
        return sum(n for status, n in self.runs.items() if status in TERMINAL_RUN_STATUSES)

    @property
    def fraction(self) -> float:
        """Share of the evaluation budget spent (finished runs count in full)."""
        if self.evaluations_total <= 0:
            return 0.0
        return min(1.0, self.evaluations_done / self.evaluations_total)


#: A study as listed (``StudyOut``): every column a client sees except the canonical problem.
STUDY_COLUMNS = (
    Study.id,
    Study.name,
    Study.status,
    Study.structure,
    Study.optimizer,
    Study.spec,
    Study.max_evals,
    Study.n_runs,
    Study.seed,
    Study.problem_hash,
    Study.gain_bounds,
    Study.selection_tolerance,
    Study.selection_rule,
    Study.preferred_run_index,
    Study.summary,
    Study.created_at,
    Study.updated_at,
    Study.finished_at,
    Study.cancel_requested_at,
)

_STUDY_IN_FULL = select(*STUDY_COLUMNS, Study.problem).where(Study.id == bindparam("study_id"))


def read_study(session: Reader, study_id: int) -> AnyRow:
    """Return study ``study_id`` in full (:data:`STUDY_COLUMNS` and ``problem``) as a row.

    Raises
    ------
    StudyNotFound
        When there is no such study.
    """
    row = session.execute(_STUDY_IN_FULL, {"study_id": study_id}).one_or_none()
    if row is None:
        raise StudyNotFound(f"study {study_id} does not exist")
    return row


_STUDIES_BY_ID: AnySelect = select(
    Study.id, Study.name, Study.status, Study.structure, Study.optimizer, Study.problem_hash
).where(Study.id.in_(bindparam("ids", expanding=True)))


def get_studies(session: Reader, study_ids: Sequence[int]) -> list[AnyRow]:
    """Return the studies in the order of ``study_ids`` (rows of ``id``, ``name``, ``status``,
    ``structure``, ``optimizer``, ``problem_hash``); a missing one raises StudyNotFound."""
    found = {s.id: s for s in session.execute(_STUDIES_BY_ID, {"ids": list(study_ids)})}
    missing = [i for i in study_ids if i not in found]
    if missing:
        raise StudyNotFound(f"study {missing[0]} does not exist")
    return [found[i] for i in study_ids]


@lru_cache(maxsize=16)
def _page_of_studies(after: bool, status: bool, structure: bool, optimizer: bool) -> AnySelect:
    """The statement of a page of studies with the given filters (bound parameters)."""
    query = select(*STUDY_COLUMNS).order_by(Study.id.desc()).limit(bindparam("limit"))
    if after:
        query = query.where(Study.id < bindparam("after"))
    if status:
        query = query.where(Study.status == bindparam("status"))
    if structure:
        query = query.where(Study.structure == bindparam("structure"))
    if optimizer:
        query = query.where(Study.optimizer == bindparam("optimizer"))
    return query


def list_studies(
    session: Reader,
    *,
    limit: int,
    cursor: str | None = None,
    status: str | None = None,
    structure: int | None = None,
    optimizer: str | None = None,
) -> Page[AnyRow]:
    """Return a page of studies (rows of :data:`STUDY_COLUMNS`), newest first, optionally
    filtered.

    Parameters
    ----------
    session
        An open session or connection.
    limit
        Page size.
    cursor
        ``next_cursor`` of the previous page.
    status, structure, optimizer
        Filters (exact match).

    Returns
    -------
    Page
        The studies and the cursor of the next page.
    """
    parameters: dict[str, Any] = {"limit": limit + 1}
    if cursor is not None:
        parameters["after"] = decode_cursor(cursor)
    for name, value in (("status", status), ("structure", structure), ("optimizer", optimizer)):
        if value is not None:
            parameters[name] = value
    query = _page_of_studies(
        cursor is not None, status is not None, structure is not None, optimizer is not None
    )
    rows = list(session.execute(query, parameters))
    return page_of(rows, limit, lambda study: study.id)


_SPENT = func.coalesce(Run.nfev, Run.progress_nfev, 0)
_PROGRESS = (
    select(Run.study_id, Run.status, func.count(), func.sum(_SPENT))
    .where(Run.study_id.in_(bindparam("ids", expanding=True)))
    .group_by(Run.study_id, Run.status)
)


def study_progress(session: Reader, studies: Sequence[Any]) -> dict[int, StudyProgress]:
    """Return the progress of each study (entities or rows with ``id``, ``n_runs`` and
    ``max_evals``), in one grouped query.

    A run's evaluations are its final ``nfev`` when it finished, its latest heartbeat's
    ``progress_nfev`` while it runs, and 0 while queued.
    """
    ids = [s.id for s in studies]
    counts: dict[int, dict[str, int]] = {i: {s.value: 0 for s in RunStatus} for i in ids}
    done: dict[int, int] = dict.fromkeys(ids, 0)
    if ids:
        rows = session.execute(_PROGRESS, {"ids": ids}).all()
        for study_id, status, count, evaluations in rows:
            counts[study_id][status] = int(count)
            done[study_id] += int(evaluations or 0)
    return {
        s.id: StudyProgress(
            runs_total=s.n_runs,
            runs=counts[s.id],
            evaluations_done=done[s.id],
            evaluations_total=s.n_runs * s.max_evals,
        )
        for s in studies
    }


_RUN_REFS: AnySelect = select(
    Run.id, Run.index.label("run_index"), Run.status, Run.J.label("J"), Run.gains
).where(Run.study_id == bindparam("study_id"), Run.index.in_(bindparam("indices", expanding=True)))


def run_refs(session: Reader, study_id: int, indices: Sequence[int | None]) -> dict[int, AnyRow]:
    """Return short references (``id``, ``run_index``, ``status``, ``J``, ``gains``) to the
    runs of a study with the given indices (None entries ignored), by index."""
    wanted = sorted({i for i in indices if i is not None})
    if not wanted:
        return {}
    rows = session.execute(_RUN_REFS, {"study_id": study_id, "indices": wanted})
    return {row.run_index: row for row in rows}


def submit_study(
    session: Session,
    submission: Submission,
    *,
    now: datetime,
    idempotency_key: str | None = None,
) -> EnqueueResult:
    """Store a validated study and its queued runs (:func:`drivetune.jobs.studies.enqueue_study`).

    Raises
    ------
    drivetune.jobs.errors.IdempotencyConflict
        When the key was used before with a different request.
    """
    return enqueue_study(
        session,
        submission.spec,
        now=now,
        idempotency_key=idempotency_key,
        info=submission.info,
    )


def cancel(session: Session, study_id: int, *, now: datetime) -> str:
    """Cancel a study's open runs; return its status afterwards (StudyNotFound if missing)."""
    return cancel_study(session, study_id, now=now)


def selection_of(study: Any) -> Mapping[str, Any]:
    """The preferred-run selection the study was submitted with."""
    return {"tolerance": study.selection_tolerance, "rule": study.selection_rule}
