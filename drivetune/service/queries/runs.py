"""Runs as the API sees them: a study's runs page by page, one run with its history, and the
compact progress snapshot the event stream sends.

Resource reads return rows of the columns a run resource shows (:data:`RUN_COLUMNS`; the run
index as ``run_index``, since a row's ``index`` is the tuple method; ``J`` labelled, since a
connection names a column by its database name, ``j``), not ORM entities.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from sqlalchemy import bindparam, select
from sqlalchemy.orm import Session

from drivetune.engine.parameters import measure_of
from drivetune.jobs.errors import RunNotFound, StudyNotFound
from drivetune.jobs.models import TERMINAL_RUN_STATUSES, Run, RunHistory, Study
from drivetune.service.queries import AnyRow, AnySelect, Reader
from drivetune.service.queries.pagination import InvalidCursor, Page, decode_cursor, page_of

#: A run as listed (``RunOut``): everything a client sees but the optimiser configuration.
RUN_COLUMNS = (
    Run.id,
    Run.study_id,
    Run.index.label("run_index"),
    Run.seed,
    Run.status,
    Run.attempts,
    Run.gains,
    Run.J.label("J"),
    Run.nfev,
    Run.nit,
    Run.stable,
    Run.metrics,
    Run.stability,
    Run.hypervolume,
    Run.message,
    Run.error,
    Run.progress_iteration,
    Run.progress_nfev,
    Run.progress_best_f,
    Run.created_at,
    Run.started_at,
    Run.finished_at,
)

_STUDY_EXISTS = select(Study.id).where(Study.id == bindparam("study_id"))
_RUN_IN_FULL = select(*RUN_COLUMNS, Run.optimizer_config, Run.front).where(
    Run.id == bindparam("run_id")
)
_STUDY_FRONTS = (
    select(Run.index.label("run_index"), Run.front)
    .where(Run.study_id == bindparam("study_id"), Run.front.is_not(None))
    .order_by(Run.index)
)
_ALL_RUNS = (
    select(*RUN_COLUMNS, Run.optimizer_config, Run.front)
    .where(Run.study_id == bindparam("study_id"))
    .order_by(Run.index)
)
_HISTORIES = (
    select(RunHistory.run_id, RunHistory.iteration, RunHistory.nfev, RunHistory.best_f)
    .where(RunHistory.run_id.in_(bindparam("run_ids", expanding=True)))
    .order_by(RunHistory.run_id, RunHistory.iteration)
)


@lru_cache(maxsize=2)
def _page_of_runs(after: bool) -> AnySelect:
    query = select(*RUN_COLUMNS).where(Run.study_id == bindparam("study_id"))
    if after:
        query = query.where(Run.index > bindparam("after"))
    return query.order_by(Run.index).limit(bindparam("limit"))


def list_runs(
    session: Reader, study_id: int, *, limit: int, cursor: str | None = None
) -> Page[AnyRow]:
    """Return a page of a study's runs (rows of :data:`RUN_COLUMNS`) in index order
    (StudyNotFound if the study is missing)."""
    parameters = {"study_id": study_id, "limit": limit + 1}
    if cursor is not None:
        try:
            parameters["after"] = decode_cursor(cursor)
        except InvalidCursor:
            _require_study(session, study_id)  # a missing study is a 404 before a bad cursor
            raise
    rows = list(session.execute(_page_of_runs(cursor is not None), parameters))
    if not rows:  # rows imply that the study exists
        _require_study(session, study_id)
    return page_of(rows, limit, lambda run: run.run_index)


def _require_study(session: Reader, study_id: int) -> None:
    if session.execute(_STUDY_EXISTS, {"study_id": study_id}).first() is None:
        raise StudyNotFound(f"study {study_id} does not exist")


def all_runs(session: Reader, study_id: int) -> list[AnyRow]:
    """Return every run of a study in index order, in full (with ``optimizer_config``)."""
    return list(session.execute(_ALL_RUNS, {"study_id": study_id}))


def get_run(session: Reader, run_id: int) -> AnyRow:
    """Return run ``run_id`` in full (with ``optimizer_config``; RunNotFound when missing)."""
    row = session.execute(_RUN_IN_FULL, {"run_id": run_id}).one_or_none()
    if row is None:
        raise RunNotFound(f"run {run_id} does not exist")
    return row


def study_fronts(session: Reader, study_id: int) -> list[AnyRow]:
    """The stored fronts of a study's runs (``run_index``, ``front``), by index (404 if none)."""
    _require_study(session, study_id)
    return list(session.execute(_STUDY_FRONTS, {"study_id": study_id}))


