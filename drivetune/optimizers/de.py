"""Differential evolution: ``scipy.optimize.differential_evolution`` behind our driver.

SciPy does the evolution (mutation, crossover, selection, its own bounds repair); this wrapper
makes it obey the project's semantics:

- the population is exactly ``population`` candidates, initialised from ``run.rng`` (Latin
  hypercube or uniform) and passed as scipy's ``init`` array;
- ``vectorized=True``, ``updating='deferred'``: scipy hands over a whole generation as an array of
  shape ``(d, S)``, which is transposed to our ``(S, d)`` and scored through
  :meth:`RunState.evaluate` (truncated to the remaining budget, rows beyond it scoring ``+inf``
  so scipy rejects them);
  every generation is one iteration of the history, the initial population is iteration 0;
- the run's ``Generator`` itself is scipy's ``rng``, so all randomness comes from it;
- ``polish=False`` (a local polish would spend evaluations outside the budget);
- ``maxiter`` is the number of generations the budget allows, and a hard guard ends the run:
  when the budget is spent or the callback asks to stop, the objective wrapper unwinds scipy
  (:mod:`drivetune.optimizers.unwind`; the driver already holds the best point and the history);
- scipy's ``tol``/``atol`` convergence test is kept as configuration but off by default, so
  optimisers compared at one budget all spend it.

Candidates scipy sends are clipped to the box before scoring: its ``[0, 1]`` → box scaling can
overshoot a bound by one ulp.

scipy's ``optimize`` and ``stats`` are imported inside the functions that use them, so importing
the registry (as the web application does) does not load them.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState
from drivetune.optimizers.unwind import call_library, score_or_unwind

__all__ = ["Config", "search", "CITATION", "DESCRIPTION"]

DESCRIPTION = "Differential evolution (scipy.optimize.differential_evolution, vectorised)"
CITATION = (
    "Storn, R.; Price, K. Differential Evolution - A Simple and Efficient Heuristic for Global "
    "Optimization over Continuous Spaces. J. Global Optim. 1997, 11, 341-359. "
    "Virtanen, P. et al. SciPy 1.0. Nat. Methods 2020, 17, 261-272."
)

Strategy = Literal[
    "best1bin",
    "best1exp",
    "rand1bin",
    "rand1exp",
    "rand2bin",
    "rand2exp",
    "randtobest1bin",
    "randtobest1exp",
    "currenttobest1bin",
    "currenttobest1exp",
    "best2bin",
    "best2exp",
]


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """Differential-evolution parameters (names and defaults follow scipy where it has them)."""

    population: int = option(
        30,
        "Population size S (scipy needs S >= 5; evaluated per generation).",
        minimum=5,
        maximum=MAX_POPULATION,
    )
    strategy: Strategy = option("best1bin", "scipy's mutation/crossover strategy.")
    mutation_min: float = option(
        0.5, "Lower end of the dithered differential weight F (scipy `mutation`).", minimum=0.0
    )
    mutation_max: float = option(
        1.0, "Upper end of the dithered F; equal to mutation_min for a constant F.", maximum=2.0
    )
    recombination: float = option(0.7, "Crossover probability CR.", minimum=0.0, maximum=1.0)
    init: Literal["latinhypercube", "random"] = option(
        "latinhypercube", "Initial population: Latin hypercube or uniform, drawn from rng."
    )
    tol: float = option(
        0.0, "scipy's relative convergence tolerance (0: spend the whole budget).", minimum=0.0
    )
    atol: float = option(
        0.0, "scipy's absolute convergence tolerance (0: spend the whole budget).", minimum=0.0
    )

    def check(self) -> None:
        self.require_ordered("mutation_min", "mutation_max")


def _initial_population(run: RunState, config: Config) -> np.ndarray:
    if config.init == "latinhypercube":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=run.dim, rng=run.rng).random(config.population)
        return run.clip(run.lower + unit * run.width)
    return run.uniform(config.population)


def search(run: RunState, config: Config) -> None:
    """Run scipy's differential evolution within ``run``'s budget."""
    from scipy.optimize import differential_evolution

    def score_generation(x_by_column: np.ndarray) -> np.ndarray:
        return score_or_unwind(run, run.clip(x_by_column.T))

    mutation: float | tuple[float, float] = (
        config.mutation_min
        if config.mutation_min == config.mutation_max
        else (config.mutation_min, config.mutation_max)
    )
    finished, outcome = call_library(
        differential_evolution,
        score_generation,
        np.column_stack([run.lower, run.upper]),
        strategy=config.strategy,
        maxiter=run.planned_iterations(config.population),
        popsize=1,  # ignored: init is an array
        tol=config.tol,
        atol=config.atol,
        mutation=mutation,
        recombination=config.recombination,
        rng=run.rng,
        polish=False,
        init=_initial_population(run, config),
        updating="deferred",
        vectorized=True,
    )
    if finished and outcome is not None:
        run.stop(f"scipy finished before the budget: {outcome.message}")
