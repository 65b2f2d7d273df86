"""Seeded, budgeted optimisers behind one interface: BiOA, PSO, GWO, DE, random search, CMA-ES
and ``auto`` (the recommended tuner: CMA-ES, then an L-BFGS-B polish).

Every optimiser minimises a *batch* objective ``(n, d) -> (n,)`` over a box within an evaluation
budget, draws its randomness only from the ``numpy.random.Generator`` it is given, and reports
through one per-iteration callback that can stop it::

    import numpy as np
    from drivetune.optimizers import Budget, minimize

    result = minimize("bioa", objective, [(0, 30), (0, 300)], budget=Budget(2000),
                      rng=np.random.default_rng(1), config={"population": 20})

:data:`REGISTRY` lists the optimisers with their description, citation and configuration
schema: the built-ins and the plugins of the entry-point group ``drivetune.optimizers``
(:mod:`drivetune.optimizers.plugins`, the :class:`Optimizer` protocol). numpy, scipy and the
``cmaes`` package only.
"""

from __future__ import annotations

from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig
from drivetune.optimizers.driver import (
    Budget,
    Constrained,
    MultiObjective,
    OptimizationResult,
    Progress,
    WithLimits,
)
from drivetune.optimizers.errors import OptimizerError
from drivetune.optimizers.plugins import ENTRY_POINT_GROUP, Optimizer
from drivetune.optimizers.registry import (
    REGISTRY,
    RegisteredOptimizer,
    get_optimizer,
    load_plugins,
    minimize,
    parse_config_overrides,
)

__all__ = [
    "MAX_POPULATION",
    "ENTRY_POINT_GROUP",
    "Optimizer",
    "load_plugins",
    "Budget",
    "Constrained",
    "WithLimits",
    "MultiObjective",
    "Progress",
    "OptimizationResult",
    "OptimizerError",
    "RegisteredOptimizer",
    "OptimizerConfig",
    "REGISTRY",
    "get_optimizer",
    "minimize",
    "parse_config_overrides",
]
