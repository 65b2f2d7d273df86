"""``/studies/{id}/runs`` and ``/runs/{id}``: the runs of a study, one run with its history."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import Response

from drivetune.service.api import views
from drivetune.service.api.deps import in_read_transaction
from drivetune.service.api.routes.params import Cursor, Limit, RunId, StudyId
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.schemas.runs import RunDetail, RunPage
from drivetune.service.queries import Reader, runs

router = APIRouter(tags=["runs"])


@router.get(
    "/studies/{study_id}/runs",
    response_model=RunPage,
    summary="List the runs of a study",
    responses=problem_responses(404, 422),
)
async def list_runs(
    study_id: StudyId, request: Request, limit: Limit = 100, cursor: Cursor = None
) -> Response:
    """Runs by index: seed, status, attempts, gains, J, nfev, metrics, stability, progress."""
    return await in_read_transaction(request, _list, study_id, limit, cursor)


def _list(session: Reader, study_id: int, limit: int, cursor: str | None) -> Response:
    page = runs.list_runs(session, study_id, limit=limit, cursor=cursor)
    body = RunPage(items=[views.run_out(r) for r in page.items], next_cursor=page.next_cursor)
    return views.json_response(body)


@router.get(
    "/runs/{run_id}",
    response_model=RunDetail,
    summary="Read a run",
    responses=problem_responses(404, 422),
)
async def get_run(run_id: RunId, request: Request) -> Response:
    """One run with its optimiser configuration and best-so-far history."""
    return await in_read_transaction(request, _detail, run_id)


def _detail(session: Reader, run_id: int) -> Response:
    run = runs.get_run(session, run_id)
    return views.json_response(views.run_detail(run, runs.run_history(session, run_id)))
