"""CMA-ES with IPOP restarts: the ``cmaes`` package's ``CMA`` behind our driver.

The library does the evolution strategy (sampling from ``N(m, σ²C)``, weighted recombination,
cumulative step-size adaptation, rank-one and rank-μ covariance updates, its termination tests);
this wrapper makes it obey the project's semantics:

- the search runs in the box normalised to ``[0, 1]^d`` (``u = (x − lo) / (hi − lo)``), so one
  ``sigma0`` suits dimensions whose widths differ by orders of magnitude, and ``[0, 1]^d`` is
  the library's ``bounds`` (it resamples a candidate outside them, then clips);
- every generation of ``population`` candidates is one iteration of the history, scored as one
  batch through :meth:`RunState.evaluate` (the initial mean is not evaluated; the first
  generation is iteration 0). The last generation is truncated to the remaining budget like
  every optimiser's;
- the initial mean is drawn uniformly in the central ``mean_region`` fraction of the box, the
  initial step size is ``sigma0`` (a fraction of the box width);
- IPOP (Auger & Hansen 2005): when the library's ``should_stop()`` reports convergence and budget
  is left, the strategy restarts from a fresh mean with ``population_growth`` times the
  population, up to ``max_restarts`` times (then the run ends, message naming the convergence);
- the library draws from its own ``numpy.random.RandomState``: each (re)start seeds it with an
  integer drawn from the run's generator, so all randomness derives from ``run.rng`` and the
  global numpy state is never touched.

The library's default population is ``4 + ⌊3 ln d⌋`` (its eq. 48): 8 for the drive's four- and
five-gain structures, which is this configuration's default. It is an explicit field because a
study's smallest budget (one population) is checked before the dimension is known.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState

if TYPE_CHECKING:
    from cmaes import CMA

__all__ = ["Config", "search", "CITATION", "DESCRIPTION"]

DESCRIPTION = "CMA-ES with IPOP restarts (the cmaes package), in the box normalised to [0, 1]^d"
CITATION = (
    "Hansen, N.; Ostermeier, A. Completely Derandomized Self-Adaptation in Evolution "
    "Strategies. Evol. Comput. 2001, 9(2), 159-195. "
    "Auger, A.; Hansen, N. A Restart CMA Evolution Strategy With Increasing Population Size. "
    "IEEE CEC 2005, 1769-1776. "
    "Nomura, M.; Shibata, M. cmaes: A Simple yet Practical Python Library for CMA-ES. "
    "arXiv:2402.01373, 2024."
)


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """CMA-ES parameters (in the normalised box ``[0, 1]^d``)."""

    population: int = option(
        8,
        "Population λ of the first start (candidates per generation); 8 is the cmaes "
        "library's default 4 + floor(3 ln d) for d = 4 and 5 (the drive's structures).",
        minimum=4,
        maximum=MAX_POPULATION,
    )
    sigma0: float = option(
        0.3,
        "Initial step size σ0 as a fraction of the box width (the box is normalised to [0, 1]).",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    mean_region: float = option(
        0.6,
        "Initial mean m0 (and every restart's) drawn uniformly in the central fraction "
        "mean_region of the box; 0: the box centre.",
        minimum=0.0,
        maximum=1.0,
    )
    max_restarts: int = option(
        9,
        "IPOP restarts after the library's should_stop() reports convergence with budget left "
        "(0: a single start).",
        minimum=0,
    )
    population_growth: int = option(
        2, "IPOP factor: each restart multiplies the population by this.", minimum=1
    )


def draw_mean(run: RunState, region: float) -> np.ndarray:
    """A start point in the normalised box, uniform in its central ``region`` fraction."""
    return 0.5 + region * (run.rng.random(run.dim) - 0.5)


def to_box(run: RunState, unit: np.ndarray) -> np.ndarray:
    """Map normalised candidates ``(n, d)`` in ``[0, 1]^d`` into the box (clipped: one ulp)."""
    return run.clip(run.lower + unit * run.width)


def new_strategy(run: RunState, *, population: int, sigma0: float, mean_region: float) -> CMA:
    """A fresh ``CMA`` in ``[0, 1]^d``, its mean and its generator's seed drawn from ``run.rng``."""
    from cmaes import CMA  # here: the package loads scipy.optimize (the API starts without it)

    mean = draw_mean(run, mean_region)
    seed = run.library_seed()
    return CMA(
        mean=mean,
        sigma=sigma0,
        bounds=np.tile([0.0, 1.0], (run.dim, 1)),
        seed=seed,
        population_size=population,
    )


def search(run: RunState, config: Config) -> None:
    """Run CMA-ES with IPOP restarts within ``run``'s budget."""
    population = config.population
    for _ in range(config.max_restarts + 1):
        strategy = new_strategy(
            run, population=population, sigma0=config.sigma0, mean_region=config.mean_region
        )
        while True:
            unit = np.array([strategy.ask() for _ in range(strategy.population_size)])
            scores = run.evaluate(to_box(run, unit))
            if not run.end_iteration():
                return
            strategy.tell([(u, float(f)) for u, f in zip(unit, scores, strict=True)])
            if strategy.should_stop():
                break
        population *= config.population_growth
    run.stop(
        f"converged after {config.max_restarts} restart(s) (cmaes should_stop) "
        "before the budget was spent"
    )
