"""Schemas of ``POST /robustness``: J and every limit of one gain set over an inertia × Tc grid."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from drivetune.service.api.schemas.common import FiniteFloat, Schema

GridValue = Annotated[float, Field(gt=0.0, le=1e3, allow_inf_nan=False)]
Grid = list[list[float | None]]

MAX_AXIS = 100
"""Values per axis, as ``drivetune robustness``'s ``low:high:count`` allows."""


class RobustnessIn(Schema):
    """A problem object, one gain set and the grid, as ``drivetune robustness`` takes them."""

    problem: Annotated[dict[str, Any], Field(max_length=64)] = Field(
        description="The problem object of a study (at least its structure); its limits mark "
        "failures, its scenario set and limits are replaced by the grid."
    )
    gains: Annotated[
        dict[Annotated[str, Field(max_length=8)], FiniteFloat], Field(min_length=1, max_length=8)
    ]
    inertia: Annotated[list[GridValue], Field(min_length=1, max_length=MAX_AXIS)] = Field(
        default_factory=lambda: [1.0, 3.0, 6.0, 10.0],
        description="Load inertias as multiples of T2n.",
    )
    tc: Annotated[list[GridValue], Field(min_length=1, max_length=MAX_AXIS)] | None = Field(
        default=None,
        description="Shaft Tc factors, multiples of the problem's plant.Tc; default 0.5, 1, 2 "
        "(1 alone with ideal_feedback, whose map is over inertia alone).",
    )


class RobustnessOut(Schema):
    """Row-major grids of shape ``(len(inertia), len(tc_factor))``; null where not finite."""

    structure: int
    gains: dict[str, float]
    inertia: list[float]
    tc_factor: list[float]
    J: Grid = Field(
        description="Per-plant score 0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL|."
    )
    stable: list[list[bool]]
    feasible: list[list[bool]] = Field(description="Stable and every limit of the problem met.")
    limits: dict[str, Grid] = Field(description="Every limit's value, whether set or not.")
    units: dict[str, str]
    bounds: dict[str, float] = Field(description="The problem's limits.")
    margins: dict[str, Grid] = Field(
        description="Per limit of the problem: bound − value (value − bound for min_damping); "
        "≥ 0 met."
    )
