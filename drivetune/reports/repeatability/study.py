"""Running a repeatability study: independent seeded runs of every optimiser at equal budgets.

Every *cell* — a structure and an optimiser label (a registry name, or ``name:preset``, see
:mod:`drivetune.optimizers.presets`) — is a study of the structure's default problem: its spec
is :func:`cell_spec`, its study seed :func:`drivetune.jobs.seeds.cell_study_seed` (derived from
the root seed and the cell, so a run's numbers do not depend on which other structures or
optimisers were asked for), and every run is computed by
:func:`drivetune.jobs.runner.execute_run` — the function the queue workers call — without the
evaluation of the best gains, which the benchmark does not use. Submitting ``cell_spec(...)``
as a study reproduces the benchmark's runs bit for bit.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drivetune.engine.parameters import STRUCTURES, STRUCTURES_TEXT

log = logging.getLogger(__name__)

DEFAULT_STRUCTURES: tuple[int, ...] = (1, 3)
BENCHMARK_LABELS: tuple[str, ...] = (
    "bioa",
    "bioa:paper",
    "pso",
    "gwo",
    "de",
    "cmaes",
    "auto",
    "random",
)
"""The labels the benchmark runs by default, in table order, where registered: BiOA tuned (the
reference of the pairwise tests) and at the paper's reading, then the others at their
published defaults."""


def _registered(labels: Sequence[str]) -> tuple[str, ...]:
    from drivetune.optimizers import REGISTRY

    return tuple(label for label in labels if label.partition(":")[0] in REGISTRY)


DEFAULT_OPTIMIZERS: tuple[str, ...] = _registered(BENCHMARK_LABELS)
DEFAULT_RUNS = 12
DEFAULT_BUDGET = 4000
"""Evaluations per run. At 4000 BiOA (tuned), PSO, DE and CMA-ES have converged on Structures 1
and 3 — every run within 0.005 % of the best J seen, most within 1e-5 % — while random search
stays about 0.5 % apart and GWO's and BiOA-as-printed's slower convergence still shows
(bench/results/repeatability.md, the fixed-budget columns at 100, 300, 1000 and 4000; seed 0, 12
runs), so the
statistics at the full budget measure repeatability, not truncation, and the fixed-budget
read-outs show the small budgets where optimisers differ."""
DEFAULT_SEED = 0
DEFAULT_TOLERANCES: tuple[float, ...] = (0.01, 0.001, 1e-4, 1e-5)
"""Targets: within 1 %, 0.1 %, 0.01 % and 0.001 % of the best J any optimiser reached on the
structure (the fixed-target statistics and the runtime ECDF of COCO/IOHprofiler)."""
DEFAULT_BUDGET_POINTS: tuple[int, ...] = (100, 300, 1000)
"""Fixed-budget read-outs of the history, in evaluations; the full budget is always added."""


@dataclass(frozen=True)
class BenchConfig:
    """What a repeatability study runs.

    Attributes
    ----------
    structures
        Control structures (1, 2, 3).
    optimizers
        Labels (registry names or ``name:preset``); the first is the reference of the
        pairwise tables (BiOA by default).
    runs
        Independent runs per structure × optimiser (at least 2).
    budget
        Objective evaluations per run, identical for every optimiser.
    seed
        Root seed of every run's :class:`numpy.random.SeedSequence`.
    tolerances, budget_points
        Targets (relative to the best J seen) and fixed-budget read-outs (evaluations; those
        beyond the budget are dropped, the budget itself is always read).
    problem
        A problem object as the HTTP API takes it (``drivetune bench repeatability --problem``),
        run instead of the structure's default problem; ``structures`` is then its structure.
    reference_front
        With a multi-objective ``problem``: a reference front (e.g. the union of long runs),
        one objective vector per point in the problem's objective order and the user's sense;
        every run's front is then also scored by IGD+ against it.
    """

    structures: tuple[int, ...] = DEFAULT_STRUCTURES
    optimizers: tuple[str, ...] = DEFAULT_OPTIMIZERS
    runs: int = DEFAULT_RUNS
    budget: int = DEFAULT_BUDGET
    seed: int = DEFAULT_SEED
    tolerances: tuple[float, ...] = DEFAULT_TOLERANCES
    budget_points: tuple[int, ...] = DEFAULT_BUDGET_POINTS
    problem: dict[str, Any] | None = None
    reference_front: tuple[tuple[float, ...], ...] | None = None

    def __post_init__(self) -> None:
        from drivetune.optimizers import REGISTRY
        from drivetune.optimizers.presets import resolve_label

        object.__setattr__(self, "structures", tuple(int(s) for s in self.structures))
        object.__setattr__(self, "optimizers", tuple(str(o) for o in self.optimizers))
        if not self.structures or any(s not in STRUCTURES for s in self.structures):
            raise ValueError(
                f"structures: each must be {STRUCTURES_TEXT}, got {list(self.structures)}"
            )
        if not self.optimizers:
            raise ValueError("optimizers: at least one is needed")
        unknown = [o for o in self.optimizers if o.partition(":")[0] not in REGISTRY]
        if unknown:
            raise ValueError(
                f"optimizers: unknown {', '.join(unknown)} (known: {', '.join(REGISTRY)})"
            )
        for label in self.optimizers:
            try:
                resolve_label(label)
            except ValueError as exc:
                raise ValueError(f"optimizers: {exc}".replace("optimizer: ", "")) from None
        for name, values in (("structures", self.structures), ("optimizers", self.optimizers)):
            if len(set(values)) != len(values):
                raise ValueError(f"{name}: each may be given once")
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 2:
            raise ValueError(f"runs: must be an integer >= 2, got {self.runs!r}")
        if isinstance(self.budget, bool) or not isinstance(self.budget, int) or self.budget < 1:
            raise ValueError(f"budget: must be a positive integer, got {self.budget!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: must be a non-negative integer, got {self.seed!r}")
        if any(not 0.0 <= t < 1.0 for t in self.tolerances) or not self.tolerances:
            raise ValueError("tolerances: each must lie in [0, 1)")
        if any(isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.budget_points):
            raise ValueError("budget_points: each must be a positive integer")
        if self.problem is not None and self.structures != (self.problem.get("structure"),):
            raise ValueError(
                f"structures: with a problem, only its structure {self.problem.get('structure')}"
            )
        if self.reference_front is not None:
            object.__setattr__(self, "reference_front", self._checked_reference_front())

    def _checked_reference_front(self) -> tuple[tuple[float, ...], ...]:
        objectives = (self.problem or {}).get("objectives") or []
        if not objectives:
            raise ValueError("reference_front: needs a problem that names several objectives")
        try:
            rows = tuple(tuple(float(v) for v in row) for row in self.reference_front or ())
        except (TypeError, ValueError):
            raise ValueError("reference_front: each point must be a list of numbers") from None
        if not rows or any(len(row) != len(objectives) for row in rows):
            raise ValueError(
                f"reference_front: each point needs {len(objectives)} values "
                f"({', '.join(objectives)})"
            )
        if not all(math.isfinite(v) for row in rows for v in row):
            raise ValueError("reference_front: values must be finite")
        return rows

    @property
    def fixed_budgets(self) -> tuple[int, ...]:
        """The evaluations at which the best-so-far J is read: the budget points below the
        budget, then the budget."""
        return (*sorted({n for n in self.budget_points if n < self.budget}), self.budget)

    def to_json_dict(self) -> dict[str, Any]:
        """Return the configuration as JSON-safe data (``problem`` only when one is set)."""
        data: dict[str, Any] = {
            "structures": list(self.structures),
            "optimizers": list(self.optimizers),
            "runs": self.runs,
            "budget": self.budget,
            "seed": self.seed,
            "tolerances": list(self.tolerances),
            "budget_points": list(self.budget_points),
        }
        if self.problem is not None:
            data["problem"] = self.problem
        if self.reference_front is not None:
            data["reference_front"] = [list(row) for row in self.reference_front]
        return data

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> BenchConfig:
        """Rebuild a configuration from :meth:`to_json_dict` output."""
        return cls(
            structures=tuple(data["structures"]),
            optimizers=tuple(data["optimizers"]),
            runs=int(data["runs"]),
            budget=int(data["budget"]),
            seed=int(data["seed"]),
            tolerances=tuple(float(t) for t in data.get("tolerances", DEFAULT_TOLERANCES)),
            budget_points=tuple(int(n) for n in data.get("budget_points", DEFAULT_BUDGET_POINTS)),
            problem=data.get("problem"),
            reference_front=data.get("reference_front"),
        )


def cell_spec(config: BenchConfig, structure: int, label: str) -> dict[str, Any]:
    """Return the study spec of one cell: what a user would submit to reproduce its runs."""
    from drivetune.jobs.seeds import cell_study_seed
    from drivetune.optimizers.presets import resolve_label

    name, overrides = resolve_label(label)
    return {
        "problem": dict(config.problem) if config.problem is not None else {"structure": structure},
        "optimizer": {"name": name, "config": overrides},
        "budget": {"max_evals": config.budget},
        "runs": config.runs,
        "seed": cell_study_seed(config.seed, structure, label),
        "name": f"repeatability S{structure} {label}",
    }


@dataclass(frozen=True)
class RunRecord:
    """One optimiser run of the study.

    Attributes
    ----------
    structure, optimizer, index
        The cell (``optimizer`` is its label) and the run's index in it.
    x, J
        Best gains found (in the problem's gain order) and their objective value.
    nfev, nit
        Evaluations spent and update iterations.
    history
        ``(iteration, nfev, best_f)`` per iteration.
    seed, study_seed
        The run's stored seed and its cell's study seed (:mod:`drivetune.jobs.seeds`).
    hypervolume, front
        A multi-objective problem (issue 22): the hypervolume of the run's front and the
        front's objective vectors in the minimised sense (the problem's objective order); None
        for one objective.
    seconds
        Wall time of the run (a timing field: excluded from determinism comparisons).
    """

    structure: int
    optimizer: str
    index: int
    x: tuple[float, ...]
    J: float
    nfev: int
    nit: int
    history: tuple[tuple[int, int, float], ...]
    seed: int = 0
    study_seed: int = 0
    hypervolume: float | None = None
    front: tuple[tuple[float, ...], ...] | None = None
    seconds: float = field(default=0.0, compare=False)

    @property
    def score(self) -> float:
        """The minimised value the history holds: J, or minus the front's hypervolume."""
        return self.J if self.hypervolume is None else -self.hypervolume

    def same_result(self, other: RunRecord) -> bool:
        """Whether two records hold bit-identical gains, J, front and history."""
        mine = (self.x, self.J, self.hypervolume, self.front, self.nfev, self.nit, self.history)
        return mine == (
            other.x,
            other.J,
            other.hypervolume,
            other.front,
            other.nfev,
            other.nit,
            other.history,
        )


