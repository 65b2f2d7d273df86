"""``metrics.bench_objective``: the nominal terms of eq. (23), as the kernel scores them."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.metrics import bench_objective
from drivetune.engine.parameters import ObjectiveWeights, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import gains_vector, simulate

GAINS = {"kp": 30.0, "ki": 146.1, "k1": 0.3229, "k4": 0.01129}


def test_it_is_the_kernels_objective_without_the_robust_terms() -> None:
    scenario = Scenario(horizon=0.6, load_time=0.3)
    nominal_only = ObjectiveWeights(robust_motor=0.0, robust_load=0.0, effort_robust=0.0)
    problem = Problem(structure=1, scenario=scenario, weights=nominal_only)
    kernel = problem.evaluate(gains_vector(1, GAINS)[None, :])
    response = simulate(1, GAINS, scenario=scenario)
    ours = bench_objective(
        response.wref,
        response.omega_motor[0],
        response.omega_load[0],
        response.torque_motor[0],
        response.load,
    )
    assert kernel.stable[0]
    assert ours == pytest.approx(float(kernel.J[0]), rel=1e-12)


def test_it_weights_tracking_torsion_and_effort() -> None:
    wref = np.ones(4)
    w1 = np.array([0.0, 0.5, 1.0, 1.0])
    w2 = np.array([0.0, 0.25, 0.75, 1.0])
    me = np.array([2.0, 1.0, 1.0, 1.0])
    load = np.array([0.0, 0.0, 1.0, 1.0])
    tracking = np.mean([1.0, 0.75, 0.25, 0.0])
    torsion = np.mean([0.0, 0.25, 0.25, 0.0])
    effort = np.mean([2.0, 1.0, 0.0, 0.0])
    expected = 0.8 * tracking + 0.8 * torsion + 0.2 * effort
    assert bench_objective(wref, w1, w2, me, load) == pytest.approx(expected, rel=1e-15)
    weights = ObjectiveWeights(tracking=1.0, torsion=0.0, effort_nominal=0.0)
    assert bench_objective(wref, w1, w2, me, load, weights) == pytest.approx(tracking)
