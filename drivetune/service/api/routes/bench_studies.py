"""``/bench-studies``: tune on a bench over HTTP (issue 20's ask/tell protocol).

``POST /bench-studies`` (write token) creates a study and answers its ``bench_token`` once. Every
other route of a study but ``GET`` is a bench route: it needs that study's bench token as
``Authorization: Bearer <bench_token>`` and nothing else, and the token opens no other route.
The protocol's state (leases, fencing, the policy) is :mod:`drivetune.jobs.bench_studies`'.
"""

from __future__ import annotations

from datetime import timedelta
from typing import TYPE_CHECKING, Annotated, Any

import anyio
from fastapi import APIRouter, Depends, Path, Request, Response
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import Connection
from sqlalchemy.orm import Session

from drivetune.jobs.db import utcnow
from drivetune.jobs.settings import JobSettings
from drivetune.service.api.deps import (
    JobSettingsDep,
    WriteAccess,
    in_read_transaction,
    in_write_session,
)
from drivetune.service.api.routes.params import MAX_ID
from drivetune.service.api.schemas.bench_studies import (
    BenchStudyCreate,
    ClientBody,
    FailBody,
    ResultBody,
)
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.views import API_PREFIX

if TYPE_CHECKING:
    from drivetune.jobs.bench_studies import BenchStudyRequest

router = APIRouter(prefix="/bench-studies", tags=["bench studies"])

BenchStudyId = Annotated[int, Path(ge=1, le=MAX_ID, description="Bench study id.")]
TrialId = Annotated[int, Path(ge=1, le=MAX_ID, description="Trial id.")]

_bearer = HTTPBearer(auto_error=False, description="The bench study's bench_token.")
BenchBearer = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
BENCH_ERRORS = problem_responses(400, 401, 404, 409, 413, 422)


def _bench() -> Any:
    """:mod:`drivetune.jobs.bench_studies`, imported on first use: it loads the engine, which
    the web process does not load at start-up."""
    from drivetune.jobs import bench_studies

    return bench_studies


def _token(credentials: HTTPAuthorizationCredentials | None) -> str | None:
    return credentials.credentials if credentials is not None else None


def _lease(settings: JobSettings) -> timedelta:
    return timedelta(seconds=settings.bench_lease_seconds)


def _json(body: Any, status_code: int = 200, headers: dict[str, str] | None = None) -> Response:
    return JSONResponse(body, status_code=status_code, headers=headers)


@router.post(
    "",
    status_code=201,
    summary="Create a bench study",
    responses={
        201: {"description": "Created; bench_token is shown only here."},
        **problem_responses(400, 401, 413, 422),
    },  # fmt: skip
)
async def create_bench_study(
    body: BenchStudyCreate, request: Request, settings: JobSettingsDep, _auth: WriteAccess
) -> Response:
    """Check and store the study (its model's tuning left to a worker), answer its id and
    bench token (shown once)."""
    checked = await anyio.to_thread.run_sync(_check, body, settings)
    return await in_write_session(request, _create, checked, settings.bench_model_budget)


def _check(body: BenchStudyCreate, settings: JobSettings) -> BenchStudyRequest:
    """Check the request (it loads the engine: in a thread)."""
    bench = _bench()
    checked: BenchStudyRequest = bench.parse_request(
        body.model_dump(),
        budget=settings.bench_model_budget,
        max_model_samples=settings.bench_max_model_samples,
    )
    return checked


def _create(session: Session, checked: BenchStudyRequest, budget: int) -> Response:
    bench = _bench()
    now = utcnow()
    study, token = bench.create_bench_study(session, checked, now=now, budget=budget)
    view = bench.study_view(study, now=now)
    return _json(
        {**view, "bench_token": token},
        201,
        {"Location": f"{API_PREFIX}/bench-studies/{study.id}"},
    )


@router.get("/{study_id}", summary="Read a bench study", responses=problem_responses(404, 422))
async def read_bench_study(study_id: BenchStudyId, request: Request) -> Response:
    """State, every trial with its gains, prediction and measurements, the recommendation."""
    return await in_read_transaction(request, _read, study_id)


def _read(connection: Connection, study_id: int) -> Response:
    bench = _bench()
    with Session(bind=connection) as session:
        study = bench.get_bench_study(session, study_id)
        return _json(bench.study_view(study, now=utcnow()))


@router.get(
    "/{study_id}/trials/{trial_id}/traces",
    summary="A trial's traces and the twin's prediction",
    responses=problem_responses(404, 422),
)
async def trial_traces(study_id: BenchStudyId, trial_id: TrialId, request: Request) -> Response:
    """The trial's recorded ``t``, ``w1``, ``w2``, ``me`` (null before its result) and the
    study's twin's response to the same gains and experiment, thinned to 2,000 samples."""
    return await in_read_transaction(request, _traces, study_id, trial_id)


def _traces(connection: Connection, study_id: int, trial_id: int) -> Response:
    bench = _bench()
    with Session(bind=connection) as session:
        return _json(bench.trial_traces(session, study_id, trial_id))


@router.post("/{study_id}/suggest", summary="Lease the next trial", responses=BENCH_ERRORS)
async def suggest(
    study_id: BenchStudyId,
    body: ClientBody,
    request: Request,
    settings: JobSettingsDep,
    credentials: BenchBearer,
) -> Response:
    """The trial this client holds, else the next one, leased; or ``trial: null``."""
    return await in_write_session(request, _suggest, study_id, body, settings, _token(credentials))


