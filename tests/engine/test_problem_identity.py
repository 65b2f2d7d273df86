"""Problem serialisation and hashing, and the determinism of seeded noise."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drivetune.engine.parameters import ObjectiveWeights, Observer, Plant, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import scenario_signals, simulate
from testsupport.engine_cases import s3

PROBLEMS = [
    Problem(structure=1),
    Problem(structure=2, error="squared", penalty=500.0),
    Problem(
        structure=3,
        plant=Plant(T1=0.25, Tc=0.003),
        observer=Observer(xi=0.8, omega=120.0, discretisation="euler"),
        scenario=Scenario(
            horizon=1.0, wref=0.25, load=0.5, load_time=0.4, noise_sigma=0.02, noise_seed=7
        ),
        inertia=(1.0, 5.0),
        weights=ObjectiveWeights(0.5, 0.5, 1.0, 1.0, 0.1, 0.3),
        bounds=(
            ("kp", 1.0, 20.0),
            ("ki", 10.0, 250.0),
            ("k1", -0.3, 0.3),
            ("k7", -0.005, 0.005),
            ("td", 0.01, 0.1),
        ),
        delay="transport",
        ideal_feedback=True,
        divergence_limit=20.0,
        tail_fraction=0.1,
    ),
]


@pytest.mark.parametrize("problem", PROBLEMS, ids=["default-s1", "s2-squared", "s3-everything"])
def test_round_trip_through_dict_and_json(problem):
    data = problem.to_dict()
    assert Problem.from_dict(data) == problem
    assert Problem.from_dict(json.loads(json.dumps(data))) == problem
    assert Problem.from_dict(data).problem_hash() == problem.problem_hash()
    assert Problem.from_dict(data).to_dict() == data


def test_equal_problems_hash_equal_however_they_are_written():
    a = Problem(structure=1)
    b = Problem.from_dict({"structure": 1})
    c = Problem(
        structure=1,
        inertia=(1, 3.6),  # ints are canonicalised to floats
        scenario=Scenario(horizon=2, load_time=1),
        bounds=(("kp", 0, 30), ("ki", 0, 300), ("k1", -0.5, 0.5), ("k4", -0.05, 0.05)),
        penalty=1000,
    )
    d = Problem.from_dict({"structure": 1, "bounds": {"ki": [0, 300]}})  # the rest defaulted
    for other in (b, c, d):
        assert other == a
        assert other.problem_hash() == a.problem_hash()
        assert hash(other) == hash(a)
    assert len(a.problem_hash()) == 64


CHANGES = {
    "structure": {"structure": 2, "bounds": ()},
    "plant": {"plant": Plant(Tc=0.0027)},
    "observer": {"observer": Observer(omega=91.0)},
    "discretisation": {"observer": Observer(discretisation="euler")},
    "horizon": {"scenario": Scenario(horizon=1.5)},
    "noise": {"scenario": Scenario(noise_sigma=0.01)},
    "seed": {"scenario": Scenario(noise_sigma=0.01, noise_seed=1)},
    "inertia": {"inertia": (1.0, 3.0)},
    "weights": {"weights": ObjectiveWeights(tracking=0.9)},
    "bounds": {
        "bounds": (("kp", 0.0, 29.0), ("ki", 0.0, 300.0), ("k1", -0.5, 0.5), ("k4", -0.05, 0.05))
    },
    "ideal": {"ideal_feedback": True},
    "error": {"error": "squared"},
    "penalty": {"penalty": 999.0},
    "divergence": {"divergence_limit": 11.0},
    "tail": {"tail_fraction": 0.1},
}


def test_every_field_changes_the_hash():
    base = Problem(structure=1)
    hashes = {base.problem_hash()}
    for name, change in CHANGES.items():
        other = base.with_changes(**change)
        assert other != base, name
        hashes.add(other.problem_hash())
    assert len(hashes) == len(CHANGES) + 1  # all different from each other too
    # a seed only matters once there is noise, but it is still part of the problem
    assert Scenario(noise_seed=1) != Scenario()


def test_delay_kind_matters_only_for_structure_3():
    """Structures 1 and 2 have no F(s): their delay kind is normalised, so equal problems hash
    equal; Structure 3's delay kind changes the problem."""
    for structure in (1, 2):
        lag = Problem(structure=structure)
        transport = Problem(structure=structure, delay="transport")
        assert transport == lag and transport.problem_hash() == lag.problem_hash()
    lag, transport = Problem(structure=3), Problem(structure=3, delay="transport")
    assert transport != lag and transport.problem_hash() != lag.problem_hash()


def test_noisy_runs_are_bit_identical_when_repeated():
    scenario = Scenario(noise_sigma=0.01, noise_seed=11)
    first = simulate(3, s3(5), t2_scales=(1.0, 3.6, 5.0), scenario=scenario)
    scenario_signals.cache_clear()  # redraw the noise, not reuse the cached array
    second = simulate(
        3, s3(5), t2_scales=(1.0, 3.6, 5.0), scenario=Scenario(noise_sigma=0.01, noise_seed=11)
    )
    for name in (
        "omega_motor",
        "omega_load",
        "torque_motor",
        "torque_shaft",
        "torque_shaft_estimate",
    ):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    # and another seed gives other noise, so the comparison above is not vacuous
    third = simulate(
        3, s3(5), t2_scales=(1.0, 3.6, 5.0), scenario=Scenario(noise_sigma=0.01, noise_seed=12)
    )
    assert np.max(np.abs(third.torque_motor - first.torque_motor)) > 1e-3


def test_noisy_objective_is_bit_identical_when_repeated():
    problem = Problem(structure=1, scenario=Scenario(noise_sigma=0.01, noise_seed=2))
    X = (
        np.random.default_rng(0).random((16, 4)) * np.ptp(problem.bounds_array, axis=1)
        + problem.bounds_array[:, 0]
    )
    first = problem.evaluate(X)
    scenario_signals.cache_clear()
    second = Problem.from_dict(problem.to_dict()).evaluate(X)
    np.testing.assert_array_equal(first.J, second.J)
    np.testing.assert_array_equal(first.stable, second.stable)


def test_cached_noise_is_read_only():
    _, _, noise = scenario_signals(Scenario(noise_sigma=0.01), 2)
    with pytest.raises(ValueError):
        noise[0, 0] = 1.0
