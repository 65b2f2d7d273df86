"""``/studies/{id}/runs/{run_id}/controller``: a run's controller as JSON, C99, Python or an FMU.

``format=c`` answers with a zip of ``drivetune_ctrl.h`` and ``drivetune_ctrl.c`` (fixed
timestamps: the same request gives the same bytes), or with one of them as text when
``file=header`` or ``file=source`` is given. ``float`` picks the C arithmetic (only with
``format=c``). ``format=fmu`` answers with the FMI 2.0 co-simulation FMU (its sources, built by
the importing tool). Errors are problem+json: 404 for an unknown study or a run of another study,
409 for a run without gains yet, 422 for a bad parameter.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response
from sqlalchemy.orm import Session

from drivetune.engine.parameters import FIELD_RANGES
from drivetune.export import FMU_FILE, render
from drivetune.export.archive import zip_files
from drivetune.export.render_c import HEADER, SOURCE
from drivetune.jobs.stored_controllers import RunNotFinished, run_controller, study_run
from drivetune.service.api.deps import in_read_session
from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.routes.params import RunId, StudyId
from drivetune.service.api.schemas.common import problem_responses

router = APIRouter(tags=["runs"])

MEDIA_TYPES = {
    "json": "application/json",
    "python": "text/x-python; charset=utf-8",
    "c": "text/x-c; charset=utf-8",
    "zip": "application/zip",
    "fmu": "application/octet-stream",
}


@router.get(
    "/studies/{study_id}/runs/{run_id}/controller",
    summary="Export a run's controller",
    response_class=Response,
    responses={
        200: {
            "description": "The discrete controller and observer of the run's gains: JSON "
            "(every coefficient with its unit, the state, the order of operations, the problem), "
            "C99 (a zip of header and source, or one of them with `file`), Python, or an FMI 2.0 "
            "co-simulation FMU with source code (`format=fmu`).",
            "content": {
                "application/json": {},
                "application/zip": {"schema": {"type": "string", "format": "binary"}},
                "text/x-c": {"schema": {"type": "string"}},
                "text/x-python": {"schema": {"type": "string"}},
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
            },
        },
        **problem_responses(404, 409, 422),
    },
)
async def export_controller(
    request: Request,
    study_id: StudyId,
    run_id: RunId,
    format: Annotated[
        Literal["json", "c", "python", "fmu"], Query(description="json, c, python or fmu")
    ] = "json",
    real: Annotated[
        Literal["float", "double"] | None,
        Query(
            alias="float", description="C arithmetic, float or double (format=c; default double)"
        ),
    ] = None,
    file: Annotated[
        Literal["header", "source"] | None,
        Query(description="format=c only: this one file as text instead of a zip of both"),
    ] = None,
    ts: Annotated[
        float | None,
        Query(
            ge=FIELD_RANGES["scenario.Ts"][0],  # the engine's rule, not a copy of it
            le=FIELD_RANGES["scenario.Ts"][1],
            allow_inf_nan=False,
            description="The drive's sample time (s).",
        ),
    ] = None,
    observer: Annotated[
        Literal["zoh", "euler"] | None,
        Query(description="Observer discretisation (default: the problem's, exact ZOH)."),
    ] = None,
    point: Annotated[
        int | None,
        Query(ge=0, description="A multi-objective run: this point of its front (0-based)."),
    ] = None,
) -> Response:
    """The run's controller, derived by the engine's own discretisation at the problem's Ts
    (or ``ts``); the `--verify` of `drivetune export` checks it against the engine."""
    if format != "c" and (real is not None or file is not None):
        raise ApiProblem(422, "float, file: only with format=c", kind="validation")
    return await in_read_session(
        request, _export, study_id, run_id, format, real, file, ts, observer, point
    )


def _export(
    session: Session,
    study_id: int,
    run_id: int,
    format: Literal["json", "c", "python", "fmu"],
    real: Literal["float", "double"] | None,
    file: Literal["header", "source"] | None,
    ts: float | None,
    observer: Literal["zoh", "euler"] | None,
    point: int | None,
) -> Response:
    study, run = study_run(session, study_id, run_id)
    try:
        description = run_controller(study, run, Ts=ts, observer=observer, point=point)
    except RunNotFinished as exc:
        raise ApiProblem(409, str(exc), kind="run-not-finished") from None
    files = render(description, format, real or "double")
    stem = f"drivetune-study-{study_id}-run-{run.index + 1}"
    if format == "fmu":
        return Response(
            zip_files(files),
            media_type=MEDIA_TYPES["fmu"],
            headers={"Content-Disposition": f'attachment; filename="{stem}-{FMU_FILE}"'},
        )
    if format == "c" and file is None:
        return Response(
            zip_files(files),
            media_type=MEDIA_TYPES["zip"],
            headers={"Content-Disposition": f'attachment; filename="{stem}-c.zip"'},
        )
    name = {"header": HEADER, "source": SOURCE}[file] if file else next(iter(files))
    return Response(
        files[name],
        media_type=MEDIA_TYPES[format],
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