def run_history(session: Reader, run_id: int) -> list[AnyRow]:
    """Return the best-so-far history of a run (``iteration``, ``nfev``, ``best_f``)."""
    return histories(session, [run_id])[run_id]


def histories(session: Reader, run_ids: list[int]) -> dict[int, list[AnyRow]]:
    """Return the histories of several runs in one query, by run id."""
    found: dict[int, list[AnyRow]] = {run_id: [] for run_id in run_ids}
    if run_ids:
        for row in session.execute(_HISTORIES, {"run_ids": run_ids}):
            found[row.run_id].append(row)
    return found


@dataclass(frozen=True)
class ProgressSnapshot:
    """What a progress event carries: the study's status and every run's progress."""

    study_id: int
    status: str
    evaluations_total: int
    runs: tuple[dict[str, Any], ...]
    measure: str = "J"
    """``"hypervolume"`` for a multi-objective study (its runs' ``hypervolume`` is the
    measure; their ``best_J`` is only the recommended point's J, once a run is done)."""

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-safe form of the snapshot, with totals over the runs."""
        finished = sum(1 for run in self.runs if run["status"] in TERMINAL_RUN_STATUSES)
        return {
            "study_id": self.study_id,
            "status": self.status,
            "measure": self.measure,
            "runs_finished": finished,
            "runs_total": len(self.runs),
            "evaluations_done": sum(run["nfev"] or 0 for run in self.runs),
            "evaluations_total": self.evaluations_total,
            "runs": list(self.runs),
        }


_PROGRESS_COLUMNS = (
    Run.id,
    Run.index,
    Run.status,
    Run.attempts,
    Run.progress_iteration,
    Run.progress_nfev,
    Run.progress_best_f,
    Run.nfev,
    Run.nit,
    Run.J,
    Run.hypervolume,
)


def _run_progress(row: AnyRow, by_hypervolume: bool) -> dict[str, Any]:
    """One run of a progress event. The best-so-far value a running run reports is J, or for
    several objectives the negated hypervolume of its front so far (its history's value)."""
    (run_id, index, status, attempts, iteration, progress_nfev, best_f, nfev, nit, J, hv) = row
    so_far = J if J is not None else best_f
    hypervolume: float | None = None
    if by_hypervolume:
        so_far = J
        if hv is not None:
            hypervolume = hv
        elif best_f is not None:
            hypervolume = 0.0 - best_f  # not -0.0 before the front holds a feasible point
    return {
        "id": run_id,
        "index": index,
        "status": status,
        "attempts": attempts,
        "iteration": nit if J is not None else iteration,
        "nfev": nfev if nfev is not None else progress_nfev,
        "best_J": so_far,
        "hypervolume": hypervolume,
    }


def progress_snapshot(session: Session, study_id: int) -> ProgressSnapshot:
    """Read the progress of a study and of its runs (two narrow queries)."""
    study = session.execute(
        select(Study.status, Study.n_runs, Study.max_evals, Study.problem).where(
            Study.id == study_id
        )
    ).one_or_none()
    if study is None:
        raise StudyNotFound(f"study {study_id} does not exist")
    measure = measure_of(study.problem or {})
    rows = session.execute(
        select(*_PROGRESS_COLUMNS).where(Run.study_id == study_id).order_by(Run.index)
    ).all()
    return ProgressSnapshot(
        study_id=study_id,
        status=study.status,
        evaluations_total=int(study.n_runs) * int(study.max_evals),
        runs=tuple(_run_progress(row, measure == "hypervolume") for row in rows),
        measure=measure,
    )


def study_outcome(session: Session, study_id: int) -> dict[str, Any]:
    """Return the status, summary and preferred run index of a study (for the stream's end)."""
    row = session.execute(
        select(Study.status, Study.summary, Study.preferred_run_index).where(Study.id == study_id)
    ).one_or_none()
    if row is None:
        raise StudyNotFound(f"study {study_id} does not exist")
    return {
        "study_id": study_id,
        "status": row.status,
        "summary": row.summary,
        "preferred_run_index": row.preferred_run_index,
    }
