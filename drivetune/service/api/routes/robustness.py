"""``/robustness``: the robustness map of one gain set (issue 21, item 4), as ``drivetune
robustness`` computes it — :func:`drivetune.engine.robustness.robustness_map` on the same problem
object, gains and grid, so the numbers are the CLI's."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response

from drivetune.service.api.compute import run_for_client
from drivetune.service.api.deps import ComputePoolDep, ServiceSettingsDep
from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.schemas.robustness import RobustnessIn, RobustnessOut

router = APIRouter(tags=["analysis"])


def robustness_cost(body: RobustnessIn) -> tuple[int, int]:
    """``(grid points, samples)`` of a request, after checking its problem and gains.

    Raises
    ------
    drivetune.jobs.submission.InvalidProblem
        For a problem a study would refuse (the field named under ``problem.``).
    drivetune.engine.EngineError
        For gains the structure does not take (the gain named).
    """
    from drivetune.engine import Problem, gains_vector
    from drivetune.engine.robustness import tc_factors
    from drivetune.jobs.problem_input import check_problem

    check_problem(body.problem)
    problem = Problem.from_dict(body.problem)
    gains_vector(problem.structure, body.gains)
    points = len(body.inertia) * len(tc_factors(problem, body.tc))
    return points, points * problem.scenario.steps


@router.post(
    "/robustness",
    response_model=RobustnessOut,
    summary="Robustness map of one gain set",
    responses=problem_responses(400, 413, 422, 503),
)
async def robustness(
    body: RobustnessIn, request: Request, settings: ServiceSettingsDep, pool: ComputePoolDep
) -> Response:
    """J, stability, feasibility and every limit (value, and margin to the problem's limits)
    at each load inertia × shaft Tc factor — what ``drivetune robustness --json`` prints.

    Refused (422) above ``DRIVETUNE_ROBUSTNESS_MAX_SAMPLES`` grid points × samples per plant
    before any work; computed in an analysis process (503 with ``Retry-After`` when busy).
    """
    from drivetune.service.api.analysis_tasks import robustness_json

    points, samples = robustness_cost(body)
    if samples > settings.robustness_max_samples:
        raise ApiProblem(
            422,
            f"inertia: {len(body.inertia)} inertias × {points // len(body.inertia)} Tc factors "
            f"= {points} "
            f"plants × {samples // points} samples = {samples} exceeds "
            f"{settings.robustness_max_samples} (DRIVETUNE_ROBUSTNESS_MAX_SAMPLES); ask for "
            "fewer inertias or Tc factors, or a shorter scenario",
            kind="analysis-too-large",
        )
    arguments: tuple[Any, ...] = (body.problem, body.gains, body.inertia, body.tc)
    content = await run_for_client(request, pool.run(robustness_json, *arguments))
    return Response(content, media_type="application/json")
