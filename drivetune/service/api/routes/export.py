"""``/studies/{id}/export``: a study's runs as CSV (one row per run) or JSON (everything)."""

from __future__ import annotations

import csv
import io
import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from drivetune.service.api import views
from drivetune.service.api.deps import in_read_transaction
from drivetune.service.api.routes.params import StudyId
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.queries import AnyRow, Reader, runs, studies

router = APIRouter(tags=["studies"])

METRIC_COLUMNS = ("rmse_track", "rmse_tors", "itae_track", "itae_tors")


def _csv(gain_names: list[str], rows: list[AnyRow]) -> str:
    labels = sorted({label for run in rows for label in (run.metrics or {})})
    header = ["index", "seed", "status", "attempts", "J", "nfev", "nit", "stable", *gain_names]
    header += [f"{m}@{label}" for label in labels for m in METRIC_COLUMNS]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for run in rows:
        gains = run.gains or {}
        metrics = run.metrics or {}
        writer.writerow(
            [
                run.run_index,
                run.seed,
                run.status,
                run.attempts,
                run.J,
                run.nfev,
                run.nit,
                run.stable,
            ]
            + [gains.get(name) for name in gain_names]
            + [(metrics.get(label) or {}).get(m) for label in labels for m in METRIC_COLUMNS]
        )
    return buffer.getvalue()


@router.get(
    "/studies/{study_id}/export",
    summary="Export a study",
    response_class=Response,
    responses={
        200: {
            "description": "CSV (one row per run) or JSON (study, runs, histories).",
            "content": {"text/csv": {"schema": {"type": "string"}}, "application/json": {}},
        },
        **problem_responses(404, 422),
    },
)
async def export_study(
    study_id: StudyId,
    request: Request,
    format: Annotated[Literal["csv", "json"], Query(description="csv or json")] = "csv",
) -> Response:
    """Download a study's results: CSV of the runs, or JSON with the study, runs and histories."""
    return await in_read_transaction(request, _export, study_id, format)


def _export(session: Reader, study_id: int, format: str) -> Response:
    study = studies.read_study(session, study_id)
    rows = runs.all_runs(session, study_id)
    filename = f"drivetune-study-{study_id}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{filename}"'}
    if format == "csv":
        body = _csv(list(study.gain_bounds), rows)
        return Response(body, media_type="text/csv; charset=utf-8", headers=headers)
    history = runs.histories(session, [run.id for run in rows])
    payload: dict[str, Any] = {
        "study": views.study_detail(session, study).model_dump(mode="json"),
        "runs": [views.run_detail(run, history[run.id]).model_dump(mode="json") for run in rows],
    }
    body = json.dumps(payload, allow_nan=False, separators=(",", ":"))
    return Response(body, media_type="application/json", headers=headers)
