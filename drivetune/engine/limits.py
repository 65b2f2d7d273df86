"""Limits the gains must respect, each evaluated over every scenario of a problem.

``"limits": {"torque_peak", "shaft_torque_peak", "overshoot", "settling_time",
"time_at_torque_limit", "min_damping"}`` (any subset): the peak |me| and the peak |ms| (p.u.),
the overshoot of ω2 over the reference step (%), its 2 % settling time before the load step (s),
the time with the torque at its limit (s) — each an upper bound on its worst scenario — and the
minimum damping ratio of the sampled closed loop's eigenvalues with the observer (a lower bound,
MODEL.md section 10; the linear loop of eq. (1) at each scenario's inertia and Tc). The
definitions are those of :func:`drivetune.engine.metrics.response_metrics`; a response that has
not settled before the load step counts the whole window as its settling time.

A candidate's *violation* is the sum over its limits of ``max(0, −margin)/scale`` (``scale`` the
limit's magnitude, 1 for a zero limit): 0 when it is feasible. Optimisers rank by Deb's rules
(``drivetune.optimizers.driver``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.engine import kernels
from drivetune.engine.errors import EngineError
from drivetune.engine.linear import BASE_STATES, fill_loop_matrix
from drivetune.engine.parameters import check_finite
from drivetune.engine.stability import damping_ratios_discrete

#: Every limit, in canonical order, with its kind: "max" (value ≤ limit) or "min" (≥).
LIMIT_KINDS: dict[str, str] = {
    "torque_peak": "max",
    "shaft_torque_peak": "max",
    "overshoot": "max",
    "settling_time": "max",
    "time_at_torque_limit": "max",
    "min_damping": "min",
}
LIMIT_UNITS: dict[str, str] = {
    "torque_peak": "p.u.",
    "shaft_torque_peak": "p.u.",
    "overshoot": "%",
    "settling_time": "s",
    "time_at_torque_limit": "s",
    "min_damping": "",
}
_RANGES: dict[str, tuple[float, float]] = {
    "torque_peak": (0.0, 100.0),
    "shaft_torque_peak": (0.0, 100.0),
    "overshoot": (0.0, 1e4),
    "settling_time": (0.0, 1e3),
    "time_at_torque_limit": (0.0, 1e3),
    "min_damping": (-1.0, 1.0),
}


@dataclass(frozen=True)
class Limits:
    """The limits of a problem: ``(name, bound)`` pairs in :data:`LIMIT_KINDS` order."""

    bounds: tuple[tuple[str, float], ...]

    @classmethod
    def from_dict(cls, data: Any) -> Limits:
        """Validate ``problem.limits``; errors name the field (``limits.overshoot``)."""
        if not isinstance(data, dict) or not data:
            raise EngineError("limits", f"must be a non-empty object of {list(LIMIT_KINDS)}")
        unknown = sorted(set(data) - set(LIMIT_KINDS))
        if unknown:
            raise EngineError(f"limits.{unknown[0]}", f"unknown limit (known: {list(LIMIT_KINDS)})")
        bounds = []
        for name in LIMIT_KINDS:
            if name in data:
                value = check_finite(f"limits.{name}", data[name])
                low, high = _RANGES[name]
                if not low <= value <= high:
                    raise EngineError(
                        f"limits.{name}", f"must lie in [{low:g}, {high:g}], got {data[name]!r}"
                    )
                bounds.append((name, value))
        return cls(tuple(bounds))

    def to_dict(self) -> dict[str, float]:
        return dict(self.bounds)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.bounds)


@dataclass(frozen=True)
class LimitValues:
    """Each limit's worst value over the scenarios, its margin, and the total violation.

    ``values`` and ``margins`` map a limit's name to an ``(n,)`` array (margin ≥ 0: met).
    """

    values: dict[str, np.ndarray]
    margins: dict[str, np.ndarray]
    violation: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        result: np.ndarray = self.violation == 0.0
        return result

    def of(self, limits: Limits, index: int) -> dict[str, float]:
        """One candidate's entry as a flat mapping: ``name``, ``name_limit``, ``name_margin``
        per limit, ``violation`` and ``feasible`` (1.0 or 0.0) — what a run stores."""
        row: dict[str, float] = {}
        for name, bound in limits.bounds:
            row[name] = float(self.values[name][index])
            row[f"{name}_limit"] = bound
            row[f"{name}_margin"] = float(self.margins[name][index])
        row["violation"] = float(self.violation[index])
        row["feasible"] = 1.0 if self.violation[index] == 0.0 else 0.0
        return row


def limit_margin(name: str, bound: float, value: np.ndarray) -> np.ndarray:
    """How far ``value`` is inside limit ``name`` at ``bound`` (≥ 0 met; −inf where not finite)."""
    margin = bound - value if LIMIT_KINDS[name] == "max" else value - bound
    result: np.ndarray = np.where(np.isfinite(margin), margin, -np.inf)
    return result


def lane_min_damping(
    ctrl: np.ndarray,
    delay_steps: np.ndarray,
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    *,
    Ts: float,
    T1: float,
    Tc: float,
    transport: bool,
) -> np.ndarray:
    """``(M, n)``: the minimum damping ratio of each candidate's sampled loop in each lane.

    The complete linear loop of MODEL.md section 10 (plant, observer, torque integrator, F(s);
    :func:`drivetune.engine.linear.fill_loop_matrix`) with each lane's plant matrices, its
    eigenvalues, and :func:`drivetune.engine.stability.damping_ratios_discrete`.
    """
    phi, gam, inv_t2, obs_a, obs_b = matrices
    M, n = phi.shape[0], ctrl.shape[1]
    result = np.empty((M, n))
    for i in range(n):
        d = int(delay_steps[i]) if transport else -1
        size = BASE_STATES + max(d, 0)
        loops = np.zeros((M, size, size + 2))
        scratch = np.zeros((5, size + 2))
        for m in range(M):
            fill_loop_matrix(
                *ctrl[:, i], d, phi[m], gam[m], obs_a, obs_b, Ts, T1, Tc, inv_t2[m], False,
                loops[m], scratch,
            )  # fmt: skip
        eigenvalues = np.linalg.eigvals(loops[:, :, :size])
        for m in range(M):
            result[m, i] = damping_ratios_discrete(eigenvalues[m], Ts).min()
    return result


def limit_values(
    limits: Limits,
    stats: np.ndarray,
    Ts: float,
    wref: float,
    min_damping: np.ndarray | None,
) -> LimitValues:
    """Evaluate ``limits`` from the kernel's per-lane statistics ``(5, M, n)``.

    ``min_damping`` is the ``(M, n)`` minimum damping ratio per lane (when that limit is set).
    """
    worst: dict[str, np.ndarray] = {
        "torque_peak": stats[kernels.STAT_TORQUE].max(axis=0),
        "shaft_torque_peak": stats[kernels.STAT_SHAFT].max(axis=0),
        "time_at_torque_limit": stats[kernels.STAT_AT_LIMIT].max(axis=0) * Ts,
        "settling_time": stats[kernels.STAT_SETTLED].max(axis=0) * Ts,
    }
    if wref != 0.0:
        overshoot = np.maximum(0.0, (stats[kernels.STAT_MAX_W2] - wref) / abs(wref)) * 100.0
        worst["overshoot"] = overshoot.max(axis=0)
    else:
        worst["overshoot"] = np.zeros(stats.shape[2])
    if min_damping is not None:
        worst["min_damping"] = min_damping.min(axis=0)
    values, margins = {}, {}
    for name, bound in limits.bounds:
        value = worst[name]
        margin = limit_margin(name, bound, value)
        values[name] = value
        margins[name] = margin
    return LimitValues(values, margins, total_violation(limits, margins))


def total_violation(limits: Limits, margins: dict[str, np.ndarray]) -> np.ndarray:
    """``(n,)``: the sum over ``limits`` of ``max(0, −margin)/scale`` (module docstring).

    ``margins`` may hold more limits than ``limits`` (only those of ``limits`` count).
    """
    violation: np.ndarray = np.zeros(next(iter(margins.values())).shape)
    for name, bound in limits.bounds:
        margin = margins[name]
        scale = abs(bound) if bound != 0.0 else 1.0
        violation = violation + np.where(margin < 0.0, np.minimum(-margin, 1e12) / scale, 0.0)
    return violation
