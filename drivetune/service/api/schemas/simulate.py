"""Schemas of ``POST /simulate``: one closed-loop response for given gains and scenario."""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, Literal, Protocol

from pydantic import Field, model_validator

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import (
    FIELD_RANGES,
    INTEGER_FIELDS,
    MAX_NOISE_SEED,
    Observer,
    Plant,
    Scenario,
    Structure,
    idle_loop_option,
)
from drivetune.errors import FieldError
from drivetune.service.api.schemas.common import FiniteFloat, Schema

Scale = Annotated[float, Field(gt=0.0, le=20.0, allow_inf_nan=False)]


def engine_field(owner: type[Plant] | type[Observer] | type[Scenario], name: str) -> Any:
    """A field of ``owner`` (the engine's :class:`Plant`, :class:`Observer` or
    :class:`Scenario`) with the engine's own default and admissible range
    (:data:`drivetune.engine.parameters.FIELD_RANGES`): the API accepts exactly the values the
    engine accepts (strict numbers, as the engine takes no text or booleans; integers where the
    engine wants integers)."""
    default = next(f.default for f in dataclasses.fields(owner) if f.name == name)
    key = f"{owner.__name__.lower()}.{name}"
    if key == "scenario.noise_seed":
        return Field(default=default, ge=0, le=MAX_NOISE_SEED, strict=True)
    low, high = FIELD_RANGES[key]
    if key in INTEGER_FIELDS:
        return Field(default=default, ge=int(low), le=int(high), strict=True)
    return Field(default=default, ge=low, le=high, allow_inf_nan=False, strict=True)


class PlantIn(Schema):
    """The two-mass plant (eq. 1, Table 2) and the bench's imperfections (MODEL.md §13: shaft
    damping, viscous and Coulomb friction, the current loop), each off by default."""

    T1: float = engine_field(Plant, "T1")
    T2n: float = engine_field(Plant, "T2n")
    Tc: float = engine_field(Plant, "Tc")
    torque_limit: float = engine_field(Plant, "torque_limit")
    Dc: float = engine_field(Plant, "Dc")
    b1: float = engine_field(Plant, "b1")
    b2: float = engine_field(Plant, "b2")
    c1: float = engine_field(Plant, "c1")
    c2: float = engine_field(Plant, "c2")
    friction_width: float = engine_field(Plant, "friction_width")
    Ti: float = engine_field(Plant, "Ti")


class ScenarioIn(Schema):
    """The experiment: reference step at t = 0, load step at ``load_time`` (MODEL.md §5), and
    the bench's encoder and computation delay (MODEL.md §13), off by default."""

    horizon: float = engine_field(Scenario, "horizon")
    Ts: float = engine_field(Scenario, "Ts")
    wref: float = engine_field(Scenario, "wref")
    load: float = engine_field(Scenario, "load")
    load_time: float = engine_field(Scenario, "load_time")
    noise_sigma: float = engine_field(Scenario, "noise_sigma")
    noise_seed: int = engine_field(Scenario, "noise_seed")
    encoder_pulses: int = engine_field(Scenario, "encoder_pulses")
    rated_speed: float = engine_field(Scenario, "rated_speed")
    delay_samples: int = engine_field(Scenario, "delay_samples")


class ObserverIn(Schema):
    """The disturbance observer: damping ξo and bandwidth ωo (1/s), and the motor time constant
    it models (``model_T1``; 0, the default: the plant's T1)."""

    xi: float = engine_field(Observer, "xi")
    omega: float = engine_field(Observer, "omega")
    model_T1: float = engine_field(Observer, "model_T1")


class LoopFields(Protocol):
    """A request's loop fields (:class:`SimulateIn`, ``PolesIn``)."""

    @property
    def structure(self) -> int: ...
    @property
    def delay(self) -> str: ...
    @property
    def ideal_feedback(self) -> bool: ...
    @property
    def model_fields_set(self) -> set[str]: ...


def refuse_idle_loop_fields(request: LoopFields) -> None:
    """Refuse a loop field that would do nothing (:func:`~drivetune.engine.parameters.
    idle_loop_option`, as the CLI refuses ``--delay`` and ``--observer-omega``)."""
    idle = idle_loop_option(
        request.structure,
        delay=request.delay if request.delay == "transport" else None,
        ideal_feedback=request.ideal_feedback,
        observer_given="observer" in request.model_fields_set,
    )
    if idle is not None:
        raise FieldError(*idle)


class SimulateIn(Schema):
    """One gain set, simulated at one or more load inertias."""

    structure: Structure
    gains: Annotated[
        dict[Annotated[str, Field(max_length=8)], FiniteFloat], Field(min_length=1, max_length=8)
    ]
    t2_scales: Annotated[list[Scale], Field(min_length=1, max_length=8)] = Field(
        default_factory=lambda: [1.0], description="Load inertias as multiples of T2n."
    )
    plant: PlantIn = Field(default_factory=PlantIn)
    scenario: ScenarioIn = Field(default_factory=ScenarioIn)
    observer: ObserverIn = Field(default_factory=ObserverIn)
    delay: Literal["lag", "transport"] = "lag"
    ideal_feedback: bool = False
    max_points: Annotated[int, Field(ge=10, le=20_000)] = Field(
        default=4000, description="Signals are decimated to at most this many samples."
    )

    @model_validator(mode="after")
    def _no_field_that_does_nothing(self) -> SimulateIn:
        refuse_idle_loop_fields(self)
        given = self.scenario
        if "load_time" not in given.model_fields_set:
            return self  # the default load step past a horizon cut short: no load step
        try:
            scenario = Scenario(**given.model_dump())
        except EngineError:
            return self  # the engine names the fault when it runs (scenario.<field>)
        scenario.refuse_idle_load_step()
        return self


class InertiaResponse(Schema):
    """The response at one load inertia (null where the simulation diverged to non-finite)."""

    t2_scale: float
    omega_motor: list[float | None]
    omega_load: list[float | None]
    torque_motor: list[float | None]
    torque_shaft: list[float | None]
    torque_shaft_estimate: list[float | None]
    metrics: dict[str, float | None]


class SimulateOut(Schema):
    """Sampled responses and their metrics."""

    structure: int
    gains: dict[str, float]
    Ts: float
    stride: int = Field(description="Every stride-th sample is returned.")
    torque_limit: float
    load_time: float | None = Field(
        description="The first sample carrying the load (s); null: the horizon ends before it."
    )
    t: list[float]
    wref: list[float]
    load: list[float]
    responses: list[InertiaResponse]
