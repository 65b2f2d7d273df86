"""The controller of a stored run: its study's problem and the run's gains, described for export.

The one read behind the HTTP route (``/studies/{id}/runs/{run_id}/controller``) and
``drivetune export --study``: both find the run here and hand it to
:func:`drivetune.export.describe_controller`.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from drivetune.engine.parameters import ObserverDiscretisation
from drivetune.export import ControllerDescription, describe_controller
from drivetune.jobs.errors import InvalidJobArgument, JobsError, RunNotFound, StudyNotFound
from drivetune.jobs.models import Run, RunStatus, Study


class RunNotFinished(JobsError):
    """The run has no gains yet (queued, running, failed, …): there is nothing to export."""


def get_study(session: Session, study_id: int) -> Study:
    """Return study ``study_id``.

    Raises
    ------
    StudyNotFound
        When there is no such study.
    """
    study = session.get(Study, study_id)
    if study is None:
        raise StudyNotFound(f"study {study_id} does not exist")
    return study


def runs_by_index(session: Session, study_id: int, indices: Sequence[int | None]) -> dict[int, Run]:
    """Return the runs of a study with the given indices (None entries ignored), by index."""
    wanted = sorted({i for i in indices if i is not None})
    if not wanted:
        return {}
    query = select(Run).where(Run.study_id == study_id, Run.index.in_(wanted))
    return {run.index: run for run in session.execute(query).scalars()}


def study_run(session: Session, study_id: int, run_id: int) -> tuple[Study, Run]:
    """Study ``study_id`` and its run with id ``run_id`` (RunNotFound if not one of its runs)."""
    study = get_study(session, study_id)
    run = session.get(Run, run_id)
    if run is None or run.study_id != study_id:
        raise RunNotFound(
            f"study {study_id} has no run of id {run_id} (a run's id, as GET /studies/"
            f"{study_id}/runs lists them; not its number in Table 1)"
        )
    return study, run


def study_run_by_number(session: Session, study_id: int, number: int | None) -> tuple[Study, Run]:
    """Study ``study_id`` and its run number ``number`` (1-based, as Table 1 numbers them).

    Without a number: the study's preferred run, else its best run, else (a study still
    running) its lowest-J succeeded run so far.
    """
    study = get_study(session, study_id)
    if number is None:
        index = study.preferred_run_index
        if index is None:
            index = (study.summary or {}).get("best_run_index")
        if index is None:
            index = session.scalar(
                select(Run.index)
                .where(Run.study_id == study_id, Run.status == RunStatus.SUCCEEDED.value)
                .order_by(Run.J, Run.index)
                .limit(1)
            )
        if index is None:
            raise RunNotFinished(f"study {study_id} has no succeeded run to export yet")
    else:
        index = number - 1
    run = runs_by_index(session, study_id, [index]).get(index)
    if run is None:
        raise RunNotFound(f"study {study_id} has no run {index + 1} (it has {study.n_runs})")
    return study, run


def run_controller(
    study: Study,
    run: Run,
    *,
    Ts: float | None = None,
    observer: ObserverDiscretisation | None = None,
    point: int | None = None,
) -> ControllerDescription:
    """The exportable controller of a succeeded run, tuned on its study's problem; with
    ``point``, of that point of the run's front (issue 22) instead of the run's gains."""
    from drivetune.engine.problem import Problem  # loads numba: on first use, not at start-up

    if run.status != RunStatus.SUCCEEDED.value or not run.gains:
        raise RunNotFinished(
            f"run {run.index + 1} of study {study.id} is {run.status}: only a succeeded run has "
            "gains to export"
        )
    source: dict[str, object] = {
        "study": study.id,
        "run": run.index + 1,
        "run_id": run.id,
        "optimizer": study.optimizer,
    }
    gains, stable = dict(run.gains), run.stable
    if point is not None:
        front = run.front or []
        if not 0 <= point < len(front):
            raise InvalidJobArgument(
                "point", f"the run's front has {len(front)} point(s), got {point}"
            )
        gains, stable = dict(front[point]["gains"]), None
        source["front_point"] = point
        source.update({k: repr(float(v)) for k, v in front[point]["objectives"].items()})
    elif run.J is not None:
        source["J"] = repr(float(run.J))
    return describe_controller(
        study.structure,
        gains,
        problem=Problem.from_dict(dict(study.problem)),
        Ts=Ts,
        observer=observer,
        source=source,
        stable=stable,  # stored by the run's final evaluation (None: evaluated here)
    )
