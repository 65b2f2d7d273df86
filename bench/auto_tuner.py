"""Fixed-budget quality of the recommended tuner (``auto``) against CMA-ES on drive problems.

For every problem (the paper's default on Structures 1 and 3, and variants: another structure,
another plant, narrower and wider bounds, another scenario) and every optimiser, runs ``--runs``
independent seeded runs at each budget (a separate run per budget: ``auto`` plans its phases
from the budget) and prints the worst and median gap ``J / J_best − 1`` and how many runs lie
within 0.1 % and 0.01 % of ``J_best``. Run seeds are ``SeedSequence(--seed).spawn(--runs)``,
the seeds ``drivetune tune --seed`` gives its runs.

``J_best`` is the best J known for the problem: the lowest of a set of long reference runs
(``cmaes`` and ``de`` at ``--reference-budget`` evaluations, several seeds) and of every run of
the table. The reference runs are listed with their J, so the best known value can be checked.

Examples
--------
    .venv/bin/python bench/auto_tuner.py | tee bench/results/auto_tuner.txt
    .venv/bin/python bench/auto_tuner.py --problems s1,s3 --budgets 300 --runs 12
    .venv/bin/python bench/auto_tuner.py --optimizers auto --config global_fraction=0.5
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drivetune.engine import Problem
from drivetune.optimizers import Budget, minimize, parse_config_overrides

PROBLEMS: dict[str, tuple[str, dict[str, Any]]] = {
    "s1": ("Structure 1, the paper's problem", {"structure": 1}),
    "s3": ("Structure 3, the paper's problem", {"structure": 3}),
    "s2": ("Structure 2, the paper's problem", {"structure": 2}),
    "s1-plant": (
        "Structure 1, heavier load and softer shaft (T2n 0.57 s, Tc 0.005 s)",
        {"structure": 1, "plant": {"T2n": 0.57, "Tc": 0.005}},
    ),
    "s1-narrow": (
        "Structure 1, narrow box (kp 10-25, ki 100-200, k1 0-0.3, k4 ±0.01)",
        {
            "structure": 1,
            "bounds": {"kp": [10, 25], "ki": [100, 200], "k1": [0, 0.3], "k4": [-0.01, 0.01]},
        },
    ),
    "s3-wide": (
        "Structure 3, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4)",
        {
            "structure": 3,
            "bounds": {
                "kp": [0, 60],
                "ki": [0, 600],
                "k1": [-1, 1],
                "k7": [-0.02, 0.02],
                "td": [0.001, 0.4],
            },
        },
    ),
    "s3-scenario": (
        "Structure 3, half-speed step, half load at 0.5 s, 1.5 s horizon",
        {
            "structure": 3,
            "scenario": {"wref": 0.5, "load": 0.5, "load_time": 0.5, "horizon": 1.5},
        },
    ),
}

REFERENCE = (("cmaes", (0, 1, 2)), ("de", (0, 1)))
"""Long reference runs per problem: optimiser and the seeds of ``default_rng(seed)``."""


def run_once(
    problem: Problem, name: str, budget: int, rng: np.random.Generator, config: dict[str, Any]
) -> float:
    """J of one run of ``name`` on ``problem``."""
    result = minimize(
        name,
        problem.batch_objective,
        problem.bounds_array,
        budget=Budget(budget),
        rng=rng,
        config=config,
    )
    return float(result.fun)


def reference_runs(problem: Problem, budget: int) -> list[tuple[str, int, float]]:
    """``(optimiser, seed, J)`` of the long reference runs."""
    return [
        (name, seed, run_once(problem, name, budget, np.random.default_rng(seed), {}))
        for name, seeds in REFERENCE
        for seed in seeds
    ]


def table_runs(
    problem: Problem,
    names: Sequence[str],
    budgets: Sequence[int],
    runs: int,
    seed: int,
    configs: dict[str, dict[str, Any]],
) -> dict[tuple[str, int], np.ndarray]:
    """Final J of every run, by ``(optimiser, budget)``."""
    seeds = np.random.SeedSequence(seed).spawn(runs)
    return {
        (name, budget): np.array(
            [
                run_once(problem, name, budget, np.random.default_rng(s), configs.get(name, {}))
                for s in seeds
            ]
        )
        for name in names
        for budget in budgets
    }


def gap_row(values: np.ndarray, best: float) -> list[str]:
    """Worst and median gap (%), and the counts within 0.1 % and 0.01 % of ``best``."""
    gaps = values / best - 1.0
    n = values.size
    return [
        f"{100 * gaps.max():.4f} %",
        f"{100 * np.median(gaps):.5f} %",
        f"{int((gaps <= 1e-3).sum())}/{n}",
        f"{int((gaps <= 1e-4).sum())}/{n}",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", default=",".join(PROBLEMS), help="comma-separated keys")
    parser.add_argument("--optimizers", default="cmaes,auto")
    parser.add_argument("--budgets", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference-budget", type=int, default=20000)
    parser.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="NAME:KEY=VALUE,...",
        help="configuration overrides of one optimiser (repeatable)",
    )
    args = parser.parse_args(argv)
    names = [n for n in args.optimizers.split(",") if n]
    configs: dict[str, dict[str, Any]] = {}
    for item in args.config:
        name, _, text = item.partition(":")
        configs[name] = parse_config_overrides(text, name)
    keys = [k for k in args.problems.split(",") if k]

    print(
        f"# auto_tuner: {args.runs} runs (seed {args.seed}), budgets {args.budgets}, "
        f"optimisers {names} {configs or ''}"
    )
    print(
        f"# python {platform.python_version()}, load average at start "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    started = time.perf_counter()
    for key in keys:
        label, data = PROBLEMS[key]
        problem = Problem.from_dict(data)
        references = reference_runs(problem, args.reference_budget)
        values = table_runs(problem, names, args.budgets, args.runs, args.seed, configs)
        best = min(min(j for _, _, j in references), min(float(v.min()) for v in values.values()))
        print(f"\n## {key}: {label}\n")
        print(f"problem: {data}")
        print(
            f"reference runs ({args.reference_budget} evaluations): "
            + ", ".join(f"{n} seed {s}: {j:.10f}" for n, s, j in references)
        )
        print(f"best known J: {best:.10f}\n")
        print("| optimiser | budget | worst gap | median gap | within 0.1 % | within 0.01 % |")
        print("|---|---|---|---|---|---|")
        for (name, budget), v in values.items():
            print(f"| {name} | {budget} | " + " | ".join(gap_row(v, best)) + " |")
        sys.stdout.flush()
    print(
        f"\n# {time.perf_counter() - started:.0f} s; load average at end "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
