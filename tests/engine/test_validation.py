"""Invalid inputs raise EngineError (a ValueError) whose message starts with the field's name."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import ObjectiveWeights, Observer, Plant, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import LoopOptions, gains_vector, simulate
from tests.helpers.engine import score_gains
from testsupport.engine_cases import s1, s3


def raises_naming(field: str):
    """pytest.raises for EngineError whose message starts with ``field``."""
    return pytest.raises(EngineError, match="^" + re.escape(field) + r"\b")


def test_engine_error_is_a_value_error():
    assert issubclass(EngineError, ValueError)


@pytest.mark.parametrize(
    ("gains", "field"),
    [
        ({**s1(5), "kx": 1.0}, "kx"),
        ({**s1(5), "k7": 0.001}, "k7"),  # a gain of another structure
        ({k: v for k, v in s1(5).items() if k != "k4"}, "k4"),
        ({k: v for k, v in s1(5).items() if k != "kp"}, "kp"),
        ({**s1(5), "ki": math.nan}, "ki"),
        ({**s1(5), "ki": math.inf}, "ki"),
        ({**s1(5), "k1": -math.inf}, "k1"),
        ({**s1(5), "kp": "fast"}, "kp"),
        ({**s1(5), "kp": None}, "kp"),
        ({**s1(5), "kp": True}, "kp"),
        ({**s1(5), "kp": -1.0}, "kp"),  # outside GAIN_LIMITS
        ({**s1(5), "k4": 5.0}, "k4"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_bad_gains_name_the_gain(gains, field):
    with raises_naming(field):
        simulate(1, gains)
    with raises_naming(field):
        gains_vector(1, gains)
    with raises_naming(field):
        score_gains(Problem(structure=1), gains)


def test_structure3_gains():
    with raises_naming("td"):
        simulate(3, {k: v for k, v in s3(5).items() if k != "td"})
    with raises_naming("td"):
        simulate(3, {**s3(5), "td": -0.1})
    with raises_naming("k4"):
        simulate(3, {**s3(5), "k4": 0.0})


@pytest.mark.parametrize("structure", [0, 4, -1, 2.5, "1", None, True])
def test_bad_structure(structure):
    with raises_naming("structure"):
        simulate(structure, s1(5))
    with raises_naming("structure"):
        Problem(structure=structure)
    with raises_naming("structure"):
        Problem.from_dict({"structure": structure})


def test_the_structures_are_stated_once_and_every_table_of_them_covers_them() -> None:
    from drivetune.engine.parameters import (
        DEFAULT_BOUNDS,
        GAIN_NAMES,
        STRUCTURES,
        STRUCTURES_TEXT,
        check_structure,
    )

    assert STRUCTURES == (1, 2, 3) and STRUCTURES_TEXT == "1, 2 or 3"
    assert tuple(GAIN_NAMES) == STRUCTURES == tuple(DEFAULT_BOUNDS)
    assert [check_structure(s) for s in STRUCTURES] == list(STRUCTURES)
    with pytest.raises(EngineError, match=r"^structure: must be 1, 2 or 3, got 4$"):
        check_structure(4)


@pytest.mark.parametrize("scale", [0.0, -1.0, math.nan, math.inf, "big"])
def test_bad_inertia_scale(scale):
    with raises_naming("t2_scale"):
        simulate(1, s1(5), t2_scales=(1.0, scale))
    with raises_naming("inertia"):
        Problem(structure=1, inertia=(1.0, scale))


def test_inertia_counts():
    with raises_naming("t2_scale"):
        simulate(1, s1(5), t2_scales=())
    with raises_naming("inertia"):
        Problem(structure=1, inertia=(1.0, 2.0, 3.0))
    with raises_naming("inertia"):
        Problem.from_dict({"structure": 1, "inertia": 3.6})


DEFAULT_S1 = (("kp", 0.0, 30.0), ("ki", 0.0, 300.0), ("k1", -0.5, 0.5), ("k4", -0.05, 0.05))


def with_bound(name: str, lo, hi):
    return tuple((n, lo, hi) if n == name else (n, a, b) for n, a, b in DEFAULT_S1)


@pytest.mark.parametrize(
    ("name", "lo", "hi"),
    [
        ("kp", 5.0, 5.0),  # lo == hi
        ("ki", 300.0, 0.0),  # lo > hi
        ("k1", math.nan, 0.5),
        ("k4", -0.05, math.inf),
        ("kp", -1.0, 30.0),  # outside what kp may be at all
        ("ki", "low", 300.0),
    ],
)
def test_bad_bounds_name_the_gain(name, lo, hi):
    with raises_naming(f"bounds.{name}"):
        Problem(structure=1, bounds=with_bound(name, lo, hi))
    with raises_naming(f"bounds.{name}"):
        Problem.from_dict({"structure": 1, "bounds": {name: [lo, hi]}})


def test_bounds_shape_and_names():
    with raises_naming("bounds"):
        Problem(structure=1, bounds=DEFAULT_S1[::-1])  # wrong order
    with raises_naming("bounds"):
        Problem(structure=1, bounds=DEFAULT_S1[:3])  # a gain missing
    with raises_naming("bounds.td"):
        Problem.from_dict({"structure": 1, "bounds": {"td": [0.001, 0.2]}})
    with raises_naming("bounds.kp"):
        Problem.from_dict({"structure": 1, "bounds": {"kp": [0.0, 1.0, 2.0]}})
    with raises_naming("bounds"):
        Problem.from_dict({"structure": 1, "bounds": [[0.0, 30.0]]})


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"structure": 1, "horizon": 2.0}, "horizon"),
        ({"structure": 1, "speed": 1.0}, "speed"),
        ({"structure": 1, "scenario": {"horizn": 2.0}}, "scenario.horizn"),
        ({"structure": 1, "plant": {"T3": 1.0}}, "plant.T3"),
        ({"structure": 1, "observer": {"zeta": 1.0}}, "observer.zeta"),
        ({"structure": 1, "weights": {"tracking": 1.0, "smooth": 1.0}}, "weights.smooth"),
        ({}, "structure"),
        ({"structure": 1, "scenario": {"horizon": -2.0}}, "scenario.horizon"),
        ({"structure": 1, "scenario": {"noise_sigma": -0.1}}, "scenario.noise_sigma"),
        ({"structure": 1, "scenario": {"noise_seed": -3}}, "scenario.noise_seed"),
        ({"structure": 1, "scenario": {"noise_seed": 1.5}}, "scenario.noise_seed"),
        ({"structure": 1, "scenario": {"Ts": 0.5}}, "scenario.Ts"),
        ({"structure": 1, "scenario": {"wref": math.nan}}, "scenario.wref"),
        ({"structure": 1, "plant": {"Tc": 0.0}}, "plant.Tc"),
        ({"structure": 1, "plant": {"torque_limit": -3.0}}, "plant.torque_limit"),
        ({"structure": 1, "observer": {"omega": 0.0}}, "observer.omega"),
        ({"structure": 1, "observer": {"discretisation": "rk4"}}, "observer.discretisation"),
        ({"structure": 1, "weights": {"tracking": -0.8}}, "weights.tracking"),
        ({"structure": 1, "delay": "pade"}, "delay"),
        ({"structure": 1, "ideal_feedback": "yes"}, "ideal_feedback"),
        ({"structure": 1, "error": "huber"}, "error"),
        ({"structure": 1, "penalty": 0.0}, "penalty"),
        ({"structure": 1, "penalty": math.inf}, "penalty"),
        ({"structure": 1, "divergence_limit": -1.0}, "divergence_limit"),
        ({"structure": 1, "tail_fraction": 1.0}, "tail_fraction"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_bad_problem_fields(data, field):
    with raises_naming(field):
        Problem.from_dict(data)


def test_problem_must_be_a_mapping():
    with raises_naming("problem"):
        Problem.from_dict([("structure", 1)])


@pytest.mark.parametrize(
    "X",
    [
        np.zeros((3, 5)),  # Structure 3's width for Structure 1
        np.zeros((3, 3)),
        np.zeros((0, 4)),  # no candidates
        np.zeros((2, 2, 4)),
        np.zeros(5),
    ],
    ids=["wide", "narrow", "empty", "3-d", "1-d-wrong-length"],
)
def test_wrong_candidate_shape(X):
    with raises_naming("candidates"):
        Problem(structure=1).evaluate(X)


@pytest.mark.parametrize(
    "X",
    [[[30.0, 155.0], [30.0, 155.0, 0.17, 0.0]], [["fast", 155.0, 0.17, 0.0]]],
    ids=["ragged", "text"],
)
def test_malformed_candidates_name_the_field(X):
    """Lists that numpy cannot make a float matrix of: still an EngineError naming candidates."""
    with raises_naming("candidates"):
        Problem(structure=1).evaluate(X)


def test_non_finite_candidate_names_the_gain():
    X = np.array([[30.0, 155.0, 0.17, 0.0], [30.0, math.nan, 0.17, 0.0]])
    with raises_naming("ki"):
        Problem(structure=1).evaluate(X)
    X = np.array([[30.0, 155.0, 0.17, 0.001, math.inf]])
    with raises_naming("td"):
        Problem(structure=3).evaluate(X)


def test_a_one_dimensional_candidate_is_one_row():
    problem = Problem(structure=1)
    x = np.array([30.0, 155.1082, 0.1748, 0.00057])
    np.testing.assert_array_equal(problem.evaluate(x).J, problem.evaluate(x[None, :]).J)


def test_bad_loop_options():
    with raises_naming("delay"):
        LoopOptions(delay="pade")
    with raises_naming("ideal_feedback"):
        LoopOptions(ideal_feedback=1)


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: Plant(T1=-0.2), "plant.T1"),
        (lambda: Plant(T2n=math.nan), "plant.T2n"),
        (lambda: Observer(xi=0.0), "observer.xi"),
        (lambda: Scenario(horizon=0.0), "scenario.horizon"),
        (lambda: Scenario(load_time=-1.0), "scenario.load_time"),
        (lambda: Scenario(load=math.inf), "scenario.load"),
        (lambda: Scenario(noise_seed=True), "scenario.noise_seed"),
        (lambda: Scenario(horizon=1e4), "scenario.horizon"),  # 20 million samples
        (lambda: ObjectiveWeights(effort_robust=math.nan), "weights.effort_robust"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_bad_parameters(factory, field):
    with raises_naming(field):
        factory()


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: Plant(Tc=1e-300), "plant.Tc"),
        (lambda: Plant(T1=1e308), "plant.T1"),
        (lambda: Observer(omega=1e308), "observer.omega"),
        (lambda: Scenario(load_time=1e308), "scenario.load_time"),
        (lambda: Scenario(Ts=1e-300, horizon=1e-3), "scenario.Ts"),
        (lambda: Scenario(wref=11.0), "scenario.wref"),
        (lambda: Scenario(noise_seed=2**64), "scenario.noise_seed"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_out_of_range_parameters_name_the_field_and_its_range(factory, field):
    """Issue 13: values the loop cannot be discretised or simulated with are refused up front."""
    with raises_naming(field) as caught:
        factory()
    assert "[" in str(caught.value)


@pytest.mark.parametrize("value", ["0.2", True, None, [0.2]])
def test_parameters_are_not_coerced_from_other_types(value):
    with raises_naming("plant.T1"):
        Plant(T1=value)


def test_a_problem_needs_its_load_step_inside_the_horizon():
    with raises_naming("scenario.load_time"):
        Problem(structure=1, scenario=Scenario(horizon=2.0, load_time=2.0))
    Problem(structure=1, scenario=Scenario(horizon=2.0, load_time=1.9995))


def test_a_transport_delay_problem_must_fit_the_loop_analysis():
    fine = Scenario(Ts=1e-5, horizon=0.5, load_time=0.25)
    with raises_naming("bounds.td"):
        Problem(structure=3, delay="transport", scenario=fine)
    Problem(structure=3, delay="lag", scenario=fine)  # F(s) as a lag has no delay line


@pytest.mark.parametrize("corner", ["low", "high"])
def test_problems_at_the_corners_of_the_ranges_score_finitely(corner):
    """Every admissible plant/observer discretises and simulates: J finite, no exception."""
    from drivetune.engine.parameters import FIELD_RANGES

    pick = 0 if corner == "low" else 1

    def values(prefix: str) -> dict:
        return {
            key.split(".", 1)[1]: bounds[pick]
            for key, bounds in FIELD_RANGES.items()
            if key.startswith(prefix + ".")
        }

    for Ts in (1e-3, 0.02):
        problem = Problem(
            structure=1,
            plant=Plant(**values("plant")),
            observer=Observer(**values("observer")),
            scenario=Scenario(horizon=0.4, Ts=Ts, load_time=0.2),
        )
        J = problem.evaluate(np.array([[30.0, 155.0, 0.17, 0.001], [1.0, 1.0, 0.0, 0.0]])).J
        assert np.all(np.isfinite(J))
