"""Every error as RFC 9457 ``application/problem+json``, and never a traceback.

Domain errors map to statuses here, in one table: the routers only raise. Unexpected exceptions
are logged with their traceback on the server and answered with a bare 500 problem.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from sqlalchemy.exc import DBAPIError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from drivetune.engine.errors import EngineError
from drivetune.errors import FieldError
from drivetune.export.errors import ExportError
from drivetune.jobs.errors import (
    BenchStudyNotFound,
    BenchTokenRejected,
    IdempotencyConflict,
    InvalidJobArgument,
    LeaseConflict,
    ReproductionNotFound,
    RunNotFound,
    StudyNotFound,
)
from drivetune.jobs.submission import InvalidSubmission
from drivetune.optimizers.errors import OptimizerError
from drivetune.service.api.compute import ClientGone, ComputeCrashed, PoolBusy
from drivetune.service.api.schemas.common import PROBLEM_MEDIA_TYPE, status_title
from drivetune.service.api.simulation import SimulationTooLarge
from drivetune.service.queries.pagination import InvalidCursor

log = logging.getLogger(__name__)

PROBLEM_BASE = "urn:drivetune:problem:"


class ApiProblem(Exception):
    """An error a route raises to answer with a specific problem.

    Parameters
    ----------
    status
        HTTP status code.
    detail
        What went wrong, for this request.
    kind
        Short slug of the problem type (``urn:drivetune:problem:<kind>``).
    headers
        Extra response headers.
    """

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        kind: str | None = None,
        headers: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.kind = kind
        self.headers = dict(headers or {})


class ProblemJSONResponse(JSONResponse):
    """A JSON response with the problem+json media type."""

    media_type = PROBLEM_MEDIA_TYPE


def problem_response(
    request: Request,
    status: int,
    detail: str | None = None,
    *,
    kind: str | None = None,
    errors: list[dict[str, Any]] | None = None,
    headers: Mapping[str, str] | None = None,
) -> ProblemJSONResponse:
    """Build a problem+json response for ``request``.

    Parameters
    ----------
    request
        The failed request (its path becomes ``instance``).
    status
        HTTP status code; the title is its reason phrase.
    detail
        What went wrong.
    kind
        Problem type slug; ``about:blank`` when omitted.
    errors
        Invalid fields, for validation problems.
    headers
        Extra response headers.
    """
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + kind if kind else "about:blank",
        "title": status_title(status),
        "status": status,
        "detail": detail,
        "instance": request.url.path,
    }
    if errors is not None:
        body["errors"] = errors
    return ProblemJSONResponse(body, status_code=status, headers=dict(headers or {}))


def _loc(parts: Iterable[Any]) -> list[str | int]:
    return [p if isinstance(p, int) and not isinstance(p, bool) else str(p) for p in parts]


def field_errors(
    raw: Iterable[Mapping[str, Any]], prefix: tuple[str, ...] = ()
) -> list[dict[str, Any]]:
    """Reduce pydantic errors to ``{loc, msg, type}`` (the submitted input is never echoed); an
    error a validator raised as a :class:`FieldError` is located at the field it names (a
    dotted path from the body's top), with its own words."""
    reduced = []
    for error in raw:
        raised = error.get("ctx", {}).get("error")
        if isinstance(raised, FieldError) and raised.field:
            where = tuple(error.get("loc", ()))  # empty for a model's own validator
            root = where[:1] if where and where[0] in _ROOTS else ()
            parts = (int(p) if p.isdigit() else p for p in raised.field.split("."))
            loc, msg = (*prefix, *root, *parts), raised.detail
        else:
            loc, msg = (*prefix, *error.get("loc", ())), str(error.get("msg", "invalid"))
        reduced.append(
            {"loc": _loc(loc), "msg": msg, "type": str(error.get("type", "value_error"))}
        )
    return reduced


_ROOTS = ("body", "query", "path", "header")
"""The first part of a request error's pydantic location, kept where a validator names the
field itself (so every error of one response is located from the same root)."""


def _summary(errors: list[dict[str, Any]]) -> str:
    first = errors[0] if errors else None
    if first is None:
        return "the request is invalid"
    where = ".".join(str(p) for p in first["loc"])
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{where}: {first['msg']}{more}"


Handler = Callable[[Request, Any], ProblemJSONResponse]


def _on_http(request: Request, exc: StarletteHTTPException) -> ProblemJSONResponse:
    detail = exc.detail if isinstance(exc.detail, str) else status_title(exc.status_code)
    return problem_response(request, exc.status_code, detail, headers=exc.headers)


def _on_request_validation(request: Request, exc: RequestValidationError) -> ProblemJSONResponse:
    errors = field_errors(exc.errors())
    return problem_response(request, 422, _summary(errors), kind="validation", errors=errors)


def _on_validation(request: Request, exc: ValidationError) -> ProblemJSONResponse:
    errors = field_errors(exc.errors(), ("body",))
    return problem_response(request, 422, _summary(errors), kind="validation", errors=errors)


def _named_field(exc: ValueError) -> list[dict[str, Any]] | None:
    """The field a :class:`FieldError` names, as the body's ``errors`` (None: it names none)."""
    if not isinstance(exc, FieldError) or not exc.field:
        return None
    return [{"loc": exc.field.split("."), "msg": exc.detail, "type": "value_error"}]


def _on_invalid(request: Request, exc: ValueError) -> ProblemJSONResponse:
    return problem_response(request, 422, str(exc), kind="validation", errors=_named_field(exc))


def _on_not_found(request: Request, exc: LookupError) -> ProblemJSONResponse:
    return problem_response(request, 404, str(exc), kind="not-found")


def _on_too_large(request: Request, exc: SimulationTooLarge) -> ProblemJSONResponse:
    return problem_response(
        request, 422, str(exc), kind="simulation-too-large", errors=_named_field(exc)
    )


def _on_conflict(request: Request, exc: IdempotencyConflict) -> ProblemJSONResponse:
    return problem_response(request, 409, str(exc), kind="idempotency-key-reused")


def _on_lease_conflict(request: Request, exc: LeaseConflict) -> ProblemJSONResponse:
    return problem_response(request, 409, str(exc), kind="lease-conflict")


def _on_bench_token(request: Request, exc: BenchTokenRejected) -> ProblemJSONResponse:
    return problem_response(
        request,
        401,
        str(exc),
        kind="unauthorized",
        headers={"WWW-Authenticate": 'Bearer realm="drivetune-bench"'},
    )


def _on_api_problem(request: Request, exc: ApiProblem) -> ProblemJSONResponse:
    return problem_response(request, exc.status, exc.detail, kind=exc.kind, headers=exc.headers)


def _on_database(request: Request, exc: DBAPIError) -> ProblemJSONResponse:
    if isinstance(exc, OperationalError):
        log.warning("database unavailable on %s %s: %s", request.method, request.url.path, exc.orig)
        return problem_response(
            request,
            503,
            "the database is unavailable or busy; retry shortly",
            kind="database-unavailable",
            headers={"Retry-After": "1"},
        )
    return _on_unexpected(request, exc)


def _on_busy(request: Request, exc: PoolBusy) -> ProblemJSONResponse:
    return problem_response(
        request, 503, str(exc), kind="analysis-busy", headers={"Retry-After": str(exc.retry_after)}
    )


def _on_crashed(request: Request, exc: ComputeCrashed) -> ProblemJSONResponse:
    log.error("analysis on %s %s failed: %s", request.method, request.url.path, exc)
    return problem_response(request, 500, "the analysis failed", kind="internal")


def _on_client_gone(request: Request, exc: ClientGone) -> ProblemJSONResponse:
    return problem_response(request, 499, str(exc), kind="client-gone")  # nobody reads it


_out_of_threads = [False]
"""Whether a request has found no thread to start (logged once per process)."""


def _on_runtime(request: Request, exc: RuntimeError) -> ProblemJSONResponse:
    # The interpreter raises a bare RuntimeError when the OS refuses a new thread (a thread
    # or memory limit): the process is out of a resource, not broken — answer 503.
    if "can't start new thread" not in str(exc):
        raise exc  # on to the 500 handler, which logs it with its traceback
    if not _out_of_threads[0]:
        log.warning("cannot start a thread (%s); answering 503 (logged once)", exc)
        _out_of_threads[0] = True
    return problem_response(
        request,
        503,
        "the server is out of threads; retry shortly",
        kind="out-of-threads",
        headers={"Retry-After": "1"},
    )


def _on_unexpected(request: Request, exc: Exception) -> ProblemJSONResponse:
    # The server logs the traceback (Starlette re-raises after this response); the client
    # only learns that something failed.
    log.error("internal error on %s %s: %s", request.method, request.url.path, type(exc).__name__)
    return problem_response(request, 500, "an internal error occurred", kind="internal")


HANDLERS: tuple[tuple[type[Exception], Handler], ...] = (
    (StarletteHTTPException, _on_http),
    (RequestValidationError, _on_request_validation),
    (ValidationError, _on_validation),
    (ApiProblem, _on_api_problem),
    (IdempotencyConflict, _on_conflict),
    (StudyNotFound, _on_not_found),
    (RunNotFound, _on_not_found),
    (ReproductionNotFound, _on_not_found),
    (BenchStudyNotFound, _on_not_found),
    (BenchTokenRejected, _on_bench_token),
    (LeaseConflict, _on_lease_conflict),
    (InvalidJobArgument, _on_invalid),
    (SimulationTooLarge, _on_too_large),
    (InvalidSubmission, _on_invalid),
    (InvalidCursor, _on_invalid),
    (EngineError, _on_invalid),
    (ExportError, _on_invalid),
    (OptimizerError, _on_invalid),
    (FieldError, _on_invalid),
    (DBAPIError, _on_database),
    (PoolBusy, _on_busy),
    (ComputeCrashed, _on_crashed),
    (ClientGone, _on_client_gone),
    (RuntimeError, _on_runtime),
    (Exception, _on_unexpected),
)
"""Exception class → problem; the most specific class of an exception wins."""


def install_problem_handlers(app: FastAPI) -> None:
    """Register every handler of :data:`HANDLERS` on ``app``."""
    for exc_class, handler in HANDLERS:
        app.add_exception_handler(exc_class, handler)
