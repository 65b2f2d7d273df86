"""What the recommended tuner's polish sees of J: the smoothness check's mismatch, and kinks.

Two tables over the problems of the held-out suite (``bench/auto_tuner.py --suite suite``: its
three first parts, 30 variants, when ``bench/results/landscape.txt`` was written; the later
parts were added after it; run again, it covers all of them). A problem with limits is scored
by its ranking value (``bench.auto_tuner.ranked_objective``: J where feasible), so "J" below
means that value:

1. **The smoothness check** (``drivetune.optimizers.auto.smoothness_mismatch``) at plain
   CMA-ES's best point after 30, 90 and 300 evaluations (seeds 0-3 of ``default_rng``), with
   the forward differences of ``auto``'s polish (its ``step``) and its ``smoothness_step``: the
   mismatch per run and the largest, against ``smoothness_limit`` (above it, ``auto`` runs no
   polish). Where J is smooth at the polish's scale the mismatch is small; with a quantised
   speed measurement (an encoder) it is about 1.
2. **Kinks at the optimum** (``--kinks``): J's one-sided slopes at the best point of a long
   CMA-ES run (``--reference-budget`` evaluations, seed 0) along a random unit direction of the
   normalised box (zero along the gains on a wall of the box, so that the scan stays inside it),
   ``(J(x ± s·d) − J(x)) / s / J(x)``, at shrinking ``s``. At a smooth minimum
   both shrink with ``s``; where they stay positive and constant, J has a kink there (the
   objective's absolute values, eq. 23): a gradient method converges slowly onto it, CMA-ES
   linearly.

Examples
--------
    .venv/bin/python bench/landscape.py | tee bench/results/landscape.txt
    .venv/bin/python bench/landscape.py --problems s3-encoder,s1-stiff --kinks s1-stiff
"""

from __future__ import annotations

import sys
from pathlib import Path

# Run as a script, this directory comes first on sys.path, where bench/queue.py would shadow the
# standard library's queue module.
if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    del sys.path[0]

import argparse
from collections.abc import Sequence

import numpy as np

from drivetune.engine import Problem
from drivetune.optimizers import Budget, minimize
from drivetune.optimizers.auto import Config, difference_points, smoothness_mismatch

BUDGETS = (30, 90, 300)
"""Evaluations of plain CMA-ES before the point the check is measured at."""

SEEDS = range(4)

KINKS = "s1-stiff,s1-narrow-light,s2-heavy-stiff,s2-narrow,s1-soft-heavy,s3-squared"
"""Problems whose optimum's slopes are scanned: near ties of the suite at 1000, and one of
squared errors."""

SCALES = (1e-8, 1e-7, 1e-6, 1e-5, 1e-4)

WALL = 1e-9
"""A gain this close to a wall (normalised) is on it: CMA-ES's clipping leaves it an ulp off."""


def check_at(problem: Problem, x: np.ndarray, config: Config) -> float:
    """The smoothness check's mismatch at ``x``, with the polish's forward differences."""
    lower, width = problem.bounds_array[:, 0], np.diff(problem.bounds_array, axis=1)[:, 0]
    from bench.auto_tuner import ranked_objective

    objective = ranked_objective(problem)

    def score(points: np.ndarray) -> np.ndarray:
        return objective(np.clip(lower + points * width, lower, lower + width))

    u = np.clip((x - lower) / width, 0.0, 1.0)
    points, steps = difference_points(u, config.step)
    values = score(points)
    gradient = (values[1:] - values[0]) / steps
    return smoothness_mismatch(score, u, float(values[0]), gradient, config.smoothness_step)


def one_sided_slopes(problem: Problem, x: np.ndarray, direction: np.ndarray) -> list[str]:
    """``(J(x ± s·d) − J(x)) / s / J(x)`` for each of :data:`SCALES`, as table cells."""
    lower, upper = problem.bounds_array[:, 0], problem.bounds_array[:, 1]
    width = upper - lower
    from bench.auto_tuner import ranked_objective

    objective = ranked_objective(problem)
    value = float(objective(x[None, :])[0])
    cells = []
    for s in SCALES:
        points = np.clip(x + np.array([[s], [-s]]) * direction * width, lower, upper)
        ahead, behind = (objective(points) - value) / s / value
        cells.append(f"{ahead:+.2e} / {behind:+.2e}")
    return cells


def main(argv: Sequence[str] | None = None) -> int:
    from bench.auto_tuner import SUITES, study_objective

    suite = SUITES["suite"]
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", default="", help="comma-separated keys (all of the suite)")
    parser.add_argument("--kinks", default=KINKS, help="comma-separated keys ('' for none)")
    parser.add_argument("--reference-budget", type=int, default=5000)
    args = parser.parse_args(argv)
    config = Config()
    keys = [k for k in args.problems.split(",") if k] or list(suite)

    print(
        f"# the smoothness check: mismatch at plain CMA-ES's best after {list(BUDGETS)} "
        f"evaluations, seeds {list(SEEDS)}; step {config.step:g}, smoothness_step "
        f"{config.smoothness_step:g}, smoothness_limit {config.smoothness_limit:g}\n"
    )
    print("| problem | mismatch per run (seed × budget) | largest | polish |")
    print("|---|---|---|---|")
    for key in keys:
        problem = Problem.from_dict(suite[key][1])
        found = []
        for seed in SEEDS:
            for budget in BUDGETS:
                run = minimize(
                    "cmaes",
                    study_objective(problem),
                    problem.bounds_array,
                    budget=Budget(budget),
                    rng=np.random.default_rng(seed),
                )
                found.append(check_at(problem, run.x, config))
        largest = max(found)
        verdict = "runs" if largest <= config.smoothness_limit else "not in every run"
        if min(found) > config.smoothness_limit:
            verdict = "never"
        cells = " ".join(f"{m:.2f}" for m in found)
        print(f"| {key} | {cells} | {largest:.2f} | {verdict} |", flush=True)

    kinks = [k for k in args.kinks.split(",") if k]
    if kinks:
        print(
            f"\n# kinks: one-sided slopes (J(x + s d) − J(x)) / s / J(x) / (J(x − s d) − J(x)) "
            f"/ s / J(x) at the best of cmaes, {args.reference_budget} evaluations, seed 0, "
            "along a random unit direction d of the normalised box (default_rng(1)), none along "
            "the gains on a wall\n"
        )
        print("| problem | " + " | ".join(f"s = {s:.0e}" for s in SCALES) + " |")
        print("|---|" + "---|" * len(SCALES))
    for key in kinks:
        problem = Problem.from_dict(suite[key][1])
        run = minimize(
            "cmaes",
            study_objective(problem),
            problem.bounds_array,
            budget=Budget(args.reference_budget),
            rng=np.random.default_rng(0),
        )
        lower, upper = problem.bounds_array[:, 0], problem.bounds_array[:, 1]
        direction = np.random.default_rng(1).standard_normal(run.x.size)
        u = (run.x - lower) / (upper - lower)
        direction[(u <= WALL) | (u >= 1.0 - WALL)] = 0.0  # gains on a wall stay there
        direction /= np.linalg.norm(direction)
        cells = one_sided_slopes(problem, run.x, direction)
        print(f"| {key} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
