"""Bodies of the ``/bench-studies`` routes (issue 20's JSON names)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from drivetune.jobs.settings import MAX_BENCH_EXPERIMENTS
from drivetune.service.api.schemas.common import Schema

ClientId = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[!-~]+$")]
Real = Annotated[float, Field(allow_inf_nan=False)]
PositiveReal = Annotated[float, Field(gt=0.0, le=1e3, allow_inf_nan=False)]


class BenchExperiment(Schema):
    """The experiment every trial runs: a reference step, a load step, a horizon, Ts (the
    engine's scenario checks the ranges, naming the field under ``experiment.``)."""

    Ts: Real = 0.5e-3
    horizon: Real = 2.0
    wref: Real = 1.0
    load: Real = 1.0
    load_time: Real = 1.0


class BenchLimits(Schema):
    """Peaks no experiment may exceed (p.u.)."""

    torque_peak: PositiveReal
    shaft_torque_peak: PositiveReal


class BenchStudyCreate(Schema):
    """``POST /bench-studies``."""

    problem: Annotated[dict[Annotated[str, Field(max_length=64)], Any], Field(max_length=64)]
    experiment: BenchExperiment = Field(default_factory=BenchExperiment)
    limits: BenchLimits
    max_experiments: Annotated[int, Field(ge=1, le=MAX_BENCH_EXPERIMENTS)] = 12
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0


class ClientBody(Schema):
    """A bench client's identity, in every bench request."""

    client_id: ClientId


class FailBody(ClientBody):
    """``.../fail``: why the bench could not run the trial."""

    error: Annotated[str, Field(max_length=2000)] = "the bench could not run the trial"


class ResultBody(ClientBody):
    """``.../result``: the recorded traces, one value per sample (checked by the service)."""

    t: list[float]
    w1: list[float]
    w2: list[float]
    me: list[float]
