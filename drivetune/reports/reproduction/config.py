"""What a reproduction run computes: runs, budget, seed, the figure noise and the sensitivity."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from drivetune.reports.repeatability.study import DEFAULT_BUDGET, DEFAULT_RUNS

#: The optimisers of the repeatability claim (BiOA against the paper's PSO and GWO).
OPTIMIZERS: tuple[str, ...] = ("bioa", "pso", "gwo")
#: The observer bandwidths of the Fig. 6 sweep (s⁻¹), around the paper's 90.
OBSERVER_OMEGAS: tuple[float, ...] = (30.0, 45.0, 60.0, 75.0, 90.0, 120.0, 150.0, 200.0, 300.0)
#: σ of the measurement noise of Figs. 10-13 (p.u. on ω1; the paper gives no value).
FIGURE_NOISE = 0.002


@dataclass(frozen=True)
class ReproductionConfig:
    """The parameters of one reproduction.

    Attributes
    ----------
    runs
        Independent runs of the tuned study and of each optimiser in the repeatability claim
        (the paper's 12 by default).
    budget
        Objective evaluations per run. The default, 4000, is where BiOA, PSO and DE converge
        (bench/results/repeatability.md).
    seed
        Root seed of every study.
    sensitivity_runs
        Runs per structure and scenario variant of the sensitivity section (best of them is the
        variant's optimum).
    noise_sigma
        σ of the figure scenarios' measurement noise (p.u.).
    quick_sensitivity
        Only the three reference-step variants (CI's reduced report).
    """

    runs: int = DEFAULT_RUNS
    budget: int = DEFAULT_BUDGET
    seed: int = 0
    sensitivity_runs: int = 3
    noise_sigma: float = FIGURE_NOISE
    quick_sensitivity: bool = False

    def __post_init__(self) -> None:
        for name, minimum in (("runs", 2), ("budget", 10), ("sensitivity_runs", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: must be a non-negative integer, got {self.seed!r}")
        if not 0.0 <= self.noise_sigma <= 0.1:
            raise ValueError(f"noise_sigma: must lie in [0, 0.1], got {self.noise_sigma!r}")

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-safe form."""
        return asdict(self)
