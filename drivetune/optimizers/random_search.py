"""Uniform random search: a baseline that any optimiser worth running must beat.

Every iteration draws ``batch_size`` points uniformly in the box and scores them as one batch;
the best point ever scored is the result.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState

__all__ = ["Config", "search", "CITATION", "DESCRIPTION"]

DESCRIPTION = "Uniform random search in the box (baseline)"
CITATION = (
    "Brooks, S.H. A discussion of random methods for seeking maxima. "
    "Operations Research 1958, 6(2), 244-251."
)


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """Random-search parameters."""

    population_field: ClassVar[str] = "batch_size"

    batch_size: int = option(
        50, "Points drawn and evaluated per iteration.", minimum=1, maximum=MAX_POPULATION
    )


def search(run: RunState, config: Config) -> None:
    """Draw and score uniform batches until the budget is spent or the callback stops."""
    run.evaluate(run.uniform(config.batch_size))
    while run.end_iteration():
        run.evaluate(run.uniform(config.batch_size))
