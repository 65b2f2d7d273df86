"""The recommended tuner: a CMA-ES global phase, then a bound-constrained L-BFGS-B polish.

Chosen by measurement (``bench/auto_tuner.py``, results in ``bench/results/auto_tuner.txt``):
on the drive problem the optimum sits on the box's walls (``kp`` at its upper bound, on
Structure 3 ``k1`` at its lower one) and J is smooth at the scale of the targets (0.1 %, 0.01 %),
so a gradient method with bounds finishes in a few dozen gradients what an evolution strategy
needs hundreds of generations for. Everything runs in the box normalised to ``[0, 1]^d`` and
every candidate goes through the shared driver, so the budget, history and callback behave as
for every optimiser:

1. **global phase** — CMA-ES (:mod:`drivetune.optimizers.cmaes`, the ``cmaes`` package) from a
   mean drawn in the central ``mean_region`` of the box with step ``sigma0``, for
   ``global_fraction`` of the remaining budget or until the library's ``should_stop()``;
2. **polish** — ``scipy.optimize.minimize(method="L-BFGS-B")`` from the best point found so far,
   bounds ``[0, 1]^d``; each value-and-gradient request is **one batch** of ``d + 1``
   candidates (the point and a forward difference of ``step`` per coordinate, a backward one
   where the forward step would leave the box), i.e. one iteration of the history;
3. when the polish converges (relative decrease below ``polish_ftol``, or its line search
   fails) with budget left, back to 1 with a fresh mean and ``population_growth`` times the
   population (IPOP-style), polishing again; the best point of all phases is the result.

A request whose batch the budget truncates ends the run (the driver already holds the best
point). All randomness comes from ``run.rng`` (means, and the integer seed of each CMA-ES start);
L-BFGS-B is deterministic.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drivetune.optimizers import cmaes
from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState
from drivetune.optimizers.unwind import call_library, score_or_unwind

__all__ = ["Config", "search", "CITATION", "DESCRIPTION"]

DESCRIPTION = (
    "Recommended for the best gains: CMA-ES global phase, then an L-BFGS-B polish with "
    "bounds, restarts, all in one budget"
)
CITATION = (
    "Hansen, N.; Ostermeier, A. Completely Derandomized Self-Adaptation in Evolution "
    "Strategies. Evol. Comput. 2001, 9(2), 159-195. "
    "Auger, A.; Hansen, N. A Restart CMA Evolution Strategy With Increasing Population Size. "
    "IEEE CEC 2005, 1769-1776. "
    "Byrd, R.H.; Lu, P.; Nocedal, J.; Zhu, C. A Limited Memory Algorithm for Bound Constrained "
    "Optimization. SIAM J. Sci. Comput. 1995, 16(5), 1190-1208."
)


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """Parameters of the recommended tuner (in the box normalised to ``[0, 1]^d``)."""

    population: int = option(
        8,
        "CMA-ES population λ of the first global phase (as cmaes' default).",
        minimum=4,
        maximum=MAX_POPULATION,
    )
    sigma0: float = option(
        0.3,
        "CMA-ES initial step size σ0 as a fraction of the box width.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    mean_region: float = option(
        0.6,
        "CMA-ES initial mean drawn uniformly in this central fraction of the box.",
        minimum=0.0,
        maximum=1.0,
    )
    global_fraction: float = option(
        0.3,
        "Share of the remaining budget a global phase may spend before the polish.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    population_growth: int = option(
        2,
        "Each global phase after a converged polish multiplies the population by this.",
        minimum=1,
    )
    polish_ftol: float = option(
        1e-10,
        "L-BFGS-B's ftol: the polish has converged when J falls by less than this, relatively.",
        minimum=0.0,
    )
    step: float = option(
        1e-6,
        "Forward-difference step of the polish's gradient, as a fraction of the box width.",
        exclusive_minimum=0.0,
        maximum=0.1,
    )


def _global_phase(run: RunState, config: Config, until: int, population: int) -> bool:
    """CMA-ES until ``should_stop()`` or the next generation would pass ``until`` evaluations.

    Returns False when the run is over (budget spent or the callback stopped it).
    """
    strategy = cmaes.new_strategy(
        run, population=population, sigma0=config.sigma0, mean_region=config.mean_region
    )
    while True:
        unit = np.array([strategy.ask() for _ in range(strategy.population_size)])
        scores = run.evaluate(cmaes.to_box(run, unit))
        if not run.end_iteration():
            return False
        strategy.tell([(u, float(f)) for u, f in zip(unit, scores, strict=True)])
        if strategy.should_stop() or run.nfev + strategy.population_size > until:
            return True


def _polish(run: RunState, config: Config) -> bool:
    """L-BFGS-B from the best point so far; False when the run is over."""
    from scipy.optimize import minimize as scipy_minimize  # here: the API starts without it

    start = (run.best_x - run.lower) / run.width
    d = run.dim
    h = config.step

    def value_and_gradient(u: np.ndarray) -> tuple[float, np.ndarray]:
        u = np.clip(u, 0.0, 1.0)
        steps = np.where(u + h <= 1.0, h, -h)
        points = np.repeat(u[None, :], d + 1, axis=0)
        points[1:][np.arange(d), np.arange(d)] += steps
        f = score_or_unwind(run, cmaes.to_box(run, points))
        return float(f[0]), (f[1:] - f[0]) / steps

    finished, _ = call_library(
        scipy_minimize,
        value_and_gradient,
        start,
        jac=True,
        method="L-BFGS-B",
        bounds=[(0.0, 1.0)] * d,
        options={"maxiter": 10**6, "maxfun": 10**6, "ftol": config.polish_ftol, "gtol": 0.0},
    )
    return finished


def search(run: RunState, config: Config) -> None:
    """Global CMA-ES phase, then L-BFGS-B polishes the best point; repeat while budget is left."""
    population = config.population
    while True:
        until = run.nfev + max(int(config.global_fraction * run.remaining), population)
        if not _global_phase(run, config, until, population):
            return
        population *= config.population_growth
        if run.remaining < run.dim + 1:
            continue
        if not _polish(run, config):
            return
