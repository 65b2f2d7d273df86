"""``metrics.bench_objective``: the nominal terms of eq. (23), as the kernel scores them."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.metrics import (
    bench_objective,
    expected_abs_with_noise,
    expected_measured_bench_objective,
)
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


def test_the_expected_measured_objective_is_the_mean_over_noisy_recordings() -> None:
    """Like for like: the expectation of J of speeds measured with noise σ, given the true
    ones, against the mean of J over many noise draws (and J itself without noise)."""
    response = simulate(1, GAINS, scenario=Scenario(horizon=0.6, load_time=0.3))
    w1, w2 = response.omega_motor[0], response.omega_load[0]
    args = (response.wref, w1, w2, response.torque_motor[0], response.load)
    sigma = 0.002
    rng = np.random.default_rng(7)
    draws = [
        bench_objective(
            args[0],
            w1 + sigma * rng.standard_normal(w1.size),
            w2 + sigma * rng.standard_normal(w2.size),
            *args[3:],
        )
        for _ in range(400)
    ]
    expected = expected_measured_bench_objective(*args, sigma)
    noise_free = bench_objective(*args)
    spread = float(np.std(draws)) / np.sqrt(len(draws))
    assert abs(expected - float(np.mean(draws))) < 4.0 * spread
    assert expected - noise_free > 20.0 * spread  # the bias the noise-free J misses
    assert expected_measured_bench_objective(*args, 0.0) == noise_free


def test_the_noise_bias_of_one_value_is_the_folded_normals_mean() -> None:
    x = np.array([0.0, 0.001, -0.003, 0.5])
    sigma = 0.002
    folded = expected_abs_with_noise(x, sigma)
    assert folded[0] == pytest.approx(sigma * np.sqrt(2.0 / np.pi), rel=1e-12)
    assert folded[3] == pytest.approx(0.5, rel=1e-12)  # far from zero the noise averages out
    assert folded[2] == pytest.approx(expected_abs_with_noise(np.array([0.003]), sigma)[0])
    samples = np.abs(0.001 + sigma * np.random.default_rng(3).standard_normal(200_000))
    assert folded[1] == pytest.approx(float(samples.mean()), rel=5e-3)
