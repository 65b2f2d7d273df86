"""Schemas of the progress stream's events (documentation of ``text/event-stream`` data)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from drivetune.service.api.schemas.common import Schema


class RunProgressItem(Schema):
    """One run in a progress event."""

    id: int
    index: int
    status: str
    attempts: int
    iteration: int | None = Field(description="Latest optimiser iteration (final nit when done).")
    nfev: int | None = Field(description="Objective evaluations so far.")
    best_J: float | None = Field(
        description="Best J so far (final J when done); for several objectives the recommended "
        "point's J once the run is done, null before."
    )
    hypervolume: float | None = Field(
        default=None,
        description="Several objectives: the hypervolume of the run's front so far (final when "
        "done); null for one objective.",
    )


class ProgressEventData(Schema):
    """``event: progress``: the study's status and every run's progress."""

    study_id: int
    status: str
    measure: Literal["J", "hypervolume"] = Field(
        default="J",
        description="What the runs are measured by: `best_J`, or for a multi-objective study "
        "their `hypervolume` (larger is better).",
    )
    runs_finished: int
    runs_total: int
    evaluations_done: int
    evaluations_total: int
    runs: list[RunProgressItem]


class EndEventData(Schema):
    """``event: end``: the study is terminal; the stream closes after this event."""

    study_id: int
    status: str
    summary: dict[str, Any] | None
    preferred_run_index: int | None


EVENT_SCHEMAS = (ProgressEventData, EndEventData, RunProgressItem)


def event_stream_schema() -> dict[str, Any]:
    """JSON schema of one event of the stream, as a client parses it."""
    return {
        "type": "object",
        "required": ["event", "data"],
        "properties": {
            "event": {"type": "string", "enum": ["progress", "end"]},
            "id": {"type": "string"},
            "data": {
                "type": "string",
                "contentMediaType": "application/json",
                "contentSchema": {
                    "oneOf": [
                        {"$ref": "#/components/schemas/ProgressEventData"},
                        {"$ref": "#/components/schemas/EndEventData"},
                    ]
                },
            },
        },
    }
