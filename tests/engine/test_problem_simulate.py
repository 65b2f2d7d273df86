"""``Problem.simulate``: the engine's ``simulate`` with the problem's own loop, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np

from drivetune.engine import LoopOptions, Observer, Plant, Scenario, simulate
from drivetune.engine.problem import Problem

GAINS = {"kp": 2.0, "ki": 20.0, "k1": 0.1, "k4": 0.01}


def _problem() -> Problem:
    return Problem(
        structure=1,
        plant=dataclasses.replace(Plant(), T2n=0.5),
        observer=Observer(omega=60.0),
        scenario=Scenario(wref=0.4),
        delay="transport",
    )


def _same(a: object, b: object) -> None:
    for name in ("t", "wref", "omega_motor", "omega_load", "torque_motor", "torque_shaft"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_problem_simulate_is_simulate_with_the_problems_fields() -> None:
    problem = _problem()
    spread = simulate(
        1,
        GAINS,
        t2_scales=(1.0, 3.0),
        plant=problem.plant,
        observer=problem.observer,
        scenario=problem.scenario,
        options=LoopOptions(delay="transport"),
    )
    _same(problem.simulate(GAINS, t2_scales=(1.0, 3.0)), spread)


def test_problem_simulate_replaces_scenario_observer_and_options() -> None:
    problem = _problem()
    scenario = Scenario(wref=0.8)
    observer = Observer(omega=120.0)
    options = LoopOptions()
    spread = simulate(
        1, GAINS, plant=problem.plant, observer=observer, scenario=scenario, options=options
    )
    _same(problem.simulate(GAINS, observer=observer, scenario=scenario, options=options), spread)
    assert not np.array_equal(problem.simulate(GAINS).omega_load, spread.omega_load)
