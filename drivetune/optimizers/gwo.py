"""Grey wolf optimiser, as published.

Mirjalili, S.; Mirjalili, S. M.; Lewis, A. Grey Wolf Optimizer. *Advances in Engineering
Software* 2014, 69, 46–61.

Per iteration ``t`` of the ``T`` the budget allows, ``a`` falls linearly from 2 (``t = 1``) to 0
(``t = T``). For each leader ``k`` in order α, β, δ — the three best candidates found so far —
draw ``r1`` then ``r2 ~ U(0, 1)`` per wolf and per dimension and form

    A = 2a·r1 − a,   C = 2·r2,   D = |C·X_k − X|,   X_k' = X_k − A·D;

every wolf moves to ``(X_α' + X_β' + X_δ') / 3``, clipped to the box. Wolves keep no memory;
the leaders are the archive of the best three evaluations (ties keep the earlier one).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState, linear_schedule

__all__ = ["Config", "search", "CITATION", "DESCRIPTION"]

DESCRIPTION = "Grey wolf optimiser (alpha, beta, delta leaders; a linearly 2 -> 0)"
CITATION = (
    "Mirjalili, S.; Mirjalili, S.M.; Lewis, A. Grey Wolf Optimizer. "
    "Adv. Eng. Softw. 2014, 69, 46-61. https://doi.org/10.1016/j.advengsoft.2013.12.007"
)

_LEADERS = 3


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """GWO parameters."""

    population: int = option(
        30,
        "Pack size (wolves evaluated per iteration).",
        minimum=_LEADERS,
        maximum=MAX_POPULATION,
    )
    a_start: float = option(2.0, "Value of a at the first update.", minimum=0.0)
    a_end: float = option(0.0, "Value of a at the last update the budget allows.", minimum=0.0)


def search(run: RunState, config: Config) -> None:
    """Run GWO in ``run`` (see the module docstring for the equations)."""
    iterations = run.planned_iterations(config.population)
    x = run.uniform(config.population)
    f = run.evaluate(x)
    order = np.argsort(f, kind="stable")[:_LEADERS]
    leaders, leaders_f = x[order], f[order]
    while run.end_iteration():
        a = linear_schedule(config.a_start, config.a_end, run.iteration, iterations)
        moved = np.zeros_like(x)
        for leader in leaders:
            r1 = run.rng.random(x.shape)
            r2 = run.rng.random(x.shape)
            A = 2.0 * a * r1 - a
            C = 2.0 * r2
            moved += leader - A * np.abs(C * leader - x)
        x = run.clip(moved / _LEADERS)
        f = run.evaluate(x)
        pool_x = np.concatenate([leaders, x])
        pool_f = np.concatenate([leaders_f, f])
        order = np.argsort(pool_f, kind="stable")[:_LEADERS]
        leaders, leaders_f = pool_x[order], pool_f[order]
