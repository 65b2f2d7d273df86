"""The observer's speed/noise trade-off over its bandwidth ωo (Fig. 6d; MODEL.md section 10).

For each ωo at ξo = ``xi`` the observer alone (as discretised for the controller) is driven by
two experiments on the motor side of eq. (1), with ``me = 0``:

* **settling**: the shaft torque steps from 0 to 1 p.u. at t = 0, so ``w1 = −t/T1``; the settling
  time is when ``|m̂s − ms|`` enters and stays inside 2 % of the step;
* **noise**: ``ms = 0`` and ``w1 = 1`` p.u. measured with Gaussian noise of σ = ``noise_sigma``
  (2 % by default, from the passed generator); the steady-state RMS error of ``m̂s`` is taken
  after the first ``transient`` seconds.
"""

from __future__ import annotations

from typing import TypedDict

import numpy as np

from drivetune.engine.discretize import discrete_observer
from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import (
    Observer,
    ObserverDiscretisation,
    Plant,
    check_finite,
    check_range,
    sample_count,
)


class TradeoffPoint(TypedDict):
    """One bandwidth of the trade-off (JSON-safe): ``settling_time`` is None if it never settles."""

    omega: float
    settling_time: float | None
    rms_error: float


_MS_HAT = np.array([[0.0, 1.0, 0.0, 0.0]])


def _estimate(
    A: np.ndarray, B: np.ndarray, Ts: float, me: np.ndarray, w1: np.ndarray
) -> np.ndarray:
    from scipy.signal import dlsim  # imported here: scipy.signal costs ~1 s at start-up

    _, estimate, _ = dlsim((A, B, _MS_HAT, np.zeros((1, 2)), Ts), np.column_stack([me, w1]))
    return np.asarray(estimate[:, 0])


def observer_tradeoff(
    omegas: np.ndarray,
    *,
    rng: np.random.Generator,
    xi: float = 1.0,
    plant: Plant | None = None,
    Ts: float = 0.5e-3,
    horizon: float = 1.0,
    transient: float = 0.5,
    noise_sigma: float = 0.02,
    discretisation: ObserverDiscretisation = "zoh",
) -> list[TradeoffPoint]:
    """Settling time and steady-state RMS error of m̂s for each observer bandwidth in ``omegas``."""
    plant = plant or Plant()
    omegas = np.asarray(omegas, dtype=np.float64)
    if omegas.ndim != 1 or omegas.size == 0:
        raise EngineError("omegas", "need at least one observer bandwidth")
    noise_sigma = check_range("scenario.noise_sigma", noise_sigma)
    horizon = check_finite("horizon", horizon, positive=True)
    transient = check_finite("transient", transient, nonneg=True)
    if transient >= horizon:
        raise EngineError("transient", "must be shorter than the horizon")
    N = sample_count(horizon, Ts)
    t = np.arange(N) * Ts
    zeros = np.zeros(N)
    noise = rng.normal(0.0, noise_sigma, size=(omegas.size, N))
    steady = t >= transient
    rows: list[TradeoffPoint] = []
    for index, omega in enumerate(omegas):
        A, B = discrete_observer(
            plant.T1, Observer(xi=xi, omega=float(omega), discretisation=discretisation), Ts
        )
        error = _estimate(A, B, Ts, zeros, -t / plant.T1) - 1.0
        outside = np.flatnonzero(np.abs(error) > 0.02)
        settling = (
            None
            if outside.size and outside[-1] == N - 1
            else float(t[outside[-1] + 1] if outside.size else 0.0)
        )
        noisy = _estimate(A, B, Ts, zeros, 1.0 + noise[index])
        rows.append(
            {
                "omega": float(omega),
                "settling_time": settling,
                "rms_error": float(np.sqrt(np.mean(noisy[steady] ** 2))),
            }
        )
    return rows
