"""Eq. (23) under Problem.evaluate: against the reference and simulate(); batch = single."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.parameters import GAIN_NAMES, ObjectiveWeights, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import LoopOptions, scenario_signals, simulate
from tests.helpers.engine import score_gains
from testsupport.engine_cases import PP1, PP2, PP3, s1, s2, s3
from testsupport.reference import reference_objective

SHORT = Scenario(horizon=0.3, load_time=0.15)
SHORT_NOISY = Scenario(horizon=0.3, load_time=0.15, noise_sigma=0.01, noise_seed=5)
REL = 1e-9
#: The short scenarios end 0.15 s after the load step, while the torque of the 3.6·T2n run may
#: still be at its limit; the tail check (meant for the 2 s scenario) is switched off there.
NO_TAIL = {"tail_fraction": 0.0}


def vector(problem: Problem, gains: dict[str, float]) -> np.ndarray:
    return np.array([[gains[name] for name in problem.gain_names]])


def reference_J(problem: Problem, gains: dict[str, float]) -> float:
    noise = None
    if problem.scenario.noise_sigma > 0:
        noise = scenario_signals(problem.scenario, 2)[2]
    return reference_objective(
        problem.structure,
        gains,
        problem.scenario,
        noise,
        delay=problem.delay,
        ideal=problem.ideal_feedback,
        inertia=problem.inertia,
        weights=problem.weights.as_tuple(),
        squared=problem.error == "squared",
    )


def short(structure: int, scenario: Scenario = SHORT, **changes) -> Problem:
    return Problem(structure=structure, scenario=scenario, **NO_TAIL, **changes)


CASES = [
    ("s1-run5", short(1), s1(5)),
    ("s1-poleplace-noise", short(1, SHORT_NOISY), PP1),
    ("s1-squared", short(1, error="squared"), s1(1)),
    (
        "s1-weights-inertia",
        short(1, inertia=(1.0, 5.0), weights=ObjectiveWeights(0.1, 0.2, 0.3, 0.4, 0.5, 0.6)),
        s1(3),
    ),
    ("s2-poleplace", short(2), PP2),
    ("s2-run5-noise", short(2, SHORT_NOISY), s2(5)),
    ("s2-ideal", short(2, ideal_feedback=True), s2(1)),
    ("s3-run5", short(3), s3(5)),
    ("s3-run10-noise-squared", short(3, SHORT_NOISY, error="squared"), s3(10)),
    ("s3-transport", short(3, delay="transport"), {**s3(5), "td": 0.01}),
    ("s3-poleplace-ideal", short(3, ideal_feedback=True), PP3),
    (
        "s3-low-speed",
        short(3, Scenario(horizon=0.3, load_time=0.15, wref=0.05, load=0.2)),
        s3(12),
    ),
]


@pytest.mark.parametrize(("problem", "gains"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_objective_matches_reference(problem, gains):
    result = problem.evaluate(vector(problem, gains))
    assert result.stable.tolist() == [True]
    expected = reference_J(problem, gains)
    assert result.J[0] == pytest.approx(expected, rel=REL, abs=0.0)


@pytest.mark.parametrize(
    ("structure", "gains"), [(1, s1(5)), (2, PP2), (3, s3(5))], ids=["s1", "s2", "s3"]
)
def test_default_objective_matches_reference_full_horizon(structure, gains):
    """The default scoring problem: 2 s, load at 1 s, inertias 1 and 3.6·T2n."""
    problem = Problem(structure=structure)
    J, stable = score_gains(problem, gains)
    assert stable
    assert J == pytest.approx(reference_J(problem, gains), rel=REL, abs=0.0)


@pytest.mark.parametrize("structure", (1, 2, 3))
@pytest.mark.parametrize("noisy", (False, True), ids=["clean", "noisy"])
def test_objective_equals_eq23_from_simulated_responses(structure, noisy):
    """J recomputed from simulate()'s recorded signals (numpy means) at the problem's inertias."""
    scenario = Scenario(noise_sigma=0.01, noise_seed=9) if noisy else Scenario()
    problem = Problem(structure=structure, scenario=scenario)
    gains = {1: s1(7), 2: s2(12), 3: s3(7)}[structure]
    r = simulate(structure, gains, t2_scales=problem.inertia, scenario=scenario)
    w1, w2, me, mL = r.omega_motor, r.omega_load, r.torque_motor, r.load
    J = 0.8 * (
        np.mean(np.abs(r.wref - w2[0]))
        + np.mean(np.abs(w1[0] - w2[0]))
        + np.mean(np.abs(w1[0] - w1[1]))
        + np.mean(np.abs(w2[0] - w2[1]))
    ) + 0.2 * (np.mean(np.abs(me[0] - mL)) + np.mean(np.abs(me[1] - mL)))
    result = problem.evaluate(vector(problem, gains))
    assert result.stable[0]
    # sequential (kernel) against pairwise (numpy) summation of 4,000 terms
    assert result.J[0] == pytest.approx(J, rel=1e-12, abs=0.0)


def random_candidates(problem: Problem, n: int, seed: int) -> np.ndarray:
    box = problem.bounds_array
    rng = np.random.default_rng(seed)
    return box[:, 0] + rng.random((n, box.shape[0])) * (box[:, 1] - box[:, 0])


@pytest.mark.parametrize("structure", (1, 2, 3))
@pytest.mark.parametrize(
    "scenario",
    [Scenario(), Scenario(noise_sigma=0.01, noise_seed=3)],
    ids=["default", "noisy"],
)
def test_batch_objective_is_bitwise_the_single_objective(structure, scenario):
    problem = Problem(structure=structure, scenario=scenario)
    X = random_candidates(problem, 32, seed=structure)
    batch = problem.evaluate(X)
    assert not batch.stable.all() and batch.stable.any()  # both kinds are in the batch
    alone_J = np.array([problem.evaluate(X[i : i + 1]).J[0] for i in range(len(X))])
    alone_stable = np.array([problem.evaluate(X[i : i + 1]).stable[0] for i in range(len(X))])
    np.testing.assert_array_equal(batch.J, alone_J)
    np.testing.assert_array_equal(batch.stable, alone_stable)
    np.testing.assert_array_equal(problem.batch_objective(X), batch.J)


@pytest.mark.parametrize("structure", (1, 3))
def test_score_does_not_depend_on_position_or_batch_size(structure):
    """Odd batch sizes (vector remainders) and permutations give bit-identical scores."""
    problem = Problem(structure=structure, delay="transport" if structure == 3 else "lag")
    X = random_candidates(problem, 37, seed=10 + structure)
    full = problem.batch_objective(X)
    order = np.random.default_rng(0).permutation(len(X))
    np.testing.assert_array_equal(problem.batch_objective(X[order]), full[order])
    np.testing.assert_array_equal(problem.batch_objective(X[:5]), full[:5])
    np.testing.assert_array_equal(problem.batch_objective(X[5:]), full[5:])


def test_objective_by_name_equals_vector_row():
    problem = Problem(structure=3)
    gains = s3(5)
    J, stable = score_gains(problem, gains)
    result = problem.evaluate(np.array([[gains[n] for n in GAIN_NAMES[3]]]))
    assert (J, stable) == (result.J[0], bool(result.stable[0]))


def test_problem_options_reach_the_kernel():
    """Each option of the problem changes the score (none is silently ignored)."""
    base = Problem(structure=3)
    x = vector(base, s3(5))
    J0 = base.batch_objective(x)[0]
    variants = {
        "ideal": base.with_changes(ideal_feedback=True),
        "transport": base.with_changes(delay="transport"),
        "squared": base.with_changes(error="squared"),
        "inertia": base.with_changes(inertia=(1.0, 3.0)),
        "weights": base.with_changes(weights=ObjectiveWeights(tracking=1.0)),
        "noise": base.with_changes(scenario=Scenario(noise_sigma=0.01)),
    }
    for name, problem in variants.items():
        assert problem.batch_objective(x)[0] != J0, name
    assert LoopOptions().delay == "lag"  # the lag is the default F(s)


@pytest.mark.parametrize("structure", (1, 2, 3))
def test_kernel_sums_are_bitwise_independent_of_the_batch(structure):
    """The compiled loop's six accumulated terms per candidate do not depend on the batch.

    (Localises a batch/single mismatch of J: if this passes and the J test above fails, the
    difference arises after the kernel, in the weighting of the six terms.)
    """
    from drivetune.engine.simulation import run_batch

    problem = Problem(structure=structure)
    X = random_candidates(problem, 32, seed=structure)
    kwargs = dict(
        **problem.loop_arguments,
        tail_fraction=problem.tail_fraction,
    )
    batch = run_batch(structure, X, **kwargs)
    for i in range(len(X)):
        alone = run_batch(structure, X[i : i + 1], **kwargs)
        np.testing.assert_array_equal(alone.sums[0], batch.sums[i])
        np.testing.assert_array_equal(alone.peak_speed[:, 0], batch.peak_speed[:, i])
        np.testing.assert_array_equal(alone.tail_torque[:, 0], batch.tail_torque[:, i])
