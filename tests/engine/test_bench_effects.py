"""The bench's imperfections (MODEL.md section 13) against their solve_ivp reference.

Each effect alone, then all of them together with noise, at two inertias in one engine call:
max |kernel − reference| ≤ 1e-6 p.u. on every recorded signal (testsupport/reference_bench.py).
With every effect off the engine keeps its default kernel (tests/engine/test_problem_identity.py
holds the bits); here the bench kernel itself, run with no effect, is checked against the default
kernel, and every existing problem's canonical dict and hash are checked unchanged.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import Plant, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import (
    LoopOptions,
    gains_vector,
    run_batch,
    scenario_signals,
    simulate,
)
from testsupport.engine_cases import s1, s3
from testsupport.reference_bench import bench_reference_of

TOLERANCE = 1e-6  # p.u., the acceptance bound
INERTIAS = (1.0, 3.0)
SIGNALS = (
    ("omega_motor", "w1"),
    ("omega_load", "w2"),
    ("torque_motor", "me"),
    ("torque_shaft", "ms"),
    ("torque_shaft_estimate", "ms_hat"),
)
RATED_SPEED = 157.08  # rad/s (1500 rpm): the rated speed p.u. speeds are scaled by


def short(**changes: object) -> Scenario:
    """A shortened scenario (load step half-way) so the reference stays quick."""
    return dataclasses.replace(Scenario(horizon=0.3, load_time=0.15), **changes)


def worst_deviation(structure: int, gains: dict[str, float], plant: Plant, scenario: Scenario):
    response = simulate(structure, gains, t2_scales=INERTIAS, plant=plant, scenario=scenario)
    _, _, noise = scenario_signals(scenario, len(INERTIAS))
    worst = {}
    for lane, scale in enumerate(INERTIAS):
        ref = bench_reference_of(structure, gains, scale, plant, scenario, noise[lane])
        for name, key in SIGNALS:
            signal = getattr(response, name)[lane]
            assert np.all(np.isfinite(signal))
            deviation = float(np.max(np.abs(signal - ref[key])))
            worst[name] = max(worst.get(name, 0.0), deviation)
    return response, worst


CASES = {
    "shaft damping and viscous friction": (1, Plant(Dc=0.05, b1=0.01, b2=0.02), short()),
    "coulomb friction": (1, Plant(c1=0.05, c2=0.03), short()),
    "coulomb friction, structure 3": (3, Plant(c1=0.05, c2=0.03), short()),
    "encoder 36,000 pulses": (1, Plant(), short(encoder_pulses=36_000, rated_speed=RATED_SPEED)),
    "one-sample delay, structure 3": (3, Plant(), short(delay_samples=1)),
    "current loop": (1, Plant(Ti=0.5e-3), short()),
    "all together, noise": (
        3,
        Plant(Dc=0.05, b1=0.01, b2=0.02, c1=0.05, c2=0.03, Ti=0.5e-3),
        short(
            encoder_pulses=36_000,
            rated_speed=RATED_SPEED,
            delay_samples=2,
            noise_sigma=0.005,
            noise_seed=7,
        ),
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_each_effect_matches_its_reference(case: str) -> None:
    structure, plant, scenario = CASES[case]
    gains = s1(5) if structure == 1 else s3(5)
    response, worst = worst_deviation(structure, gains, plant, scenario)
    assert max(worst.values()) <= TOLERANCE, worst
    # the effect acts: the response differs from the ideal plant's by far more than the bound
    ideal = simulate(structure, gains, t2_scales=INERTIAS, scenario=Scenario(horizon=0.3,
                     load_time=0.15, noise_sigma=scenario.noise_sigma,
                     noise_seed=scenario.noise_seed))  # fmt: skip
    assert np.max(np.abs(response.omega_motor - ideal.omega_motor)) > 100 * TOLERANCE


def test_the_bench_kernel_with_no_effect_is_the_default_loop() -> None:
    """The bench kernel's controller, observer and eq. (23) terms are the default kernel's."""
    X = np.array([gains_vector(1, s1(run)) for run in (1, 5, 9)])
    kwargs = {
        "plant": Plant(),
        "observer": Problem(structure=1).observer,
        "scenario": Scenario(horizon=0.4, load_time=0.2, noise_sigma=0.01, noise_seed=3),
        "scales": (1.0, 3.6),
        "options": LoopOptions(),
    }
    default = run_batch(1, X, record=True, **kwargs)
    bench = run_batch(1, X, record=True, force_bench=True, **kwargs)
    assert default.record is not None and bench.record is not None
    np.testing.assert_allclose(bench.record, default.record, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bench.sums, default.sums, rtol=1e-12)
    np.testing.assert_allclose(bench.peak_speed, default.peak_speed, rtol=1e-12)
    assert bench.lane_sums is not None
    np.testing.assert_allclose(bench.lane_sums[:, 0].T, default.sums[:, [0, 1, 4]], rtol=1e-12)


def test_fields_off_by_default_stay_out_of_the_canonical_dict() -> None:
    problem = Problem(structure=3)
    canonical = problem.to_dict()
    assert set(canonical["plant"]) == {"T1", "T2n", "Tc", "torque_limit"}
    assert "encoder_pulses" not in canonical["scenario"]
    spelled_out = Problem.from_dict(
        {"structure": 3, "plant": {"Dc": 0.0, "Ti": 0.0}, "scenario": {"delay_samples": 0}}
    )
    assert spelled_out.problem_hash() == problem.problem_hash()
    on = Problem.from_dict({"structure": 3, "plant": {"c1": 0.05}})
    assert on.to_dict()["plant"]["c1"] == 0.05
    assert Problem.from_dict(on.to_dict()) == on
    assert on.problem_hash() != problem.problem_hash()
    assert on.bench_effects and not problem.bench_effects


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"plant": {"Dc": -0.1}}, "plant.Dc"),
        ({"plant": {"c2": 11.0}}, "plant.c2"),
        ({"plant": {"friction_width": 0.0}}, "plant.friction_width"),
        ({"plant": {"Ti": float("nan")}}, "plant.Ti"),
        ({"scenario": {"encoder_pulses": 36_000}}, "scenario.rated_speed"),
        ({"scenario": {"encoder_pulses": 1.5, "rated_speed": 100.0}}, "scenario.encoder_pulses"),
        ({"scenario": {"delay_samples": -1}}, "scenario.delay_samples"),
        ({"scenario": {"delay_samples": True}}, "scenario.delay_samples"),
        ({"plant": {"b1": 0.1}, "ideal_feedback": True}, "ideal_feedback"),
    ],
)
def test_bad_bench_fields_are_refused_naming_the_field(data: dict, field: str) -> None:
    with pytest.raises(EngineError, match=f"^{field}:"):
        Problem.from_dict({"structure": 1, **data})


def test_a_problem_with_bench_effects_scores_finite_and_deterministic() -> None:
    problem = Problem.from_dict(
        {
            "structure": 1,
            "plant": {"c1": 0.05, "b1": 0.01, "Ti": 0.5e-3},
            "scenario": {
                "horizon": 0.4,
                "load_time": 0.2,
                "encoder_pulses": 36_000,
                "rated_speed": RATED_SPEED,
                "delay_samples": 1,
            },
        }
    )
    X = np.array([gains_vector(1, s1(run)) for run in range(1, 7)])
    first = problem.evaluate(X, threads=2, block=2)
    again = problem.evaluate(X[::-1])
    np.testing.assert_array_equal(first.J, again.J[::-1])
    assert np.all(np.isfinite(first.J)) and first.stable.all()
    nominal = Problem.from_dict({"structure": 1, "scenario": {"horizon": 0.4, "load_time": 0.2}})
    assert np.all(first.J != nominal.evaluate(X).J)
