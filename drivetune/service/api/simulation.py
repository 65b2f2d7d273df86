"""One closed-loop simulation for the API: size-limited, decimated, JSON-safe."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drivetune.errors import FieldError
from drivetune.service.api.schemas.simulate import InertiaResponse, SimulateIn, SimulateOut


class SimulationTooLarge(FieldError):
    """The requested simulation exceeds the service's sample limit (its field: ``scenario``)."""


def _values(array: np.ndarray, stride: int) -> list[float | None]:
    picked = np.asarray(array, dtype=np.float64)[::stride]
    return [float(v) if math.isfinite(v) else None for v in picked.tolist()]


def _finite_metrics(metrics: dict[str, Any]) -> dict[str, float | None]:
    return {
        key: float(value) if value is not None and math.isfinite(value) else None
        for key, value in metrics.items()
    }


def check_simulation_size(request: SimulateIn, *, max_samples: int) -> int:
    """Return the request's cost, samples per inertia × inertias; raise above ``max_samples``.

    Raises
    ------
    SimulationTooLarge
        Naming the limit (``DRIVETUNE_SIMULATE_MAX_SAMPLES``).
    """
    from drivetune.engine.parameters import sample_count

    steps = sample_count(request.scenario.horizon, request.scenario.Ts)
    total = steps * len(request.t2_scales)
    if total > max_samples:
        raise SimulationTooLarge(
            "scenario",
            f"{steps} samples × {len(request.t2_scales)} inertias = {total} exceeds "
            f"{max_samples} (DRIVETUNE_SIMULATE_MAX_SAMPLES); shorten the horizon, raise Ts or "
            "ask for fewer inertias",
        )
    return total


def simulate_request(request: SimulateIn, *, max_samples: int) -> SimulateOut:
    """Run ``drivetune.engine.simulate`` for one request.

    Parameters
    ----------
    request
        Structure, gains, inertias, scenario, observer and loop options.
    max_samples
        Largest ``samples per inertia × inertias`` allowed.

    Returns
    -------
    SimulateOut
        Signals decimated to at most ``request.max_points`` samples (metrics use all samples).

    Raises
    ------
    SimulationTooLarge
        Before simulating, when the request is over the limit.
    drivetune.engine.EngineError
        For gains or a scenario the engine rejects (named field).
    """
    from drivetune.engine import (
        LoopOptions,
        Observer,
        Plant,
        Scenario,
        metrics_by_inertia,
        simulate,
    )

    check_simulation_size(request, max_samples=max_samples)
    response = simulate(
        request.structure,
        request.gains,
        t2_scales=tuple(request.t2_scales),
        plant=Plant(**request.plant.model_dump()),
        observer=Observer(**request.observer.model_dump()),
        scenario=Scenario(**request.scenario.model_dump()),
        options=LoopOptions(delay=request.delay, ideal_feedback=request.ideal_feedback),
    )
    labels = [f"{scale:g}" for scale in response.t2_scales]
    metrics = metrics_by_inertia(response, labels)
    stride = max(1, math.ceil(response.t.size / request.max_points))
    return SimulateOut(
        structure=response.structure,
        gains=response.gains,
        Ts=response.Ts,
        stride=stride,
        torque_limit=response.torque_limit,
        load_time=(
            response.load_step_index * response.Ts
            if response.load_step_index < response.t.size
            else None  # a horizon that ends before the load step
        ),
        t=_values(response.t, stride),
        wref=_values(response.wref, stride),
        load=_values(response.load, stride),
        responses=[
            InertiaResponse(
                t2_scale=scale,
                omega_motor=_values(response.omega_motor[row], stride),
                omega_load=_values(response.omega_load[row], stride),
                torque_motor=_values(response.torque_motor[row], stride),
                torque_shaft=_values(response.torque_shaft[row], stride),
                torque_shaft_estimate=_values(response.torque_shaft_estimate[row], stride),
                metrics=_finite_metrics(metrics[label]),
            )
            for row, (scale, label) in enumerate(zip(response.t2_scales, labels, strict=True))
        ],
    )
