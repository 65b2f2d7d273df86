"""Birch-inspired Optimization Algorithm (BiOA) — a reconstruction.

Malarczyk, M.; Katsura, S.; Kaminski, M.; Szabat, K. A Novel Meta-Heuristic Algorithm Based on
Birch Succession in the Optimization of an Electric Drive with a Flexible Shaft. *Energies*
2024, 17(16), 4104. Only the pseudocode reprinted as Algorithm 1 by Kahsay et al. (*Energies*
2026, 19(1), 32) is available here, so this module is a **reconstruction**: it follows
Algorithm 1 step by step, and every quantity Algorithm 1 names but does not define is an
explicit :class:`Config` field.

Two readings are offered. The defaults of :class:`Config` are **tuned**: chosen by the ablation
below on shifted test functions. :data:`PAPER_READING` is the **paper reading**: every choice
Algorithm 1 makes explicit taken as printed, every draw it leaves open taken as ``rand(0, 1)``
(the only distribution it names). The repeatability benchmark runs it as ``bioa:paper``
(:mod:`drivetune.optimizers.presets`), beside the other optimisers at their published defaults.

Algorithm 1, as implemented
---------------------------
Initialisation: ``P`` specimens uniform in the box, scored; the seed production rate ``sr`` is
drawn once per run, ``sr ~ U(seed_rate_min, seed_rate_max)``. Then, per iteration:

1. *Seed propagation.* Every specimen ``X_i`` casts one seed by a Lévy flight (Mantegna, see
   :mod:`drivetune.optimizers.levy`) ``seed = X_i + M ⊙ w·s ⊙ S``: ``s`` the Lévy steps
   (``levy_beta``), ``w`` the *seed weight*, ``S`` the step reference (``seed_step_reference``:
   the box width, or ``|X_i − X_best|`` as in cuckoo search), ``M`` a 0/1 mask whose entries are
   1 with probability ``sr`` (at least one per seed) — the *seed production rate* is the share of
   coordinates a seed changes. The seed is clipped to the box and scored; the specimen is a
   *tree* when its seed improves on it (the specimen moves to the seed) and a *bush* otherwise
   (it stays).
2. *Sprouting and growth.* Euclidean distances ``r_i = ||X_i − X_best||``; the weather
   adaptation ``P1_i`` (``weather``: ``U(0, weather_max)`` per specimen, or that times
   ``r_i / max r``); the growth factor ``l ~ U(growth_factor_min, growth_factor_max)`` per
   specimen and coordinate; the growth rule (``growth_rule``):

   - ``"literal"``:    ``X ← X + P1·|l·X_best − X|`` (as printed);
   - ``"attraction"``: ``X ← X + P1·(l·X_best − X)``;
   - ``"step"``:       ``X ← X + P1·l·(X_best − X)``,

   clipped, scored, and kept always or only when better (``growth_acceptance``). ``X_best`` is
   the best point found so far.

Known weaknesses of the literal rule (MODEL.md §12): with ``P1 > 0`` the absolute value only
ever moves coordinates upward, and scaling ``X_best`` by a random ``l`` (literal and
``"attraction"``) pulls toward ``l·X_best``, i.e. toward the origin for ``l < 1`` — which makes
origin-centred test functions look deceptively easy. ``"step"`` lets ``l`` scale the move
toward ``X_best`` instead, with no preferred point. Defaults were therefore chosen on *shifted*
functions only (:mod:`drivetune.optimizers.benchmarks`).

How the defaults were chosen: by an ablation on shifted test functions, whose command, table
and conclusions are in ``docs/how-it-works/optimizers.md`` ("How BiOA's defaults were chosen").
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState
from drivetune.optimizers.levy import levy_steps

__all__ = ["Config", "search", "CITATION", "DESCRIPTION", "PAPER_READING"]

DESCRIPTION = (
    "Birch-inspired Optimization Algorithm (reconstruction of Algorithm 1: Lévy seed "
    "propagation, tree/bush classification, sprouting and growth)"
)
CITATION = (
    "Malarczyk, M.; Katsura, S.; Kaminski, M.; Szabat, K. A Novel Meta-Heuristic Algorithm "
    "Based on Birch Succession in the Optimization of an Electric Drive with a Flexible Shaft. "
    "Energies 2024, 17(16), 4104. https://doi.org/10.3390/en17164104. Pseudocode as reprinted "
    "in Kahsay, A. et al., Energies 2026, 19(1), 32 (Algorithm 1); reconstructed where the "
    "pseudocode is silent."
)


MAX_GROWTH = 100.0
"""Largest size of the growth factor l and of the weather P1: a specimen grown that far past
the best point is clipped to the box's walls whatever the factor, and factors near the float
range overflow to NaN (a candidate that is not a number)."""


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """BiOA parameters; every field beyond ``population`` is a reconstruction choice."""

    population: int = option(
        20,
        "Population size P (seeds, then grown specimens, per iteration).",
        minimum=2,
        maximum=MAX_POPULATION,
    )
    seed_weight: float = option(
        0.05,
        "Seed weight w: multiplier of the Lévy step (relative to seed_step_reference).",
        exclusive_minimum=0.0,
    )
    seed_step_reference: Literal["box", "best"] = option(
        "box",
        "Scale S of a seed's Lévy flight: the box width ('box') or |X_i - X_best| ('best'; "
        "the best specimen's seed then stays put).",
    )
    levy_beta: float = option(
        1.5,
        "Stability index beta of the Mantegna Lévy steps.",
        exclusive_minimum=0.0,
        exclusive_maximum=2.0,
    )
    seed_rate_min: float = option(
        0.1,
        "Lower end of the seed production rate sr, drawn once per run.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    seed_rate_max: float = option(
        0.3,
        "Upper end of the seed production rate sr (share of coordinates a seed changes).",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    growth_rule: Literal["literal", "attraction", "step"] = option(
        "step",
        "Growth update: 'literal' X + P1*|l*Xbest - X|, 'attraction' X + P1*(l*Xbest - X), "
        "'step' X + P1*l*(Xbest - X).",
    )
    growth_factor_min: float = option(
        0.0,
        "Lower end of the growth factor l (per coordinate).",
        minimum=-MAX_GROWTH,
        maximum=MAX_GROWTH,
    )
    growth_factor_max: float = option(
        2.0,
        "Upper end of the growth factor l (per coordinate).",
        minimum=-MAX_GROWTH,
        maximum=MAX_GROWTH,
    )
    weather: Literal["random", "distance"] = option(
        "random",
        "Weather adaptation P1: U(0, weather_max) per specimen ('random'), or that times the "
        "specimen's distance to X_best over the largest such distance ('distance').",
    )
    weather_max: float = option(2.0, "Upper end of P1.", exclusive_minimum=0.0, maximum=MAX_GROWTH)
    growth_acceptance: Literal["greedy", "always"] = option(
        "greedy", "Keep a grown specimen only when it improves ('greedy') or always ('always')."
    )

    def check(self) -> None:
        self.require_ordered("seed_rate_min", "seed_rate_max")
        self.require_ordered("growth_factor_min", "growth_factor_max")


PAPER_READING: dict[str, str | float] = {
    "growth_rule": "literal",
    "growth_acceptance": "always",
    "weather": "distance",
    "weather_max": 1.0,
    "growth_factor_min": 0.0,
    "growth_factor_max": 1.0,
    "seed_rate_min": 0.01,
    "seed_rate_max": 1.0,
}
"""BiOA as Algorithm 1 reads, as overrides of :class:`Config` (the benchmark's ``bioa:paper``).

- ``growth_rule="literal"``: ``X ← X + P1·|l·X_best − X|``, the update as printed;
- ``growth_acceptance="always"``: Algorithm 1 assigns the grown position without a test;
- ``weather="distance"``: it computes the Euclidean distances right before it applies P1, the
  only use it gives them, so P1 scales with the distance to ``X_best``;
- ``weather_max=1``, ``l ~ U(0, 1)``: P1 and l are drawn as ``rand(0, 1)``, the only draw it
  writes out (the initialisation);
- ``sr ~ U(0.01, 1)``: "draw seed production rate sr", ``rand(0, 1)`` with a floor of 0.01
  because the rate must be positive (below ``1/d`` a seed changes one coordinate anyway).

The population (20), the Lévy index (1.5, Mantegna's usual value) and the seed weight (0.05 box
widths) stay at the tuned defaults: Algorithm 1 names them without a value.
"""


def _propagate_seeds(run: RunState, config: Config, x: np.ndarray, seed_rate: float) -> np.ndarray:
    """Step 1: one Lévy-flight seed per specimen, clipped to the box."""
    n, d = x.shape
    steps = levy_steps(run.rng, (n, d), config.levy_beta)
    mask = run.rng.random((n, d)) < seed_rate
    mask[np.arange(n), run.rng.integers(0, d, size=n)] = True
    if config.seed_step_reference == "box":
        reference = np.broadcast_to(run.width, x.shape)
    else:
        reference = np.abs(x - run.best_x)
    return run.clip(x + mask * config.seed_weight * steps * reference)


def _grow(run: RunState, config: Config, x: np.ndarray) -> np.ndarray:
    """Step 2: sprouting and growth toward the best point so far, clipped to the box."""
    n, d = x.shape
    best = run.best_x
    p1 = config.weather_max * np.asarray(run.rng.random(n))
    if config.weather == "distance":
        distance = np.linalg.norm(x - best, axis=1)
        p1 = p1 * distance / max(float(distance.max()), np.finfo(float).tiny)
    span = config.growth_factor_max - config.growth_factor_min
    growth = config.growth_factor_min + span * run.rng.random((n, d))
    p1 = p1[:, None]
    if config.growth_rule == "literal":
        moved = x + p1 * np.abs(growth * best - x)
    elif config.growth_rule == "attraction":
        moved = x + p1 * (growth * best - x)
    else:
        moved = x + p1 * growth * (best - x)
    return run.clip(moved)


def search(run: RunState, config: Config) -> None:
    """Run BiOA in ``run`` (see the module docstring for the steps)."""
    seed_rate = run.rng.uniform(config.seed_rate_min, config.seed_rate_max)
    x = run.uniform(config.population)
    f = run.evaluate(x)
    while run.end_iteration():
        seeds = _propagate_seeds(run, config, x, seed_rate)
        seed_f = run.evaluate(seeds)
        tree = seed_f < f
        x[tree], f[tree] = seeds[tree], seed_f[tree]

        grown = _grow(run, config, x)
        grown_f = run.evaluate(grown)
        keep = grown_f < f if config.growth_acceptance == "greedy" else np.isfinite(grown_f)
        x[keep], f[keep] = grown[keep], grown_f[keep]
