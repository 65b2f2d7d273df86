"""``/reproduction``: the latest reproduction report of the paper and its figures.

Reports are computed outside the service (``drivetune reproduce --db URL``: minutes of CPU) and
stored in its database (:mod:`drivetune.jobs.reproductions`); these routes only read them.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request
from fastapi.responses import Response
from sqlalchemy.orm import Session

from drivetune.jobs.reproductions import latest_reproduction, reproduction_figure
from drivetune.service.api import views
from drivetune.service.api.deps import in_read_session
from drivetune.service.api.routes.params import MAX_ID
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.schemas.reproduction import ReproductionOut

router = APIRouter(tags=["reproduction"])

ReproductionId = Annotated[int, Path(ge=1, le=MAX_ID, description="Reproduction id.")]
FigureName = Annotated[
    str,
    Path(
        min_length=5,
        max_length=100,
        pattern=r"^[A-Za-z0-9_.-]+\.png$",
        description="File name of the figure, e.g. fig10_0.05pu.png.",
    ),
]


def figure_url(reproduction_id: int, name: str) -> str:
    """Where a stored figure is served."""
    return f"{views.API_PREFIX}/reproductions/{reproduction_id}/figures/{name}"


@router.get(
    "/reproduction",
    response_model=ReproductionOut,
    summary="Read the latest reproduction of the paper",
    responses=problem_responses(404),
)
async def get_reproduction(request: Request) -> Response:
    """The newest report: every claim with its verdict, checks and figure; 404 when none."""
    return await in_read_session(request, _latest)


def _latest(session: Session) -> Response:
    row = latest_reproduction(session)
    names = sorted(figure.name for figure in row.figures)
    body = ReproductionOut(
        id=row.id,
        created_at=row.created_at,
        verdict_counts=row.verdict_counts,
        figures={name: figure_url(row.id, name) for name in names},
        report=row.report,
    )
    return views.json_response(body)


@router.get(
    "/reproductions/{reproduction_id}/figures/{name}",
    response_class=Response,
    summary="Read a figure of a reproduction",
    responses={
        200: {"description": "The PNG.", "content": {"image/png": {}}},
        **problem_responses(404, 422),
    },
)
async def get_reproduction_figure(
    reproduction_id: ReproductionId, name: FigureName, request: Request
) -> Response:
    """One PNG of a stored report (immutable: cached for a day)."""
    png = await in_read_session(request, reproduction_figure, reproduction_id, name)
    return Response(png, media_type="image/png", headers={"Cache-Control": "public, max-age=86400"})
