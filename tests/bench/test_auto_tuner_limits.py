"""``bench/auto_tuner.py`` scores a problem with limits as the service's runs do.

The service's objective (``drivetune.jobs.chunks.chunked_objective``) returns ``Constrained``
scores under a problem's ``"limits"``, which the optimisers rank feasibility-first; the
benchmark once scored through ``Problem.batch_objective``, which ignores them, so a suite
variant with limits was silently tuned and judged unconstrained.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.auto_tuner import run_once
from drivetune.engine import Problem

UNREACHABLE = {"structure": 1, "limits": {"shaft_torque_peak": 1e-6}}
"""A shaft-torque peak no gains meet: every candidate is infeasible."""


@pytest.mark.parametrize("name", ["cmaes", "auto", "tpe"])
def test_an_infeasible_run_scores_above_every_feasible_j(name: str) -> None:
    problem = Problem.from_dict(UNREACHABLE)
    value = run_once(problem, name, 24, np.random.default_rng(0), {})
    assert value > 2.0 * problem.penalty + 1.0  # the ranking value: offset + violation


def test_a_reachable_limit_is_met_by_the_run_s_best_gains() -> None:
    free = Problem.from_dict({"structure": 1})
    unconstrained = run_once(free, "cmaes", 200, np.random.default_rng(0), {})
    bound = Problem.from_dict({"structure": 1, "limits": {"overshoot": 0.0}})
    constrained = run_once(bound, "cmaes", 200, np.random.default_rng(0), {})
    assert constrained < bound.penalty  # feasible gains found: J, not a ranking offset
    assert constrained != unconstrained  # the limit changed the run
