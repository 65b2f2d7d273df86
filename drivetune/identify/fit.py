"""Output-error identification of the twin with ``scipy.optimize.least_squares``.

The residuals are the differences between the twin's open-loop speeds (driven by the recorded
torque, :func:`~drivetune.identify.twin.open_loop_response`) and the measured ``w1``, ``w2`` of
every experiment, stacked. The time constants are fitted in logarithms (positive, and their
relative errors are what is comparable); a computation delay, an integer, is chosen by trying
each candidate and keeping the smallest cost. Each estimate carries a standard error from the
Jacobian at the optimum, ``cov = s²·(JᵀJ)⁻¹`` with ``s² = RSS/(m − p)`` (white residuals
assumed; encoder quantisation and model error make it optimistic).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from drivetune.identify.errors import IdentificationError
from drivetune.identify.traces import Traces
from drivetune.identify.twin import FITTABLE, TwinParameters, open_loop_response

#: A fitted time constant stays within this factor of its starting value.
SEARCH_FACTOR = 10.0
#: Where a fitted current-loop lag starts when the initial twin has none (s).
LAG_START = 1e-3


@dataclass(frozen=True)
class Estimate:
    """A fitted value and its standard error (same unit)."""

    value: float
    std_error: float

    @property
    def interval95(self) -> tuple[float, float]:
        """The value ± 1.96 standard errors."""
        return (self.value - 1.96 * self.std_error, self.value + 1.96 * self.std_error)

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std_error": self.std_error}


@dataclass(frozen=True)
class Identification:
    """The fitted twin, each fitted parameter's estimate, and how well it fits."""

    twin: TwinParameters
    estimates: dict[str, Estimate]
    residual_rms: float
    samples: int
    cost_by_delay: dict[int, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "twin": self.twin.to_dict(),
            "estimates": {name: e.to_dict() for name, e in self.estimates.items()},
            "residual_rms": self.residual_rms,
            "samples": self.samples,
            "cost_by_delay": {str(d): c for d, c in self.cost_by_delay.items()},
        }


def identify(
    experiments: Sequence[Traces],
    *,
    initial: TwinParameters,
    fit: Sequence[str] = ("T1", "T2", "Tc"),
    delays: Sequence[int] = (0,),
) -> Identification:
    """Fit the parameters named in ``fit`` (of T1, T2, Tc, Ti) to ``experiments``.

    Parameters
    ----------
    experiments
        One or more recordings, each from rest.
    initial
        The twin to start from (the study's model); parameters not fitted keep its values.
    fit
        Which parameters to fit.
    delays
        Candidate computation delays (samples); the best-fitting one is kept.
    """
    if not experiments:
        raise IdentificationError("experiments: at least one recording is needed")
    unknown = [name for name in fit if name not in FITTABLE]
    if unknown or not fit:
        raise IdentificationError(f"fit: choose from {FITTABLE}, got {list(fit)!r}")
    if not delays or any(not isinstance(d, int) or d < 0 for d in delays):
        raise IdentificationError(f"delays: must be non-negative integers, got {list(delays)!r}")
    names = tuple(fit)
    start = np.log(
        [getattr(initial, n) if not (n == "Ti" and initial.Ti == 0.0) else LAG_START for n in names]
    )
    lower = start - math.log(SEARCH_FACTOR)
    upper = start + math.log(SEARCH_FACTOR)

    best: tuple[float, Any, TwinParameters] | None = None
    cost_by_delay: dict[int, float] = {}
    for delay in delays:
        base = initial.with_values(delay_samples=delay)

        def residuals(theta: np.ndarray, base: TwinParameters = base) -> np.ndarray:
            twin = base.with_values(**dict(zip(names, np.exp(theta).tolist(), strict=True)))
            return _residuals(twin, experiments)

        solution = least_squares(
            residuals, start, bounds=(lower, upper), x_scale="jac", xtol=1e-12, ftol=1e-12
        )
        cost_by_delay[delay] = float(solution.cost)
        if best is None or solution.cost < best[0]:
            twin = base.with_values(**dict(zip(names, np.exp(solution.x).tolist(), strict=True)))
            best = (float(solution.cost), solution, twin)
    assert best is not None
    cost, solution, twin = best
    m, p = solution.fun.size, len(names)
    variance = 2.0 * cost / max(m - p, 1)
    jacobian = np.asarray(solution.jac)
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    estimates = {
        name: Estimate(
            value=getattr(twin, name),
            std_error=getattr(twin, name) * math.sqrt(max(float(covariance[i, i]), 0.0)),
        )
        for i, name in enumerate(names)
    }
    return Identification(
        twin=twin,
        estimates=estimates,
        residual_rms=math.sqrt(2.0 * cost / m),
        samples=sum(e.steps for e in experiments),
        cost_by_delay=cost_by_delay,
    )


def _residuals(twin: TwinParameters, experiments: Sequence[Traces]) -> np.ndarray:
    parts = []
    for e in experiments:
        w1, w2 = open_loop_response(twin, e.me, e.load_torque(), e.Ts)
        parts += [w1 - e.w1, w2 - e.w2]
    return np.concatenate(parts)
