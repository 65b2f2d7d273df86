"""The typed evidence of Fig. 7, Table 1, the tuned study, the repeatability comparison and
Figs. 10-13 writes the same JSON as the dicts it replaced, built here as they were built."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from drivetune.engine import (
    Problem,
    Scenario,
    evaluate_gains,
    figure_scenarios,
    gains_vector,
    pole_placement_gains,
    simulate,
)
from drivetune.engine.paper import TABLE1
from drivetune.engine.scenarios import FIGURE_INERTIAS
from drivetune.jobs.runner import run_study_in_process
from drivetune.reports.repeatability.analysis import build_report
from drivetune.reports.repeatability.study import BenchConfig, problem_of, run_study
from drivetune.reports.reproduction import measurements, sensitivity
from drivetune.reports.reproduction.config import OPTIMIZERS, ReproductionConfig
from drivetune.reports.reproduction.measurements import (
    FIG7_TD,
    POLE_OMEGA,
    POLE_XI,
    STRUCTURES,
    FigureResponses,
    figure_case_metrics,
    inertia_label,
    speed_label,
)

pytestmark = pytest.mark.slow

#: The reduced reproduction of ``test_report.py``.
REDUCED = ReproductionConfig(runs=2, budget=150, seed=3, sensitivity_runs=1, quick_sensitivity=True)


def _same_json(typed: Any, replaced: Any) -> None:
    assert json.dumps(typed) == json.dumps(replaced)


def _no_tick(_label: str) -> None:
    return None


def test_fig7_writes_what_the_dict_held() -> None:
    replaced = {}
    for structure in (1, 2, 3):
        gains = pole_placement_gains(structure, POLE_OMEGA, POLE_XI)
        if structure == 3:
            gains["td"] = FIG7_TD
        response = simulate(structure, gains, scenario=Scenario())
        replaced[structure] = {
            "gains": gains,
            "metrics": figure_case_metrics(response, ("T2n",))["T2n"],
        }
    typed = measurements.fig7()
    assert list(typed) == list(replaced)
    for structure, case in typed.items():
        _same_json(case.to_dict(), replaced[structure])


def test_table1_writes_what_the_dict_held() -> None:
    typed = measurements.table1_evaluations()
    for structure in STRUCTURES:
        problem = Problem(structure=structure)
        replaced = [
            evaluate_gains(problem, gains_vector(structure, gains)).to_dict()
            for gains in TABLE1[structure]
        ]
        _same_json([row.to_dict() for row in typed[structure]], replaced)


def test_the_tuned_study_writes_what_the_dict_held() -> None:
    for structure in STRUCTURES:
        typed = measurements.tuned_study(REDUCED, structure, _no_tick)
        spec = {
            "problem": {"structure": structure},
            "optimizer": {"name": "bioa"},
            "budget": {"max_evals": REDUCED.budget},
            "runs": REDUCED.runs,
            "seed": REDUCED.seed,
            "name": f"reproduction S{structure}",
        }
        result = run_study_in_process(spec)
        runs = [
            {
                "index": o.index,
                "gains": dict(o.gains),
                "J": o.J,
                "stable": o.stable,
                "metrics": o.metrics.to_dict(),
                "stability": o.stored_stability,
            }
            for o in result.runs
        ]
        best = min(runs, key=lambda r: (r["J"], r["index"]))
        replaced = {"runs": runs, "summary": result.summary.to_dict(), "best": best}
        _same_json(typed.to_dict(), replaced)
        _same_json(typed.evaluation.to_dict(), {k: v for k, v in best.items() if k != "index"})


def test_the_repeatability_comparison_writes_what_the_report_summarised() -> None:
    typed = measurements.repeatability(REDUCED, _no_tick)
    bench = BenchConfig(
        structures=STRUCTURES,
        optimizers=OPTIMIZERS,
        runs=REDUCED.runs,
        budget=REDUCED.budget,
        seed=REDUCED.seed,
    )
    problems = {}
    for structure in STRUCTURES:
        problem = problem_of(structure)
        problems[structure] = (problem.gain_names, problem.bounds_array)
    report = build_report(bench, run_study(bench, _no_tick), problems)
    assert list(typed) == list(STRUCTURES)
    for name, structure_report in report["structures"].items():
        replaced = {
            "best_seen": structure_report["best_seen"],
            "optimizers": {
                optimizer: {"J": cell["J"], "median_gap": cell["median_gap"]}
                for optimizer, cell in structure_report["optimizers"].items()
            },
            "pairs": structure_report["pairs"],
        }
        _same_json(typed[int(name)].to_dict(), replaced)
        for optimizer, cell in structure_report["optimizers"].items():
            assert typed[int(name)].optimizers[optimizer].run_J == tuple(
                run["J"] for run in cell["runs"]
            )


@pytest.mark.parametrize("bench", [False, True])
def test_the_figure_metrics_write_what_the_dict_held(bench: bool) -> None:
    gains = dict(TABLE1[3][4])
    typed = FigureResponses(REDUCED.noise_sigma, REDUCED.seed, bench=bench).measure(
        3, "run5", gains
    )
    labels = tuple(inertia_label(s) for s in FIGURE_INERTIAS)
    metrics: dict[str, Any] = {}
    sensitivity: dict[str, float] = {}
    for case in figure_scenarios(REDUCED.noise_sigma, REDUCED.seed):
        scenario = measurements.bench_scenario(case.scenario) if bench else case.scenario
        response = simulate(3, gains, t2_scales=case.t2_scales, scenario=scenario)
        speed = speed_label(case.scenario.wref)
        metrics[speed] = figure_case_metrics(response, labels)
        nominal, heavy = case.t2_scales.index(1.0), case.t2_scales.index(3.0)
        sensitivity[speed] = float(
            np.mean(np.abs(response.omega_load[nominal] - response.omega_load[heavy]))
        )
    _same_json(typed.to_dict(), {"metrics": metrics, "inertia_sensitivity": sensitivity})


def test_the_sensitivity_rows_write_what_the_dicts_held() -> None:
    rows = sensitivity.sensitivity(REDUCED, _no_tick)
    assert [(r.variant, r.structure) for r in rows] == [
        (v, s) for v in sensitivity.variants(REDUCED) for s in STRUCTURES
    ]
    for row in rows:
        problem = {"structure": row.structure, **row.variant.overrides}
        spec = {
            "problem": problem,
            "optimizer": {"name": "bioa"},
            "budget": {"max_evals": REDUCED.budget},
            "runs": REDUCED.sensitivity_runs,
            "seed": REDUCED.seed,
        }
        best_run = min(run_study_in_process(spec).runs, key=lambda o: (o.J, o.index))
        X = np.array([gains_vector(row.structure, g) for g in TABLE1[row.structure]])
        J = Problem.from_dict(problem).evaluate(X).J
        gaps = (J - min(best_run.J, float(J.min()))) / min(best_run.J, float(J.min()))
        replaced = {
            "variant": row.variant.label,
            "axis": row.variant.axis,
            "overrides": row.variant.overrides,
            "structure": row.structure,
            "optimum": {"J": best_run.J, "gains": dict(best_run.gains)},
            "table1_J": [float(v) for v in J],
            "gaps": [float(g) for g in gaps],
            "gap_run5": float(gaps[4]),
            "gap_best": float(gaps.min()),
            "gap_median": float(np.median(gaps)),
        }
        _same_json(row.to_dict(), replaced)
