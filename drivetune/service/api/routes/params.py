"""Shared path and query parameters, with their limits."""

from __future__ import annotations

from typing import Annotated

from fastapi import Path, Query

from drivetune.engine.parameters import STRUCTURES
from drivetune.jobs.models import StudyStatus

MAX_ID = 2**31 - 1
"""Largest id: ``studies.id`` and ``runs.id`` are 32-bit integer columns."""

StudyId = Annotated[int, Path(ge=1, le=MAX_ID, description="Study id.")]
RunId = Annotated[int, Path(ge=1, le=MAX_ID, description="Run id.")]
Limit = Annotated[int, Query(ge=1, le=200, description="Page size.")]
Cursor = Annotated[
    str | None,
    Query(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$", description="Next page."),
]
StructureFilter = Annotated[
    int | None, Query(ge=min(STRUCTURES), le=max(STRUCTURES), description="Control structure.")
]
OptimizerName = Annotated[
    str | None, Query(min_length=1, max_length=32, pattern=r"^[a-z][a-z0-9_]*$")
]
StatusFilter = Annotated[StudyStatus | None, Query(description="Only studies in this state.")]
