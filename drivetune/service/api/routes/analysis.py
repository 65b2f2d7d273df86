"""``/leaderboard`` and ``/compare``: rankings across studies and statistics between them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from drivetune.engine.parameters import STRUCTURES
from drivetune.reports.stats import IncomparableStudies, compare_studies
from drivetune.service.api.deps import in_read_transaction
from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.routes.params import MAX_ID, OptimizerName
from drivetune.service.api.schemas.analysis import (
    CompareOut,
    ComparePair,
    CompareStudy,
    Leaderboard,
    LeaderboardEntry,
)
from drivetune.service.api.schemas.common import problem_responses
from drivetune.service.api.views import json_response, run_path
from drivetune.service.queries import Reader, rankings

router = APIRouter(tags=["analysis"])

KEY_METRICS = ("rmse_track", "rmse_tors", "itae_track", "itae_tors")
MAX_COMPARED = 10


@router.get(
    "/leaderboard",
    response_model=Leaderboard,
    summary="Best runs of a problem",
    responses=problem_responses(422),
)
async def leaderboard(
    request: Request,
    structure: Annotated[
        int, Query(ge=min(STRUCTURES), le=max(STRUCTURES), description="Control structure.")
    ],
    problem: Annotated[
        str | None,
        Query(
            min_length=64,
            max_length=64,
            pattern=r"^[0-9a-f]{64}$",
            description="Problem hash; the paper's default problem of the structure if omitted.",
        ),
    ] = None,
    optimizer: OptimizerName = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 20,
) -> Response:
    """The best succeeded runs across all studies of the same problem: those whose gains meet
    the problem's limits first, lowest J first, then the rest by total normalised violation."""
    return await in_read_transaction(request, _leaderboard, structure, problem, optimizer, limit)


def _leaderboard(
    session: Reader, structure: int, problem: str | None, optimizer: str | None, limit: int
) -> Response:
    problem_hash = problem or rankings.default_problem_hash(structure)
    rows = rankings.leaderboard(
        session, structure=structure, problem_hash=problem_hash, optimizer=optimizer, limit=limit
    )
    entries = [
        LeaderboardEntry(
            rank=rank,
            run_id=row.id,
            study_id=row.study_id,
            study_name=row.study_name,
            optimizer=row.optimizer,
            run_index=row.run_index,
            gains=row.gains,
            J=row.J,
            hypervolume=row.hypervolume,
            nfev=row.nfev,
            stable=row.stable,
            feasible=row.violation == 0.0,
            violation=row.violation,
            metrics={
                label: {key: values.get(key) for key in KEY_METRICS}
                for label, values in (row.metrics or {}).items()
                if isinstance(values, dict) and label != "limits"
            },
            href=run_path(row.id),
        )
        for rank, row in enumerate(rows, start=1)
    ]
    board = Leaderboard(
        structure=structure, problem_hash=problem_hash, optimizer=optimizer, entries=entries
    )
    return json_response(board)


def parse_study_ids(text: str) -> list[int]:
    """Parse ``"3,5,8"`` into distinct ids (2 to 10 of them); each refusal says why in words."""
    parts = text.split(",")
    for part in parts:
        if not (part.isascii() and part.isdigit()) or len(part) > 10:
            raise ApiProblem(422, f"studies: {part!r} is not a study id", kind="validation")
    ids = [int(part) for part in parts]
    if len(set(ids)) != len(ids):
        raise ApiProblem(422, "studies: each study may be listed once", kind="validation")
    if not 2 <= len(ids) <= MAX_COMPARED:
        raise ApiProblem(422, f"studies: give 2 to {MAX_COMPARED} ids", kind="validation")
    if any(not 1 <= i <= MAX_ID for i in ids):
        raise ApiProblem(422, f"studies: ids must lie in [1, {MAX_ID}]", kind="validation")
    return ids


@router.get(
    "/compare",
    response_model=CompareOut,
    summary="Compare studies",
    responses=problem_responses(404, 422),
)
async def compare(
    request: Request,
    studies: Annotated[
        str,
        Query(
            max_length=200,
            description="2 to 10 comma-separated study ids.",
        ),
    ],
    tolerance: Annotated[
        float, Query(ge=0.0, le=10.0, allow_inf_nan=False, description="Relative success band.")
    ] = 0.01,
) -> Response:
    """Per study best/median/mean/worst/std of J and success rate against the best J seen;
    pairwise two-sided Mann–Whitney U with Holm correction and Vargha–Delaney A12.
    Multi-objective studies are compared by their runs' hypervolumes (larger is better)."""
    return await in_read_transaction(request, _compare, parse_study_ids(studies), tolerance)


def _compare(session: Reader, study_ids: list[int], tolerance: float) -> Response:
    samples = rankings.study_samples(session, study_ids)
    try:
        result = compare_studies(
            [s.sample for s in samples],
            [s.measure for s in samples],
            field="studies",
            tolerance=tolerance,
        )
    except IncomparableStudies as exc:
        raise ApiProblem(422, str(exc), kind="validation") from None
    rows = []
    for item in samples:
        stats = result["samples"][item.sample.label]
        rows.append(
            CompareStudy(
                study_id=item.study.id,
                name=item.study.name,
                status=item.study.status,
                structure=item.study.structure,
                optimizer=item.study.optimizer,
                problem_hash=item.study.problem_hash,
                **stats,
            )
        )
    pairs = [
        ComparePair(
            **{
                **pair,
                "a": int(pair["a"]),
                "b": int(pair["b"]),
                "lower": int(pair["lower"]) if pair["lower"] is not None else None,
                "better": int(pair["better"]) if pair["better"] is not None else None,
            }
        )
        for pair in result["pairs"]
    ]
    comparison = CompareOut(
        measure=result["measure"],
        tolerance=tolerance,
        best_seen=result["best_seen"],
        success_threshold=result["success_threshold"],
        same_problem=len({s.study.problem_hash for s in samples}) == 1,
        studies=rows,
        pairs=pairs,
    )
    return json_response(comparison)
