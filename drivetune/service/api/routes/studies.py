"""``/studies``: submit, list, read and cancel studies."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request, Response
from sqlalchemy.orm import Session

from drivetune.jobs.db import utcnow
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.spec import StudySpec
from drivetune.jobs.submission import validate_submission
from drivetune.service.api import views
from drivetune.service.api.deps import (
    JobSettingsDep,
    WriteAccess,
    in_read_transaction,
    in_write_session,
)
from drivetune.service.api.routes.params import (
    Cursor,
    Limit,
    OptimizerName,
    StatusFilter,
    StructureFilter,
    StudyId,
)
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.schemas.studies import StudyDetail, StudyPage
from drivetune.service.queries import Reader, studies

router = APIRouter(prefix="/studies", tags=["studies"])

IdempotencyKey = Annotated[
    str | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=200,
        pattern=r"^[!-~]+$",
        description="A retry with the same key and body returns the same study.",
    ),
]


@router.post(
    "",
    status_code=202,
    response_model=StudyDetail,
    summary="Submit a study",
    responses={
        202: {"description": "Accepted: the study and its runs are queued."},
        **problem_responses(400, 401, 409, 413, 422),
    },
)
async def submit_study(
    spec: StudySpec,
    request: Request,
    settings: JobSettingsDep,
    _auth: WriteAccess,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """Queue a tuning study: one run per independent run, computed by the workers.

    Limits (``DRIVETUNE_MAX_RUNS``, ``DRIVETUNE_MAX_EVALS``, ``DRIVETUNE_MAX_TOTAL_EVALS``),
    the optimiser's configuration and the problem are checked before anything is written.
    """
    return await in_write_session(request, _submit, spec, settings, idempotency_key)


def _submit(
    session: Session, spec: StudySpec, settings: JobSettings, idempotency_key: str | None
) -> Response:
    checked = validate_submission(spec, settings)
    result = studies.submit_study(session, checked, now=utcnow(), idempotency_key=idempotency_key)
    study = studies.read_study(session, result.study_id)
    headers = {"Location": views.study_path(study.id)}
    if not result.created:
        headers["Idempotent-Replayed"] = "true"
    return views.json_response(views.study_detail(session, study), status_code=202, headers=headers)


@router.get("", response_model=StudyPage, summary="List studies", responses=problem_responses(422))
async def list_studies(
    request: Request,
    status: StatusFilter = None,
    structure: StructureFilter = None,
    optimizer: OptimizerName = None,
    limit: Limit = 50,
    cursor: Cursor = None,
) -> Response:
    """Studies, newest first, filtered by status, structure and optimiser; cursor pagination."""
    state = status.value if status is not None else None
    return await in_read_transaction(request, _list, state, structure, optimizer, limit, cursor)


def _list(
    session: Reader,
    status: str | None,
    structure: int | None,
    optimizer: str | None,
    limit: int,
    cursor: str | None,
) -> Response:
    page = studies.list_studies(
        session,
        limit=limit,
        cursor=cursor,
        status=status,
        structure=structure,
        optimizer=optimizer,
    )
    body = StudyPage(items=views.study_list(session, page.items), next_cursor=page.next_cursor)
    return views.json_response(body)


@router.get(
    "/{study_id}",
    response_model=StudyDetail,
    summary="Read a study",
    responses=problem_responses(404, 422),
)
async def get_study(study_id: StudyId, request: Request) -> Response:
    """Status, progress, summary, best and preferred run, and links of one study."""
    return await in_read_transaction(request, _detail, study_id)


def _detail(session: Reader, study_id: int) -> Response:
    return views.json_response(views.study_detail(session, studies.read_study(session, study_id)))


@router.post(
    "/{study_id}/cancel",
    response_model=StudyDetail,
    summary="Cancel a study",
    responses=problem_responses(401, 404, 422),
)
async def cancel_study(study_id: StudyId, request: Request, _auth: WriteAccess) -> Response:
    """Cancel the queued and running runs of a study (a finished study stays as it is)."""
    return await in_write_session(request, _cancel, study_id)


def _cancel(session: Session, study_id: int) -> Response:
    studies.cancel(session, study_id, now=utcnow())
    return _detail(session, study_id)
