"""``/runs/{id}/front`` and ``/studies/{id}/front``: Pareto fronts of multi-objective studies.

A run's front is its stored non-dominated set; a study's front is every run's points with the
union's non-dominated set flagged. Both carry the recommended point and, with ``?within=X``,
the best nominal ``J`` whose worst case (``aggregate``) is at most ``X``.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.fronts import best_within, recommended, union_front
from drivetune.service.api import views
from drivetune.service.api.deps import in_read_transaction
from drivetune.service.api.routes.params import RunId, StudyId
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.schemas.runs import RunFrontOut, StudyFrontOut
from drivetune.service.queries import Reader, runs
from drivetune.service.queries.studies import read_study

router = APIRouter(tags=["fronts"])

Within = Annotated[
    float | None,
    Query(
        allow_inf_nan=False,
        description="The best J whose aggregate (worst case) is at most this.",
    ),
]


def _problem_objectives(problem: dict[str, Any], where: str) -> tuple[list[str], list[float]]:
    objectives = problem.get("objectives")
    if not objectives:
        raise InvalidJobArgument(
            where, "its problem names no objectives (a single-objective study has no front)"
        )
    return list(objectives), list(problem["reference_point"])


def _answer(
    points: list[dict[str, Any]],
    objectives: list[str],
    reference: list[float],
    within: float | None,
    hypervolume: float | None,
) -> dict[str, Any]:
    from drivetune.optimizers.front import RECOMMENDATION  # the engine loads on first use

    kept = [p for p in points if p.get("non_dominated", True)]

    def bare(point: Any) -> dict[str, Any] | None:
        return (
            None if point is None else {"gains": point["gains"], "objectives": point["objectives"]}
        )

    return {
        "objectives": objectives,
        "reference_point": reference,
        "hypervolume": hypervolume,
        "recommendation": RECOMMENDATION,
        "recommended": bare(recommended(kept, objectives)),
        "best_within": None if within is None else bare(best_within(kept, objectives, within)),
        "points": points,
    }


@router.get(
    "/runs/{run_id}/front",
    response_model=RunFrontOut,
    summary="Read a run's Pareto front",
    responses=problem_responses(404, 422),
)
async def get_run_front(run_id: RunId, request: Request, within: Within = None) -> Response:
    """The run's non-dominated set, its recommended point and the best J within a worst case."""
    return await in_read_transaction(request, _run_front, run_id, within)


def _run_front(session: Reader, run_id: int, within: float | None) -> Response:
    run = runs.get_run(session, run_id)
    objectives, reference = _problem_objectives(read_study(session, run.study_id).problem, "run")
    body = _answer(list(run.front or []), objectives, reference, within, run.hypervolume)
    return views.json_response(RunFrontOut(**body))


@router.get(
    "/studies/{study_id}/front",
    response_model=StudyFrontOut,
    summary="Read a study's Pareto front",
    responses=problem_responses(404, 422),
)
async def get_study_front(study_id: StudyId, request: Request, within: Within = None) -> Response:
    """Every run's points, the union's non-dominated set flagged (``non_dominated``), its
    recommended point and the best J within a worst case."""
    return await in_read_transaction(request, _study_front, study_id, within)


def _study_front(session: Reader, study_id: int, within: float | None) -> Response:
    study = read_study(session, study_id)
    objectives, reference = _problem_objectives(study.problem, "study")
    rows = runs.study_fronts(session, study_id)
    points = union_front(((r.run_index, r.front) for r in rows), objectives)

    from drivetune.engine.objectives import to_minimised
    from drivetune.optimizers.front import hypervolume

    kept = [p for p in points if p["non_dominated"]]
    hv = None
    if kept:
        F = to_minimised(
            objectives, np.array([[p["objectives"][n] for n in objectives] for p in kept])
        )
        hv = hypervolume(F, to_minimised(objectives, np.array(reference)))
    return views.json_response(StudyFrontOut(**_answer(points, objectives, reference, within, hv)))
