"""Particle swarm optimisation: inertia-weight and constriction forms.

Per iteration, with ``r1, r2 ~ U(0, 1)`` drawn per particle and per dimension (first all of
``r1``, then all of ``r2``), personal bests ``p`` and the swarm's best ``g``:

- ``variant="inertia"`` (Shi & Eberhart 1998):
  ``v ← w·v + c1·r1·(p − x) + c2·r2·(g − x)``, ``w`` falling linearly from ``w_start``
  (first update) to ``w_end`` (last update the budget allows); ``c1 = c2 = 2`` by default.
- ``variant="constriction"`` (Clerc & Kennedy 2002):
  ``v ← χ·(v + c1·r1·(p − x) + c2·r2·(g − x))``, ``χ = 2 / |2 − φ − sqrt(φ² − 4φ)|`` with
  ``φ = c1 + c2 > 4``; ``c1 = c2 = 2.05`` by default, giving ``χ = 0.72984``.

Then every velocity component is clamped to ``±velocity_clamp·(hi − lo)``, ``x ← x + v``, and the
boundary rule is *absorbing*: a coordinate that leaves the box is clipped onto the wall and its
velocity component is set to zero. Velocities start at zero; positions start uniform in the box.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState, linear_schedule
from drivetune.optimizers.errors import OptimizerError

__all__ = ["Config", "search", "constriction_factor", "CITATION", "DESCRIPTION"]

DESCRIPTION = "Particle swarm optimisation (inertia-weight or constriction form)"
CITATION = (
    "Shi, Y.; Eberhart, R. A modified particle swarm optimizer. IEEE ICEC 1998, 69-73. "
    "Clerc, M.; Kennedy, J. The particle swarm - explosion, stability, and convergence in a "
    "multidimensional complex space. IEEE Trans. Evol. Comput. 2002, 6(1), 58-73."
)

_DEFAULT_C = {"inertia": 2.0, "constriction": 2.05}


def constriction_factor(phi: float) -> float:
    """Clerc & Kennedy's χ for ``φ = c1 + c2 > 4`` (``χ(4.1) = 0.72984``)."""
    return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """PSO parameters; ``c1``/``c2`` left ``None`` take the chosen variant's published values."""

    population: int = option(
        30, "Swarm size (particles evaluated per iteration).", minimum=2, maximum=MAX_POPULATION
    )
    variant: Literal["inertia", "constriction"] = option(
        "constriction",
        "Velocity update: 'inertia' (Shi & Eberhart 1998, w linearly w_start -> w_end) or "
        "'constriction' (Clerc & Kennedy 2002, chi from c1 + c2).",
    )
    c1: float | None = option(
        None,
        "Cognitive acceleration c1 (pull to the personal best); None: 2.0 (inertia), "
        "2.05 (constriction).",
        minimum=0.0,
    )
    c2: float | None = option(
        None,
        "Social acceleration c2 (pull to the swarm best); None: 2.0 (inertia), "
        "2.05 (constriction).",
        minimum=0.0,
    )
    w_start: float = option(
        0.9, "Inertia weight at the first update (variant 'inertia').", minimum=0.0
    )
    w_end: float = option(
        0.4, "Inertia weight at the last update (variant 'inertia').", minimum=0.0
    )
    velocity_clamp: float = option(
        0.5,
        "Velocity limit per dimension as a fraction of the box width (|v| <= clamp*(hi - lo)).",
        exclusive_minimum=0.0,
    )

    def check(self) -> None:
        c1, c2 = self.accelerations
        if self.variant == "constriction" and c1 + c2 <= 4.0:
            raise OptimizerError(
                "c1", f"the constriction form needs c1 + c2 > 4, got c1 + c2 = {c1 + c2}"
            )

    @property
    def accelerations(self) -> tuple[float, float]:
        """``(c1, c2)`` with the variant's defaults filled in."""
        default = _DEFAULT_C[self.variant]
        return (
            default if self.c1 is None else self.c1,
            default if self.c2 is None else self.c2,
        )


def search(run: RunState, config: Config) -> None:
    """Run PSO in ``run`` (see the module docstring for the equations)."""
    c1, c2 = config.accelerations
    chi = constriction_factor(c1 + c2) if config.variant == "constriction" else 1.0
    v_max = config.velocity_clamp * run.width
    iterations = run.planned_iterations(config.population)

    x = run.uniform(config.population)
    f = run.evaluate(x)
    v = np.zeros_like(x)
    p, p_f = x.copy(), f.copy()
    while run.end_iteration():
        g = p[np.argmin(p_f)]
        r1 = run.rng.random(x.shape)
        r2 = run.rng.random(x.shape)
        pull = c1 * r1 * (p - x) + c2 * r2 * (g - x)
        if config.variant == "inertia":
            w = linear_schedule(config.w_start, config.w_end, run.iteration, iterations)
            v = w * v + pull
        else:
            v = chi * (v + pull)
        v = np.clip(v, -v_max, v_max)
        moved = x + v
        outside = (moved < run.lower) | (moved > run.upper)
        x = run.clip(moved)
        v[outside] = 0.0
        f = run.evaluate(x)
        better = f < p_f
        p[better], p_f[better] = x[better], f[better]