def problem_of(structure: int, problem: dict[str, Any] | None = None) -> Any:
    """Return the engine's :class:`~drivetune.engine.Problem` of a cell's study: ``problem``,
    else the structure's default."""
    from drivetune.engine import Problem

    return Problem.from_dict(dict(problem) if problem is not None else {"structure": structure})


def execute(config: BenchConfig, structure: int, optimizer: str, index: int) -> RunRecord:
    """Run one seeded run of a cell with the jobs runner's :func:`execute_run`.

    Parameters
    ----------
    config
        The study (budget, runs and root seed).
    structure, optimizer, index
        The cell (``optimizer`` is its label) and the run.

    Returns
    -------
    RunRecord
        The run's result and history.
    """
    from drivetune.jobs.fronts import minimised
    from drivetune.jobs.runner import execute_run

    spec = cell_spec(config, structure, optimizer)
    start = time.perf_counter()
    outcome = execute_run(spec, index, evaluate=False)
    front = None
    if outcome.front is not None:
        names = problem_of(structure, config.problem).objectives
        front = tuple(tuple(float(v) for v in row) for row in minimised(outcome.front, names))
    return RunRecord(
        structure=structure,
        optimizer=optimizer,
        index=index,
        x=tuple(outcome.gains.values()),
        J=outcome.J,
        nfev=outcome.nfev,
        nit=outcome.nit,
        history=outcome.history,
        seed=outcome.seed,
        study_seed=int(spec["seed"]),
        hypervolume=outcome.hypervolume,
        front=front,
        seconds=time.perf_counter() - start,
    )


