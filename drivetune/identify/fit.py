"""Output-error identification of the twin with ``scipy.optimize.least_squares``.

The residuals are the differences between the twin's open-loop speeds (driven by the recorded
torque, :func:`~drivetune.identify.twin.open_loop_response`) and the measured ``w1``, ``w2`` of
every experiment, stacked. The time constants are fitted in logarithms (positive, and their
relative errors are what is comparable), the damping and friction coefficients as they are
(non-negative); a computation delay, an integer, is chosen by trying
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
from drivetune.identify.twin import (
    COEFFICIENTS,
    FITTABLE,
    TIME_CONSTANTS,
    TwinParameters,
    open_loop_response,
)

#: A fitted time constant stays within this factor of its starting value.
SEARCH_FACTOR = 10.0
#: Where a fitted current-loop lag starts when the initial twin has none (s).
LAG_START = 1e-3
#: The largest damping or friction coefficient a fit considers (p.u.).
COEFFICIENT_MAX = {"Dc": 10.0, "b1": 1.0, "b2": 1.0, "c1": 1.0, "c2": 1.0}
#: Where a coefficient the initial twin lacks starts, as a fraction of its maximum.
COEFFICIENT_START = 1e-3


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
    around: TwinParameters | None = None,
) -> Identification:
    """Fit the parameters named in ``fit`` (of :data:`~drivetune.identify.twin.FITTABLE`) to
    ``experiments``.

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
    around
        The twin whose time constants centre the search box (default ``initial``).
    """
    if not experiments:
        raise IdentificationError("experiments", "at least one recording is needed")
    unknown = [name for name in fit if name not in FITTABLE]
    if unknown or not fit:
        raise IdentificationError("fit", f"choose from {FITTABLE}, got {list(fit)!r}")
    if not delays or any(not isinstance(d, int) or d < 0 for d in delays):
        raise IdentificationError("delays", f"must be non-negative integers, got {list(delays)!r}")
    names = tuple(fit)
    transform = _Transform(names, initial, around or initial)

    best: tuple[float, Any, TwinParameters] | None = None
    cost_by_delay: dict[int, float] = {}
    for delay in delays:
        base = initial.with_values(delay_samples=delay)

        def residuals(theta: np.ndarray, base: TwinParameters = base) -> np.ndarray:
            return _residuals(base.with_values(**transform.values(theta)), experiments)

        solution = least_squares(
            residuals,
            transform.start,
            bounds=(transform.lower, transform.upper),
            x_scale="jac",
            xtol=1e-12,
            ftol=1e-12,
        )
        cost_by_delay[delay] = float(solution.cost)
        if best is None or solution.cost < best[0]:
            twin = base.with_values(**transform.values(solution.x))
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
            std_error=transform.scale(name, getattr(twin, name))
            * math.sqrt(max(float(covariance[i, i]), 0.0)),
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


def _log_start(name: str, value: float) -> float:
    return math.log(LAG_START if name == "Ti" and value == 0.0 else value)


class _Transform:
    """The fitted vector θ: ``log`` of each time constant (within :data:`SEARCH_FACTOR` of its
    value in ``around``), each damping or friction coefficient as it is (in
    ``[0, COEFFICIENT_MAX[name]]``)."""

    def __init__(
        self, names: tuple[str, ...], initial: TwinParameters, around: TwinParameters
    ) -> None:
        self.names = names
        start, lower, upper = [], [], []
        for name in names:
            value = getattr(initial, name)
            if name in TIME_CONSTANTS:
                centre = _log_start(name, getattr(around, name))
                lower.append(centre - math.log(SEARCH_FACTOR))
                upper.append(centre + math.log(SEARCH_FACTOR))
                start.append(min(max(_log_start(name, value), lower[-1]), upper[-1]))
            else:
                high = COEFFICIENT_MAX[name]
                start.append(min(max(value, COEFFICIENT_START * high), high))
                lower.append(0.0)
                upper.append(high)
        self.start, self.lower, self.upper = np.array(start), np.array(lower), np.array(upper)

    def values(self, theta: np.ndarray) -> dict[str, float]:
        return {
            name: float(math.exp(v) if name in TIME_CONSTANTS else v)
            for name, v in zip(self.names, theta.tolist(), strict=True)
        }

    @staticmethod
    def scale(name: str, value: float) -> float:
        """d(value)/dθ: the value for a logarithm, 1 for a coefficient."""
        return value if name in TIME_CONSTANTS else 1.0


def _residuals(twin: TwinParameters, experiments: Sequence[Traces]) -> np.ndarray:
    parts = []
    for e in experiments:
        w1, w2 = open_loop_response(twin, e.me, e.load_torque(), e.Ts)
        parts += [w1 - e.w1, w2 - e.w2]
    return np.concatenate(parts)


#: A fitted damping or friction coefficient is kept when it is at least this many standard
#: errors from zero (:func:`identify_effects`).
SIGNIFICANCE = 2.0


def identify_effects(
    experiments: Sequence[Traces],
    *,
    initial: TwinParameters,
    fit: Sequence[str] = FITTABLE,
    delays: Sequence[int] = (0,),
    significance: float = SIGNIFICANCE,
) -> Identification:
    """Fit every effect in ``fit``, then drop the damping and friction coefficients the traces
    cannot tell from zero, one at a time (backward elimination); a current-loop lag at the floor
    of its search box (which a logarithm cannot take to zero) is dropped first.

    All nine effects of the engine fitted at once from one step trade off against each other
    (viscous and Coulomb friction, shaft damping and the lag are nearly collinear there), which
    costs the time constants their accuracy. So after the full fit the coefficient with the
    smallest ratio value / standard error is set to zero and the rest refitted, while that ratio
    is below ``significance``; the delay is the full fit's during the elimination and chosen
    again among ``delays`` at the end. The result's estimates are those of the last fit.
    """
    names = list(fit)
    result = identify(experiments, initial=initial, fit=names, delays=delays)
    lag_floor = math.exp(_log_start("Ti", initial.Ti)) / SEARCH_FACTOR
    reduced = False
    while True:
        ratios = {
            name: result.estimates[name].value / result.estimates[name].std_error
            if result.estimates[name].std_error > 0
            else math.inf
            for name in names
            if name in COEFFICIENTS
        }
        if "Ti" in names and result.twin.Ti <= lag_floor * (1.0 + 1e-6):
            ratios["Ti"] = 0.0  # the lag at the floor of its box: the bench has none
        if not ratios or min(ratios.values()) >= significance:
            break
        weakest = min(ratios, key=ratios.__getitem__)
        names.remove(weakest)
        start = result.twin.with_values(**{weakest: 0.0})
        result = identify(
            experiments,
            initial=start,
            fit=names,
            delays=(result.twin.delay_samples,),
            around=initial,
        )
        reduced = True
    if reduced and len(delays) > 1:
        result = identify(
            experiments, initial=result.twin, fit=names, delays=delays, around=initial
        )
    return result
