"""Schemas of the gain-set analyses the figures need: poles over the T2 sweep (Fig. 9), the
observer trade-off (Fig. 6d) and the set-ups of the paper's response figures (Figs. 10-13)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from drivetune.engine.parameters import Structure
from drivetune.service.api.schemas.common import FiniteFloat, Schema
from drivetune.service.api.schemas.simulate import ObserverIn, Scale, refuse_idle_loop_fields

Pole = Annotated[list[float], Field(min_length=2, max_length=2, description="[Re, Im] in 1/s.")]


class PolesIn(Schema):
    """One gain set and the loop it runs in, swept over load inertias."""

    structure: Structure
    gains: Annotated[
        dict[Annotated[str, Field(max_length=8)], FiniteFloat], Field(min_length=1, max_length=8)
    ]
    t2_scales: Annotated[list[Scale], Field(min_length=1, max_length=41)] | None = Field(
        default=None, description="Load inertias as multiples of T2n; Fig. 9's sweep if omitted."
    )
    observer: ObserverIn = Field(default_factory=ObserverIn)
    Ts: Annotated[float, Field(ge=1e-5, le=0.1, allow_inf_nan=False)] = 0.5e-3
    delay: Literal["lag", "transport"] = "lag"
    ideal_feedback: bool = False

    @model_validator(mode="after")
    def _no_field_that_does_nothing(self) -> PolesIn:
        refuse_idle_loop_fields(self)
        return self


class ReducedPoles(Schema):
    """The paper's reduced closed-loop poles (eqs. 6-7), one list per inertia."""

    poles: list[list[Pole]]
    stable: list[bool]
    min_damping: list[float | None]


class FullLoopEigenvalues(Schema):
    """Eigenvalues of the complete linearised sampled-data loop, one list per inertia."""

    eigenvalues: list[list[Pole]] = Field(description="[Re, Im] of z (discrete).")
    max_abs_eigenvalue: list[float | None]
    stable: list[bool]
    min_damping: list[float | None]


class PolesOut(Schema):
    """Stability of one gain set over a load-inertia sweep."""

    structure: int
    gains: dict[str, float]
    t2_scales: list[float]
    reduced: ReducedPoles
    full_loop: FullLoopEigenvalues
    stable: bool = Field(description="The full loop is stable at every inertia.")
    min_damping: float | None = Field(description="Smallest full-loop damping over the sweep.")


class ObserverPoint(Schema):
    """Settling time and noise of the shaft-torque estimate at one observer bandwidth."""

    omega: float = Field(description="Observer bandwidth ωo (1/s).")
    settling_time: float | None = Field(description="2 % settling time of m̂s (s); null: never.")
    rms_error: float | None = Field(description="Steady-state RMS error of m̂s (p.u.).")


class ObserverTradeoffOut(Schema):
    """Fig. 6d: the observer's speed against its noise, over its bandwidth."""

    xi: float
    noise_sigma: float
    seed: int
    points: list[ObserverPoint]


class ResponseCase(Schema):
    """One response figure: a reference speed simulated at several load inertias."""

    figure: str = Field(description="The paper's figure, e.g. fig10.")
    wref: float
    load: float
    load_time: float
    horizon: float
    Ts: float
    noise_sigma: float
    noise_seed: int
    t2_scales: list[float]


class PaperFiguresOut(Schema):
    """The set-ups of the paper's figures, as the engine defines them."""

    responses: list[ResponseCase] = Field(description="Figs. 10-13.")
    t2_sweep: list[float] = Field(description="Fig. 9's load inertias (multiples of T2n).")
    metric_inertias: dict[str, float] = Field(description="Fig. 8's inertias by label.")