Runner = Callable[[BenchConfig, int, str, int], RunRecord]
"""The signature of :func:`execute` (tests may pass a cheaper one)."""

Tick = Callable[[str], None]
"""Called after every run with a short label of what just finished."""


@dataclass(frozen=True)
class StudyRuns:
    """Every run of a study, the determinism repeats and the wall time.

    Attributes
    ----------
    runs
        ``{(structure, optimizer): [RunRecord, ...]}`` in run order.
    repeats
        ``{(structure, optimizer): RunRecord}``: run 0 executed a second time.
    seconds
        Wall time of the whole study.
    """

    runs: dict[tuple[int, str], list[RunRecord]]
    repeats: dict[tuple[int, str], RunRecord]
    seconds: float


def total_runs(config: BenchConfig) -> int:
    """Return the number of optimiser runs a study executes (repeats included)."""
    return len(config.structures) * len(config.optimizers) * (config.runs + 1)


def run_study(config: BenchConfig, tick: Tick | None = None, runner: Runner = execute) -> StudyRuns:
    """Execute every run of the study, then repeat run 0 of every cell with its seed.

    Parameters
    ----------
    config
        The study.
    tick
        Progress report after every run (the CLI drives a progress bar with it).
    runner
        Executes one run (:func:`execute`).

    Returns
    -------
    StudyRuns
        The runs and the repeats.
    """
    start = time.perf_counter()
    runs: dict[tuple[int, str], list[RunRecord]] = {}
    repeats: dict[tuple[int, str], RunRecord] = {}
    for structure in config.structures:
        for optimizer in config.optimizers:
            cell = (structure, optimizer)
            runs[cell] = []
            for index in range(config.runs):
                runs[cell].append(runner(config, structure, optimizer, index))
                if tick is not None:
                    tick(f"S{structure} {optimizer}")
            repeats[cell] = runner(config, structure, optimizer, 0)
            if tick is not None:
                tick(f"S{structure} {optimizer} repeat")
            log.debug("S%d %s: median J %.6g", structure, optimizer, _median_J(runs[cell]))
    return StudyRuns(runs=runs, repeats=repeats, seconds=time.perf_counter() - start)


def _median_J(records: Sequence[RunRecord]) -> float:
    return float(np.median([r.J for r in records]))
