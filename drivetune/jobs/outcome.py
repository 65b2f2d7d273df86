"""What one finished run produces: the record the runner returns and the queue stores."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the engine's types only: this module is read without loading the kernels
    from drivetune.engine.metrics import Metrics
    from drivetune.engine.stability import StabilitySweep

HistoryRow = tuple[int, int, float]
"""``(iteration, nfev, best_f)``: best-so-far fitness after an iteration."""


@dataclass(frozen=True)
class RunMetrics:
    """A run's metrics (MODEL.md §8) at each inertia label and, with limits, its limit values.

    Attributes
    ----------
    by_inertia
        The engine's :data:`~drivetune.engine.metrics.Metrics` at T2n, 3·T2n and 5·T2n, keyed
        by label (:data:`drivetune.engine.evaluation.METRIC_INERTIAS`); empty when the run's
        gains were not evaluated.
    limits
        The problem's limits at the gains (each limit's worst value, bound and margin, the
        normalised ``violation`` and ``feasible`` 1.0/0.0); None without limits.
    """

    by_inertia: Mapping[str, Metrics] = field(default_factory=dict)
    limits: Metrics | None = None

    @property
    def feasible(self) -> bool:
        """Whether the gains meet the problem's limits (True without limits)."""
        return self.limits is None or self.limits.get("feasible", 1.0) != 0.0

    def to_dict(self) -> dict[str, Any]:
        """The stored form: ``{label: metrics, ...}`` plus ``"limits"`` with limits."""
        out: dict[str, Any] = {label: dict(m) for label, m in self.by_inertia.items()}
        if self.limits is not None:
            out["limits"] = dict(self.limits)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> RunMetrics:
        """Read the stored form back (None or ``{}``: a run that was not evaluated)."""
        data = data or {}
        limits = data.get("limits")
        return cls(
            by_inertia={k: dict(v) for k, v in data.items() if k != "limits"},
            limits=None if limits is None else dict(limits),
        )


@dataclass(frozen=True)
class RunOutcome:
    """The result of one optimiser run with its evaluation.

    Attributes
    ----------
    index, seed
        Run index in the study and the stored integer of its seed.
    gains
        Best gains by name (the paper's symbols: kp, ki, k1, k4, k7, td).
    J
        Objective value (eq. 23) of the best gains.
    nfev, nit
        Objective evaluations and optimiser iterations used.
    history
        Best-so-far fitness per iteration.
    stable
        Whether the best gains give a stable loop over the inertia sweep.
    metrics
        Metrics at T2n, 3·T2n, 5·T2n (MODEL.md §8) and the limits' values.
    stability
        The stability sweep (MODEL.md §10); None when the gains were not evaluated.
    message, config
        The optimiser's stop message and resolved configuration.
    front
        Several objectives (issue 22): the run's non-dominated set, ``[{"gains": {...},
        "objectives": {"J": ..., ...}}, ...]`` in the user's sense (a damping maximised);
        ``gains`` is then its recommended point, ``J`` that point's first objective and the
        history's value the negated hypervolume. None for one objective.
    hypervolume
        Several objectives: the front's hypervolume against the problem's reference point.
    """

    index: int
    seed: int
    gains: dict[str, float]
    J: float
    nfev: int
    nit: int
    history: tuple[HistoryRow, ...]
    stable: bool | None = None
    metrics: RunMetrics = field(default_factory=RunMetrics)
    stability: StabilitySweep | None = None
    message: str = ""
    config: dict[str, Any] = field(default_factory=dict)
    front: list[dict[str, Any]] | None = None
    hypervolume: float | None = None

    @property
    def stored_stability(self) -> dict[str, Any]:
        """The stability sweep as stored with the run (``{}`` when not evaluated)."""
        return {} if self.stability is None else self.stability.to_dict()

    def to_json_dict(self) -> dict[str, Any]:
        """Return the outcome as a JSON-safe dict."""
        return {
            "index": self.index,
            "seed": self.seed,
            "gains": dict(self.gains),
            "J": self.J,
            "nfev": self.nfev,
            "nit": self.nit,
            "stable": self.stable,
            "history": [list(row) for row in self.history],
            "metrics": self.metrics.to_dict(),
            "stability": self.stored_stability,
            "message": self.message,
            "config": self.config,
            **(
                {} if self.front is None else {"front": self.front, "hypervolume": self.hypervolume}
            ),
        }
