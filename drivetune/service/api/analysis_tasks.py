"""The analyses the API runs in its analysis processes (:mod:`.compute`), each returning JSON."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import drivetune.engine as engine
from drivetune.engine.parameters import DelayKind
from drivetune.service.api.schemas.loop_analysis import (
    ObserverPoint,
    ObserverTradeoffOut,
    PolesIn,
    PolesOut,
)
from drivetune.service.api.schemas.robustness import RobustnessOut
from drivetune.service.api.schemas.simulate import SimulateIn
from drivetune.service.api.simulation import simulate_request


def _finite_or_none(values: list[float]) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in values]


def simulate_json(body: SimulateIn, max_samples: int) -> bytes:
    """``POST /simulate``'s response body."""
    return simulate_request(body, max_samples=max_samples).model_dump_json().encode()


def poles_json(body: PolesIn) -> bytes:
    """``POST /poles``'s response body: reduced poles and full-loop eigenvalues per inertia.

    Raises
    ------
    numpy.linalg.LinAlgError
        When the loop cannot be analysed.
    """
    sweep = engine.stability_sweep(
        body.structure,
        body.gains,
        t2_scales=tuple(body.t2_scales or engine.SWEEP_SCALES),
        observer=engine.Observer(**body.observer.model_dump()),
        Ts=body.Ts,
        delay=body.delay,
        ideal_feedback=body.ideal_feedback,
    )
    reduced, full = sweep.reduced, sweep.full_loop
    out = PolesOut(
        structure=body.structure,
        gains=body.gains,
        t2_scales=sweep.t2_scales,
        reduced={
            "poles": reduced.poles,
            "stable": reduced.stable,
            "min_damping": _finite_or_none(reduced.min_damping),
        },
        full_loop={
            "eigenvalues": full.eigenvalues,
            "max_abs_eigenvalue": _finite_or_none(full.max_abs_eigenvalue),
            "stable": full.stable,
            "min_damping": _finite_or_none(full.min_damping),
        },
        stable=sweep.stable,
        min_damping=_finite_or_none([sweep.min_damping])[0],
    )
    return out.model_dump_json().encode()


def observer_tradeoff_json(omegas: list[float], xi: float, noise_sigma: float, seed: int) -> bytes:
    """``GET /observer-tradeoff``'s response body (Fig. 6d)."""
    rows = engine.observer_tradeoff(
        np.asarray(omegas), rng=np.random.default_rng(seed), xi=xi, noise_sigma=noise_sigma
    )
    out = ObserverTradeoffOut(
        xi=xi,
        noise_sigma=noise_sigma,
        seed=seed,
        points=[
            ObserverPoint(
                omega=row["omega"],
                settling_time=row["settling_time"],
                rms_error=_finite_or_none([row["rms_error"]])[0],
            )
            for row in rows
        ],
    )
    return out.model_dump_json().encode()


def robustness_json(
    problem: dict[str, Any],
    gains: dict[str, float],
    inertia: list[float],
    tc: list[float] | None,
) -> bytes:
    """``POST /robustness``'s response body: the engine's map, as ``drivetune robustness``."""
    from drivetune.engine.robustness import robustness_map

    checked = engine.Problem.from_dict(problem)
    x = engine.gains_vector(checked.structure, gains)
    mapped = robustness_map(checked, x, inertia, tc)
    out = RobustnessOut(
        structure=checked.structure,
        gains={name: float(value) for name, value in gains.items()},
        **mapped.to_dict(),
    )
    return out.model_dump_json().encode()


WARM_UP_GAINS = {
    1: {"kp": 10.0, "ki": 60.0, "k1": 0.0, "k4": 0.0},
    3: {"kp": 10.0, "ki": 60.0, "k1": 0.0, "k7": 0.0, "td": 0.01},
}


def warm_up() -> None:
    """Load every compiled kernel the analyses use (from numba's cache) with tiny inputs."""
    loops: tuple[tuple[int, DelayKind], ...] = ((1, "lag"), (3, "lag"), (3, "transport"))
    for structure, delay in loops:
        gains = WARM_UP_GAINS[structure]
        engine.stability_sweep(structure, gains, t2_scales=(1.0,), delay=delay)
        scenario = engine.Scenario(horizon=0.02, load_time=0.01)
        engine.simulate(structure, gains, scenario=scenario, options=engine.LoopOptions(delay))
    # the bench kernel (MODEL.md section 13), linear and with Coulomb friction
    bench = engine.Scenario(
        horizon=0.02, load_time=0.01, encoder_pulses=1000, rated_speed=100.0, delay_samples=1
    )
    for plant in (engine.Plant(Dc=0.01, Ti=1e-3), engine.Plant(c1=0.01)):
        engine.simulate(1, WARM_UP_GAINS[1], plant=plant, scenario=bench)
    short = {"structure": 1, "scenario": {"horizon": 0.02, "load_time": 0.01}}
    robustness_json(short, WARM_UP_GAINS[1], [1.0], [1.0])
    rng = np.random.default_rng(0)
    engine.observer_tradeoff(np.array([90.0]), rng=rng, horizon=0.02, transient=0.01)
