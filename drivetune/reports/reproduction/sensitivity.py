"""Scenario sensitivity: which unstated choice of the paper's problem moves the optimum to Table 1.

The paper does not state its scoring scenario. Each :class:`Variant` changes one choice of
drivetune's default problem (MODEL.md §5-6): the reference step, the time of the load step, the
robust inertia of eq. (23), the horizon, the observer bandwidth, the measurement noise. For each
variant and structure drivetune finds the optimum (BiOA through the jobs runner, the best of
``sensitivity_runs`` runs) and scores Table 1's 12 runs under the same problem: the *gap* of a run
is ``(J_run − J_optimum) / J_optimum``. A variant whose gaps are near zero is a reading of the
paper that its Table 1 fits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.engine import Problem, gains_vector
from drivetune.engine.paper import SELECTED_RUN, TABLE1
from drivetune.jobs.outcome import RunOutcome
from drivetune.reports.reproduction.config import ReproductionConfig
from drivetune.reports.reproduction.measurements import STRUCTURES

Tick = Callable[[str], None]


@dataclass(frozen=True)
class Variant:
    """One reading of the paper's problem: a label, the axis it varies and the problem overrides."""

    label: str
    axis: str
    overrides: dict[str, Any]


VARIANTS: tuple[Variant, ...] = (
    Variant("default (1 p.u. step, load at 1 s, 3.6·T2n, 2 s, ωo 90, no noise)", "baseline", {}),
    Variant("reference step 0.25 p.u.", "reference step", {"scenario": {"wref": 0.25}}),
    Variant("reference step 0.5 p.u.", "reference step", {"scenario": {"wref": 0.5}}),
    Variant("load step at 0.5 s", "load-step time", {"scenario": {"load_time": 0.5}}),
    Variant("load step at 1.5 s", "load-step time", {"scenario": {"load_time": 1.5}}),
    Variant("robust inertia 2·T2n", "robust inertia", {"inertia": [1.0, 2.0]}),
    Variant("robust inertia 3·T2n", "robust inertia", {"inertia": [1.0, 3.0]}),
    Variant("robust inertia 5·T2n", "robust inertia", {"inertia": [1.0, 5.0]}),
    Variant("horizon 1.5 s", "horizon", {"scenario": {"horizon": 1.5}}),
    Variant("horizon 3 s", "horizon", {"scenario": {"horizon": 3.0}}),
    Variant("observer ωo 60 s⁻¹", "observer bandwidth", {"observer": {"omega": 60.0}}),
    Variant("observer ωo 150 s⁻¹", "observer bandwidth", {"observer": {"omega": 150.0}}),
    Variant("noise σ 0.002 p.u.", "noise", {"scenario": {"noise_sigma": 0.002}}),
)
#: The reduced set of CI's quick report: the reference steps the paper's figures use.
QUICK_VARIANTS: tuple[Variant, ...] = VARIANTS[:3]


def variants(config: ReproductionConfig) -> tuple[Variant, ...]:
    """The variants a configuration studies."""
    return QUICK_VARIANTS if config.quick_sensitivity else VARIANTS


def units(config: ReproductionConfig) -> int:
    """Progress units of :func:`sensitivity` (one per optimiser run)."""
    return len(variants(config)) * len(STRUCTURES) * config.sensitivity_runs


@dataclass(frozen=True)
class SensitivityRow:
    """One variant × structure: its optimum and the gaps of Table 1's runs to it."""

    variant: Variant
    structure: int
    #: J and gains of the best of the variant's runs.
    optimum_J: float
    optimum_gains: dict[str, float]
    #: J of Table 1's runs under the variant's problem, in run order.
    table1_J: tuple[float, ...]
    #: (J_run − best) / best per run, best the lower of the optimum and Table 1's best.
    gaps: tuple[float, ...]

    @property
    def gap_median(self) -> float:
        return float(np.median(self.gaps))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"variant", "axis", "overrides", "structure", "optimum": {"J",
        "gains"}, "table1_J", "gaps", "gap_run5", "gap_best", "gap_median"}``."""
        return {
            "variant": self.variant.label,
            "axis": self.variant.axis,
            "overrides": self.variant.overrides,
            "structure": self.structure,
            "optimum": {"J": self.optimum_J, "gains": dict(self.optimum_gains)},
            "table1_J": list(self.table1_J),
            "gaps": list(self.gaps),
            "gap_run5": self.gaps[SELECTED_RUN - 1],
            "gap_best": min(self.gaps),
            "gap_median": self.gap_median,
        }


def _optimum(
    config: ReproductionConfig, problem: dict[str, Any], tick: Tick, label: str
) -> RunOutcome:
    from drivetune.jobs.runner import execute_run, run_study_in_process

    def execute(spec: Any, index: int, callback: Any) -> Any:
        outcome = execute_run(spec, index, callback)
        tick(label)
        return outcome

    spec = {
        "problem": problem,
        "optimizer": {"name": "bioa"},
        "budget": {"max_evals": config.budget},
        "runs": config.sensitivity_runs,
        "seed": config.seed,
    }
    result = run_study_in_process(spec, execute=execute)
    return min(result.runs, key=lambda o: (o.J, o.index))


def sensitivity(config: ReproductionConfig, tick: Tick) -> list[SensitivityRow]:
    """Each variant × structure: its optimum and the gaps of Table 1's runs to it."""
    rows = []
    for variant in variants(config):
        for structure in STRUCTURES:
            problem = {"structure": structure, **variant.overrides}
            optimum = _optimum(config, problem, tick, f"S{structure} {variant.label}")
            X = np.array([gains_vector(structure, g) for g in TABLE1[structure]])
            J = Problem.from_dict(problem).evaluate(X).J
            best = min(optimum.J, float(J.min()))
            gaps = (J - best) / best
            rows.append(
                SensitivityRow(
                    variant=variant,
                    structure=structure,
                    optimum_J=optimum.J,
                    optimum_gains=dict(optimum.gains),
                    table1_J=tuple(float(v) for v in J),
                    gaps=tuple(float(g) for g in gaps),
                )
            )
    return rows


def closest(rows: list[SensitivityRow]) -> dict[str, Any]:
    """Per structure, the variant where Table 1's median gap is smallest; and whether one variant
    is closest for both structures."""
    best: dict[str, Any] = {}
    for structure in STRUCTURES:
        mine = [r for r in rows if r.structure == structure]
        if mine:
            top = min(mine, key=lambda r: r.gap_median)
            best[str(structure)] = {"variant": top.variant.label, "gap_median": top.gap_median}
    labels = {v["variant"] for v in best.values()}
    return {"by_structure": best, "one_variant_fits_both": len(labels) == 1}
