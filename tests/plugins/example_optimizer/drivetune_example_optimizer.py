"""A (1+lambda) evolution strategy with the 1/5th success rule, as a drivetune plugin.

The module satisfies :class:`drivetune.optimizers.Optimizer`: ``DESCRIPTION``, ``CITATION``,
``Config`` and ``search(run, config)`` over the shared driver (``run.rng`` the only randomness,
``run.evaluate`` whole populations, ``run.end_iteration()`` after each).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from drivetune.optimizers.config import OptimizerConfig, option
from drivetune.optimizers.driver import RunState

DESCRIPTION = "(1+lambda) evolution strategy with the 1/5th success rule (example plugin)"
CITATION = (
    "Rechenberg, I. Evolutionsstrategie: Optimierung technischer Systeme nach Prinzipien der "
    "biologischen Evolution. Frommann-Holzboog, 1973."
)


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """Evolution-strategy parameters."""

    population_field: ClassVar[str] = "offspring"

    offspring: int = option(
        12, "Offspring lambda drawn around the parent per iteration.", minimum=1
    )
    sigma: float = option(
        0.2, "Initial mutation step as a fraction of each bound's width.", exclusive_minimum=0.0
    )


def search(run: RunState, config: Config) -> None:
    """Start from the best of a uniform population; mutate the parent, keep the best."""
    population = run.uniform(config.offspring)
    values = run.evaluate(population)
    best = int(np.argmin(values))
    parent, parent_f = population[best].copy(), float(values[best])
    sigma = config.sigma
    while run.end_iteration():
        step = sigma * run.width * run.rng.standard_normal((config.offspring, run.dim))
        children = run.clip(parent + step)
        values = run.evaluate(children)
        best = int(np.argmin(values))
        success = float(values[best]) < parent_f
        if success:
            parent, parent_f = children[best].copy(), float(values[best])
        sigma *= 1.5 if success else 1.5 ** (-0.25)
