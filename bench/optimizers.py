"""Benchmark the optimisers at equal evaluation budgets over seeded runs.

For every optimiser (or configured variant) and every shifted test function and dimension,
runs ``--runs`` independent seeded runs at the same budget and prints best / median / worst of
the final objective value, plus how far each median is from the best value any entry found
on that problem. Run seeds are ``numpy.random.SeedSequence(--seed).spawn(--runs)``: run ``r``
gets the same seed for every optimiser.

Examples
--------
    .venv/bin/python bench/optimizers.py --runs 25
    .venv/bin/python bench/optimizers.py --optimizers bioa \\
        --variant bioa:growth_rule=literal --variant bioa:growth_rule=attraction
    .venv/bin/python bench/optimizers.py --drive        # adds the drive problem (S1 and S3)
    .venv/bin/python bench/optimizers.py --functions --agreement 250 500 1000 2000 4000
        # how many evaluations until 12 runs on Structure 1 agree within 0.5 % in J

:func:`benchmark_problem` takes any batch objective and box, so the drive problem (or any
other) is one more call.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from drivetune.optimizers import REGISTRY, Budget, minimize, parse_config_overrides
from drivetune.optimizers.benchmarks import BENCHMARKS


@dataclasses.dataclass(frozen=True)
class Entry:
    """One optimiser with one configuration (a row group of the table)."""

    label: str
    optimizer: str
    config: dict[str, Any]

    @classmethod
    def parse(cls, text: str) -> Entry:
        """``NAME`` or ``NAME:key=value,...`` (labelled ``NAME[key=value,...]``)."""
        name, _, overrides = text.partition(":")
        config = parse_config_overrides(overrides, name)
        label = f"{name}[{overrides}]" if overrides else name
        return cls(label, name, config)


@dataclasses.dataclass(frozen=True)
class Row:
    """Final values of all runs of one entry on one problem."""

    problem: str
    budget: int
    label: str
    values: np.ndarray
    seconds: float

    def summary(self, reference: float) -> dict[str, Any]:
        median = float(np.median(self.values))
        return {
            "problem": self.problem,
            "budget": self.budget,
            "optimizer": self.label,
            "runs": int(self.values.size),
            "best": float(self.values.min()),
            "median": float(median),
            "worst": float(self.values.max()),
            "median_minus_best_found": median - reference,
            "spread": _spread(self.values),
            "seconds_per_run": self.seconds / self.values.size,
        }


def _spread(values: np.ndarray) -> float:
    """Relative spread ``worst / best − 1`` of positive values (NaN when the best is <= 0)."""
    best = float(values.min())
    return float(values.max()) / best - 1.0 if best > 0 else float("nan")


@dataclasses.dataclass(frozen=True)
class Case:
    """One problem at one budget: a section of the output and a group of rows."""

    label: str
    objective: Callable[[np.ndarray], np.ndarray]
    bounds: np.ndarray
    budget: int
    runs: int
    section: str  # "functions", "drive" or "agreement"


def benchmark_problem(
    problem: str,
    objective: Callable[[np.ndarray], np.ndarray],
    bounds: np.ndarray,
    *,
    budget: int,
    entries: Sequence[Entry],
    runs: int,
    seed: int,
    progress: tqdm | None = None,
) -> list[Row]:
    """Run every entry ``runs`` times on one batch objective at one budget.

    Parameters
    ----------
    problem
        Label of the problem in the table.
    objective, bounds
        Any batch objective ``(n, d) -> (n,)`` and its box ``(d, 2)``.
    budget
        Evaluations per run, identical for every entry.
    entries
        Optimisers (with configurations) to compare.
    runs
        Independent runs per entry; run ``r`` uses the ``r``-th child of ``SeedSequence(seed)``
        for every entry.
    seed
        Root seed.
    progress
        Advanced by one per run.

    Returns
    -------
    list of Row
        One row per entry.
    """
    children = np.random.SeedSequence(seed).spawn(runs)
    rows = []
    for entry in entries:
        start = time.perf_counter()
        values = []
        for child in children:
            result = minimize(
                entry.optimizer,
                objective,
                bounds,
                budget=Budget(budget),
                rng=np.random.default_rng(child),
                config=entry.config,
            )
            values.append(result.fun)
            if progress is not None:
                progress.update()
        rows.append(
            Row(problem, budget, entry.label, np.array(values), time.perf_counter() - start)
        )
    return rows


def _summaries(rows: Sequence[Row]) -> list[dict[str, Any]]:
    reference = min(float(row.values.min()) for row in rows)
    return [row.summary(reference) for row in rows]


def _format_table(summaries: Sequence[dict[str, Any]], digits: int = 3) -> str:
    width = max([9] + [len(s["optimizer"]) for s in summaries])
    w = digits + 7
    header = (
        f"{'problem':<16} {'budget':>7} {'optimizer':<{width}} {'best':>{w}} {'median':>{w}} "
        f"{'worst':>{w}} {'med-bestany':>11} {'s/run':>6}"
    )
    lines = [header, "-" * len(header)]
    previous = None
    for s in summaries:
        if previous is not None and s["problem"] != previous:
            lines.append("")
        previous = s["problem"]
        values = " ".join(f"{s[key]:>{w}.{digits}g}" for key in ("best", "median", "worst"))
        lines.append(
            f"{s['problem']:<16} {s['budget']:>7} {s['optimizer']:<{width}} {values} "
            f"{s['median_minus_best_found']:>11.3g} {s['seconds_per_run']:>6.2f}"
        )
    return "\n".join(lines)


SOLVED = 1e-8
"""A median at or below this counts as solved in the overall summary."""


def _format_overall(summaries: Sequence[dict[str, Any]]) -> str:
    """Per entry over all problems: problems solved, and mean log10(1e-9 + median)."""
    labels = list(dict.fromkeys(s["optimizer"] for s in summaries))
    width = max([9] + [len(label) for label in labels])
    lines = [
        f"{'optimizer':<{width}} {'problems':>8} {'solved':>6} {'mean log10(1e-9+median)':>24}"
    ]
    for label in labels:
        mine = [s for s in summaries if s["optimizer"] == label]
        solved = sum(s["median"] <= SOLVED for s in mine)
        score = float(np.mean([np.log10(1e-9 + s["median"]) for s in mine]))
        lines.append(f"{label:<{width}} {len(mine):>8} {solved:>6} {score:>24.2f}")
    return "\n".join(lines)


def _drive_problems(structures: Sequence[int]) -> dict[int, tuple[str, Any, np.ndarray]]:
    from drivetune.engine import Problem  # only when asked: the engine compiles kernels

    problems = {}
    for structure in structures:
        problem = Problem(structure=structure)
        problems[structure] = (f"drive S{structure}", problem.batch_objective, problem.bounds_array)
    return problems


AGREEMENT = 0.005
"""Runs agree when their worst J is within this fraction of their best."""


def _format_agreement(summaries: Sequence[dict[str, Any]], within: float) -> str:
    """Spread per entry and budget, and the first budget at which the runs agree ``within``."""
    labels = list(dict.fromkeys(s["optimizer"] for s in summaries))
    width = max([9] + [len(label) for label in labels])
    lines = [
        f"{'optimizer':<{width}} {'budget':>7} {'best J':>10} {'median J':>10} {'worst J':>10} "
        f"{'spread %':>9}"
    ]
    verdicts = []
    for label in labels:
        mine = sorted((s for s in summaries if s["optimizer"] == label), key=lambda s: s["budget"])
        for s in mine:
            lines.append(
                f"{label:<{width}} {s['budget']:>7} {s['best']:>10.5g} {s['median']:>10.5g} "
                f"{s['worst']:>10.5g} {100 * s['spread']:>9.3f}"
            )
        # the smallest budget from which every larger budget tried agrees as well
        first = None
        for s in reversed(mine):
            if not s["spread"] <= within:
                break
            first = s["budget"]
        found = f"from {first} evaluations on" if first is not None else "at no budget tried"
        verdicts.append(f"{label}: runs agree within {100 * within:g} % {found}")
    return "\n".join(lines + [""] + verdicts)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=25, help="seeded runs per entry (25)")
    parser.add_argument(
        "--budget", type=int, default=None, help="evaluations per run (default: per-dim rule)"
    )
    parser.add_argument(
        "--budget-per-dim",
        type=int,
        default=2000,
        help="without --budget: budget = this x dimension (2000)",
    )
    parser.add_argument("--dims", type=int, nargs="+", default=[2, 5, 10])
    parser.add_argument(
        "--functions", nargs="*", default=list(BENCHMARKS), choices=list(BENCHMARKS)
    )
    parser.add_argument(
        "--optimizers", nargs="*", default=list(REGISTRY), help="registry names, defaults"
    )
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME:key=value,...",
        help="an extra entry with a configuration (repeatable)",
    )
    parser.add_argument("--seed", type=int, default=20260101, help="root seed")
    parser.add_argument(
        "--drive", action="store_true", help="also the drive problem (drivetune.engine.Problem)"
    )
    parser.add_argument("--drive-structures", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--drive-budget", type=int, default=2000)
    parser.add_argument("--drive-runs", type=int, default=12)
    parser.add_argument(
        "--agreement",
        type=int,
        nargs="*",
        default=[],
        metavar="BUDGET",
        help="budgets at which to measure how closely --drive-runs runs on drive S1 agree",
    )
    parser.add_argument("--json", metavar="PATH", help="also write the summaries as JSON")
    args = parser.parse_args(argv)

    entries = [Entry.parse(name) for name in args.optimizers]
    entries += [Entry.parse(text) for text in args.variant]
    cases = []
    for name in args.functions:
        bench = BENCHMARKS[name]
        for dim in args.dims:
            budget = args.budget if args.budget is not None else args.budget_per_dim * dim
            label = f"{name} {dim}d"
            cases.append(
                Case(label, bench.objective(dim), bench.bounds(dim), budget, args.runs, "functions")
            )
    if args.drive or args.agreement:
        drives = _drive_problems(sorted(set(args.drive_structures) | {1}))
    if args.drive:
        for structure in args.drive_structures:
            label, objective, bounds = drives[structure]
            cases.append(
                Case(label, objective, bounds, args.drive_budget, args.drive_runs, "drive")
            )
    for budget in args.agreement:
        label, objective, bounds = drives[1]
        cases.append(Case(label, objective, bounds, budget, args.drive_runs, "agreement"))

    summaries: dict[str, list[dict[str, Any]]] = {"functions": [], "drive": [], "agreement": []}
    total = sum(case.runs for case in cases) * len(entries)
    with tqdm(total=total, file=sys.stderr, unit="run") as progress:
        for case in cases:
            progress.set_description(f"{case.label} @{case.budget}")
            rows = benchmark_problem(
                case.label,
                case.objective,
                case.bounds,
                budget=case.budget,
                entries=entries,
                runs=case.runs,
                seed=args.seed,
                progress=progress,
            )
            summaries[case.section] += _summaries(rows)

    print(f"# {' '.join(sys.argv)}")
    print(f"# root seed {args.seed}; run r of every entry uses SeedSequence(seed).spawn(runs)[r]")
    print("# values: final best objective value per run; med-bestany: median minus the best")
    print("# value any entry found on that problem at that budget")
    if summaries["functions"]:
        print(f"\n## shifted test functions (global minimum 0), {args.runs} runs each")
        print(_format_table(summaries["functions"]))
        print(f"\n## overall on the test functions (solved: median <= {SOLVED:g})")
        print(_format_overall(summaries["functions"]))
    if summaries["drive"]:
        print(f"\n## drive problem, J of eq. (23), {args.drive_runs} runs each")
        print(_format_table(summaries["drive"], digits=7))
    if summaries["agreement"]:
        print(f"\n## agreement of {args.drive_runs} runs on drive S1 (spread = worst/best - 1)")
        print(_format_agreement(summaries["agreement"], AGREEMENT))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(summaries, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main, kernel=True))