def _suggest(
    session: Session, study_id: int, body: ClientBody, settings: JobSettings, token: str | None
) -> Response:
    bench = _bench()
    bench.check_token(session, study_id, token)
    got = bench.suggest(
        session,
        study_id,
        body.client_id,
        now=utcnow(),
        lease=_lease(settings),
        max_attempts=settings.max_attempts,
    )
    if got.trial is None:
        return _json({"trial": None, "done": got.done, "reason": got.reason})
    return _json({"trial": bench.offered_trial(got.trial)})


@router.post(
    "/{study_id}/trials/{trial_id}/extend", summary="Renew a trial's lease", responses=BENCH_ERRORS
)
async def extend(
    study_id: BenchStudyId,
    trial_id: TrialId,
    body: ClientBody,
    request: Request,
    settings: JobSettingsDep,
    credentials: BenchBearer,
) -> Response:
    """Renew the lease this client holds (409 when it holds none)."""
    return await in_write_session(
        request, _extend, study_id, trial_id, body, settings, _token(credentials)
    )


def _extend(
    session: Session,
    study_id: int,
    trial_id: int,
    body: ClientBody,
    settings: JobSettings,
    token: str | None,
) -> Response:
    bench = _bench()
    bench.check_token(session, study_id, token)
    trial = bench.extend(
        session, study_id, trial_id, body.client_id, now=utcnow(), lease=_lease(settings)
    )
    return _json({"trial": bench.offered_trial(trial)})


@router.post(
    "/{study_id}/trials/{trial_id}/result",
    summary="Report a trial's traces",
    responses=BENCH_ERRORS,
)
async def result(
    study_id: BenchStudyId,
    trial_id: TrialId,
    body: ResultBody,
    request: Request,
    credentials: BenchBearer,
) -> Response:
    """Store and score the traces (idempotent); 409 for a lease expired or another's."""
    return await in_write_session(request, _result, study_id, trial_id, body, _token(credentials))


def _result(
    session: Session, study_id: int, trial_id: int, body: ResultBody, token: str | None
) -> Response:
    bench = _bench()
    bench.check_token(session, study_id, token)
    traces = {name: getattr(body, name) for name in ("t", "w1", "w2", "me")}
    trial = bench.report(session, study_id, trial_id, body.client_id, traces, now=utcnow())
    return _json(bench.trial_view(trial))


@router.post(
    "/{study_id}/trials/{trial_id}/fail", summary="Give a trial back", responses=BENCH_ERRORS
)
async def fail(
    study_id: BenchStudyId,
    trial_id: TrialId,
    body: FailBody,
    request: Request,
    settings: JobSettingsDep,
    credentials: BenchBearer,
) -> Response:
    """The bench could not run it: its candidate is offered again."""
    return await in_write_session(
        request, _fail, study_id, trial_id, body, settings, _token(credentials)
    )


def _fail(
    session: Session,
    study_id: int,
    trial_id: int,
    body: FailBody,
    settings: JobSettings,
    token: str | None,
) -> Response:
    bench = _bench()
    bench.check_token(session, study_id, token)
    trial = bench.fail(
        session,
        study_id,
        trial_id,
        body.client_id,
        body.error,
        now=utcnow(),
        max_attempts=settings.max_attempts,
    )
    return _json(bench.trial_view(trial))


@router.post(
    "/{study_id}/trials/{trial_id}/abandon", summary="Never offer a trial again",
    responses=BENCH_ERRORS,
)  # fmt: skip
async def abandon(
    study_id: BenchStudyId,
    trial_id: TrialId,
    body: ClientBody,
    request: Request,
    credentials: BenchBearer,
) -> Response:
    """End the trial without a result; its candidate is never offered again."""
    return await in_write_session(request, _abandon, study_id, trial_id, body, _token(credentials))


def _abandon(
    session: Session, study_id: int, trial_id: int, body: ClientBody, token: str | None
) -> Response:
    bench = _bench()
    bench.check_token(session, study_id, token)
    trial = bench.abandon(session, study_id, trial_id, body.client_id, now=utcnow())
    return _json(bench.trial_view(trial))


@router.get(
    "/{study_id}/trials/{trial_id}/controller",
    summary="A trial's controller as Python",
    response_class=Response,
    responses={
        200: {"content": {"text/x-python": {"schema": {"type": "string"}}}},
        **problem_responses(401, 404, 422),
    },
)
async def trial_controller(
    study_id: BenchStudyId, trial_id: TrialId, request: Request, credentials: BenchBearer
) -> Response:
    """What ``drivetune export --format python`` writes for the trial's gains on the study's
    problem, at the experiment's Ts."""
    return await in_read_transaction(request, _controller, study_id, trial_id, _token(credentials))


def _controller(
    connection: Connection, study_id: int, trial_id: int, token: str | None
) -> Response:
    bench = _bench()
    from drivetune.export import describe_controller, render

    with Session(bind=connection) as session:
        bench.check_token(session, study_id, token)
        problem, trial = bench.trial_controller_source(session, study_id, trial_id)
    description = describe_controller(
        problem.structure,
        trial.gains,
        problem=problem,
        Ts=float(trial.experiment["Ts"]),
        source={"bench_study": study_id, "trial": trial.id, "kind": trial.kind},
    )
    files = render(description, "python")
    name = next(iter(files))
    return Response(
        files[name],
        media_type="text/x-python; charset=utf-8",
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
