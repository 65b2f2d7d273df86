"""``/studies/{id}/runs/{run_id}/controller``: a run's tuned controller as JSON, C99 or Python.

``format=c`` answers with a zip of ``drivetune_ctrl.h`` and ``drivetune_ctrl.c`` (fixed
timestamps: the same request gives the same bytes), or with one of them as text when
``file=header`` or ``file=source`` is given. ``float`` picks the C arithmetic (only with
``format=c``). Errors are problem+json: 404 for an unknown study or a run of another study,
409 for a run without gains yet, 422 for a bad parameter.
"""

from __future__ import annotations

import io
import zipfile
from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response

from drivetune.engine.parameters import FIELD_RANGES
from drivetune.export import render
from drivetune.export.render_c import HEADER, SOURCE
from drivetune.service.api.deps import SessionDep
from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.routes.params import RunId, StudyId
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.queries.controllers import RunNotFinished, run_controller, study_run

router = APIRouter(tags=["runs"])

MEDIA_TYPES = {
    "json": "application/json",
    "python": "text/x-python; charset=utf-8",
    "c": "text/x-c; charset=utf-8",
    "zip": "application/zip",
}
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def _zip(files: dict[str, str]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, text in files.items():
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, text)
    return buffer.getvalue()


@router.get(
    "/studies/{study_id}/runs/{run_id}/controller",
    summary="Export a run's controller",
    response_class=Response,
    responses={
        200: {
            "description": "The discrete controller and observer of the run's gains: JSON "
            "(every coefficient with its unit, the state, the order of operations, the problem), "
            "C99 (a zip of header and source, or one of them with `file`) or Python.",
            "content": {
                "application/json": {},
                "application/zip": {"schema": {"type": "string", "format": "binary"}},
                "text/x-c": {"schema": {"type": "string"}},
                "text/x-python": {"schema": {"type": "string"}},
            },
        },
        **problem_responses(404, 409, 422),
    },
)
def export_controller(
    study_id: StudyId,
    run_id: RunId,
    session: SessionDep,
    format: Annotated[
        Literal["json", "c", "python"], Query(description="json, c or python")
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
) -> Response:
    """The run's controller, derived by the engine's own discretisation at the problem's Ts
    (or ``ts``); the `--verify` of `drivetune export` checks it against the engine."""
    if format != "c" and (real is not None or file is not None):
        raise ApiProblem(422, "float, file: only with format=c", kind="validation")
    study, run = study_run(session, study_id, run_id)
    try:
        description = run_controller(study, run, Ts=ts, observer=observer)
    except RunNotFinished as exc:
        raise ApiProblem(409, str(exc), kind="run-not-finished") from None
    files = render(description, format, real or "double")
    stem = f"drivetune-study-{study_id}-run-{run.index + 1}"
    if format == "c" and file is None:
        return Response(
            _zip(files),
            media_type=MEDIA_TYPES["zip"],
            headers={"Content-Disposition": f'attachment; filename="{stem}-c.zip"'},
        )
    name = {"header": HEADER, "source": SOURCE}[file] if file else next(iter(files))
    return Response(
        files[name],
        media_type=MEDIA_TYPES[format],
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
