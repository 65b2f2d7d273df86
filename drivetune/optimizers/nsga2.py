"""NSGA-II: pymoo's ``NSGA2`` behind our driver, through pymoo's ask/tell interface.

The library does the algorithm (binary tournament on rank and crowding, SBX crossover,
polynomial mutation, elitist non-dominated survival with crowding distance, duplicate
elimination); this wrapper makes it obey the project's semantics:

- pymoo draws from its own ``numpy.random.Generator`` seeded with an integer: that integer is
  drawn from the run's generator, so the same run seed gives the same front, bit for bit;
- every population pymoo asks for is scored as one batch through
  :meth:`RunState.evaluate_vectors` (the initial population is iteration 0), which spends the
  budget exactly (the last offspring are truncated to what remains) and keeps the run's
  non-dominated set; the evaluated values go back to pymoo with ``tell``;
- limits are pymoo's own constraint handling: the total normalised violation is one inequality
  constraint ``G = violation <= 0``, so survival and tournaments use pymoo's constraint
  domination (feasible first, then by violation);
- the search runs in the box itself (SBX and polynomial mutation scale with each variable's
  bounds).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState

__all__ = ["Config", "search", "CITATION", "DESCRIPTION", "MULTI_OBJECTIVE"]

DESCRIPTION = "NSGA-II (pymoo), several objectives: the non-dominated set of gains"
CITATION = (
    "Deb, K.; Pratap, A.; Agarwal, S.; Meyarivan, T. A fast and elitist multiobjective genetic "
    "algorithm: NSGA-II. IEEE Trans. Evol. Comput. 2002, 6(2), 182-197. "
    "Blank, J.; Deb, K. pymoo: Multi-Objective Optimization in Python. IEEE Access 2020, 8, "
    "89497-89509."
)
MULTI_OBJECTIVE = True
"""This optimiser needs a problem with several objectives (and only runs such problems)."""


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """NSGA-II parameters (pymoo's defaults, the population excepted)."""

    population_field: ClassVar[str] = "population"

    population: int = option(
        60, "Population size N (also the offspring per generation).", minimum=4,
        maximum=MAX_POPULATION,
    )  # fmt: skip
    crossover_eta: float = option(
        15.0, "Distribution index η_c of the SBX crossover (pymoo's default).", minimum=0.0
    )
    crossover_probability: float = option(
        0.9, "Probability of crossover per mating (pymoo's default).", minimum=0.0, maximum=1.0
    )
    mutation_eta: float = option(
        20.0, "Distribution index η_m of the polynomial mutation (pymoo's default).", minimum=0.0
    )


def _problem(run: RunState, n_obj: int) -> Any:
    from pymoo.core.problem import Problem

    return Problem(n_var=run.dim, n_obj=n_obj, n_ieq_constr=1, xl=run.lower, xu=run.upper)


def _scored(problem: Any, pop: Any, F: np.ndarray, violation: np.ndarray) -> Any:
    """``pop`` with its objective and constraint values set the way pymoo's evaluator does."""
    from pymoo.core.evaluator import Evaluator
    from pymoo.problems.static import StaticProblem

    static = StaticProblem(problem, F=F, G=violation[:, None])
    return Evaluator().eval(static, pop)


def search(run: RunState, config: Config) -> None:
    """Run NSGA-II within ``run``'s budget (module docstring)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.termination import NoTermination
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    algorithm = NSGA2(
        pop_size=config.population,
        crossover=SBX(eta=config.crossover_eta, prob=config.crossover_probability),
        mutation=PM(eta=config.mutation_eta),
    )
    seed = run.library_seed()
    problem = _problem(run, 2)  # n_obj is known after the first batch; set then
    algorithm.setup(
        problem, termination=NoTermination(), seed=seed, verbose=False
    )  # the driver ends it
    while True:
        pop = algorithm.ask()
        X = np.asarray(pop.get("X"), dtype=np.float64)
        F, violation = run.evaluate_vectors(run.clip(X))
        if not run.end_iteration() or F.shape[0] < len(pop):
            return
        problem.n_obj = F.shape[1]
        algorithm.tell(infills=_scored(problem, pop, F, violation))
