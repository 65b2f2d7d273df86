"""Scenario sets and limits (issue 21, items 2-3) against independent computations.

A set's score is checked against per-lane responses from ``simulate`` scored with numpy; the
limits against :func:`drivetune.engine.metrics.response_metrics` and the stability sweep of the
same gains at the same plant.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drivetune.engine.errors import EngineError
from drivetune.engine.metrics import response_metrics
from drivetune.engine.problem import Problem
from drivetune.engine.scenario_set import MAX_SCENARIOS, ScenarioSet
from drivetune.engine.simulation import gains_vector, simulate
from drivetune.engine.stability import stability_sweep
from testsupport.engine_cases import s1, s3

SHORT = {"horizon": 1.0, "load_time": 0.5}
#: Nine plants every candidate of :func:`candidates` runs stably on within SHORT's horizon.
GRID = {"inertia": [1.0, 2.0, 3.0], "plant.Tc": [0.0013, 0.0026, 0.0039]}


def candidates(structure: int, runs=(1, 3, 5, 8, 10)) -> np.ndarray:
    gains = s1 if structure == 1 else s3
    return np.array([gains_vector(structure, gains(run)) for run in runs])


def lane_scores(problem: Problem, x: np.ndarray) -> np.ndarray:
    """Every scenario's score of one gain set, from its own simulated response."""
    names = problem.gain_names
    gains = dict(zip(names, x, strict=True))
    scales, lanes = problem.lanes
    assert lanes is not None
    scores = []
    for scale, plant in zip(scales, lanes.plants, strict=True):
        r = simulate(problem.structure, gains, t2_scales=(scale,), plant=plant,
                     scenario=problem.scenario, options=problem.options)  # fmt: skip
        scores.append(
            0.8 * np.mean(np.abs(r.wref - r.omega_load[0]))
            + 0.8 * np.mean(np.abs(r.omega_motor[0] - r.omega_load[0]))
            + 0.2 * np.mean(np.abs(r.torque_motor[0] - r.load))
        )
    return np.array(scores)


def test_a_set_of_eq_23s_pair_with_aggregate_paper_is_eq_23_exactly() -> None:
    X = candidates(3)
    paper = Problem.from_dict(
        {"structure": 3, "scenarios": {"inertia": [1.0, 3.6], "aggregate": "paper"}}
    )
    np.testing.assert_array_equal(paper.evaluate(X).J, Problem(structure=3).evaluate(X).J)
    other_pair = Problem.from_dict(
        {"structure": 3, "scenarios": {"inertia": [1.0, 5.0], "aggregate": "paper"}}
    )
    np.testing.assert_array_equal(
        other_pair.evaluate(X).J, Problem(structure=3, inertia=(1.0, 5.0)).evaluate(X).J
    )


@pytest.mark.parametrize("aggregate", ["mean", "worst", "cvar"])
def test_aggregates_equal_the_scores_of_each_plants_own_response(aggregate: str) -> None:
    problem = Problem.from_dict(
        {"structure": 1, "scenario": SHORT, "scenarios": {**GRID, "aggregate": aggregate,
                                                          "cvar_level": 0.75}}
    )  # fmt: skip
    X = candidates(1)
    scored = problem.evaluate(X)
    assert scored.stable.all()
    J = scored.J
    for i, x in enumerate(X):
        scores = np.sort(lane_scores(problem, x))
        expected = {
            "mean": scores.mean(),
            "worst": scores.max(),
            # α = 0.75 over 9 scenarios: VaR the 7th smallest, then the two above it
            "cvar": scores[6] + (scores[7] - scores[6] + scores[8] - scores[6]) / (0.25 * 9),
        }[aggregate]
        assert J[i] == pytest.approx(expected, rel=1e-12)


def test_cvar_between_mean_and_worst_and_exact_for_whole_tails() -> None:
    rng = np.random.default_rng(4)
    scores = rng.random((8, 5))
    cvar = ScenarioSet.from_dict({"inertia": [1.0], "aggregate": "cvar", "cvar_level": 0.75})
    worst_two = np.sort(scores, axis=0)[-2:].mean(axis=0)
    np.testing.assert_allclose(cvar.aggregate_scores(scores), worst_two, rtol=1e-14)
    near_one = dataclasses.replace(cvar, cvar_level=0.99)
    np.testing.assert_allclose(near_one.aggregate_scores(scores), scores.max(axis=0), rtol=1e-12)


def test_scores_do_not_depend_on_the_batch_and_every_candidate_sees_the_same_noise() -> None:
    problem = Problem.from_dict(
        {
            "structure": 3,
            "scenario": {**SHORT, "noise_sigma": 0.01},
            "scenarios": {"inertia": [1.0, 4.0], "scenario.noise_seed": [1, 2],
                          "aggregate": "worst"},
        }
    )  # fmt: skip
    X = candidates(3)
    scored = problem.evaluate(X, threads=2, block=2)
    assert scored.stable.all()
    batch = scored.J
    one_by_one = np.array([problem.evaluate(x[None, :]).J[0] for x in X])
    np.testing.assert_array_equal(batch, one_by_one)
    same_seed = Problem.from_dict(
        {**problem.to_dict(), "scenarios": {"inertia": [1.0, 4.0], "scenario.noise_seed": [1, 1],
                                            "aggregate": "worst"}}
    )  # fmt: skip
    assert not np.array_equal(same_seed.evaluate(X).J, batch)  # the seed axis acts


def test_a_latin_hypercube_is_seeded_and_stratified() -> None:
    data = {"inertia": [1.0, 10.0], "plant.Tc": [0.0013, 0.0052], "sampling": "latin-hypercube",
            "count": 8, "seed": 3}  # fmt: skip
    points = ScenarioSet.from_dict(data).points()
    assert points == ScenarioSet.from_dict(data).points()
    assert points != ScenarioSet.from_dict({**data, "seed": 4}).points()
    inertia = np.array([p["inertia"] for p in points])
    strata = np.floor((inertia - 1.0) / 9.0 * 8).astype(int)
    assert sorted(strata) == list(range(8))  # one sample in each of the 8 strata


def test_a_set_with_bench_effects_runs_in_the_bench_kernel() -> None:
    problem = Problem.from_dict(
        {"structure": 1, "scenario": SHORT,
         "scenarios": {"inertia": [1.0, 3.0], "plant.c1": [0.0, 0.05], "aggregate": "mean"}}
    )  # fmt: skip
    assert problem.bench_effects
    X = candidates(1, runs=(5,))
    assert problem.evaluate(X).J[0] == pytest.approx(lane_scores(problem, X[0]).mean(), rel=1e-12)


def test_the_set_enters_the_hash_and_round_trips() -> None:
    problem = Problem.from_dict({"structure": 1, "scenarios": {**GRID, "aggregate": "worst"}})
    assert Problem.from_dict(problem.to_dict()) == problem
    assert problem.problem_hash() != Problem(structure=1).problem_hash()
    assert len(problem.lanes[0]) == 9


@pytest.mark.parametrize(
    ("scenarios", "field"),
    [
        ({}, "scenarios"),
        ({"aggregate": "worst"}, "scenarios"),
        ({"inertia": []}, "scenarios.inertia"),
        ({"inertia": [1.0], "plant.T9": [1.0]}, "scenarios.plant.T9"),
        ({"inertia": list(np.linspace(1, 10, 1000)), "plant.Tc": [0.001] * 1000}, "scenarios"),
        ({"inertia": [1.0] * (MAX_SCENARIOS + 1)}, "scenarios.inertia"),
        ({"inertia": [1.0, 2.0], "sampling": "latin-hypercube", "count": 10**6}, "scenarios.count"),
        ({"inertia": [1.0, 2.0, 3.0], "sampling": "latin-hypercube", "count": 4},
         "scenarios.inertia"),
        ({"inertia": [0.0]}, "scenarios.inertia"),
        ({"plant.Tc": [-1.0]}, "scenarios.plant.Tc"),
        ({"inertia": [1.0], "aggregate": "median"}, "scenarios.aggregate"),
        ({"inertia": [1.0, 2.0, 3.0], "aggregate": "paper"}, "scenarios.aggregate"),
        ({"inertia": [1.0], "aggregate": "cvar", "cvar_level": 1.0}, "scenarios.cvar_level"),
        ({"scenario.noise_seed": [1.5]}, "scenarios.scenario.noise_seed"),
    ],
)  # fmt: skip
def test_bad_sets_are_refused_naming_the_field(scenarios: dict, field: str) -> None:
    with pytest.raises(EngineError, match=f"^{field}:"):
        Problem.from_dict({"structure": 1, "scenarios": scenarios})


def test_a_set_whose_signals_would_not_fit_memory_is_refused() -> None:
    with pytest.raises(EngineError, match="^scenarios: 12 scenarios × 2000000 samples"):
        Problem.from_dict(
            {"structure": 1, "scenario": {"horizon": 1000.0, "load_time": 500.0},
             "scenarios": {"inertia": [1.0, 3.0, 6.0, 10.0], "plant.Tc": [0.0013, 0.0026, 0.0052]}}
        )  # fmt: skip


def test_limits_are_the_metrics_of_each_scenarios_response() -> None:
    limits = {"torque_peak": 2.5, "shaft_torque_peak": 3.0, "overshoot": 5.0,
              "settling_time": 0.1, "time_at_torque_limit": 0.01, "min_damping": 0.2}  # fmt: skip
    problem = Problem.from_dict(
        {"structure": 1, "scenario": SHORT, "scenarios": {**GRID, "aggregate": "mean"},
         "limits": limits}
    )  # fmt: skip
    X = candidates(1, runs=(1, 5))
    values = problem.evaluate(X).limits
    assert values is not None
    scales, lanes = problem.lanes
    assert lanes is not None
    for i, x in enumerate(X):
        gains = dict(zip(problem.gain_names, x, strict=True))
        rows, damping = [], []
        for scale, plant in zip(scales, lanes.plants, strict=True):
            r = simulate(1, gains, t2_scales=(scale,), plant=plant, scenario=problem.scenario)
            rows.append(
                response_metrics(r.t, r.wref, r.omega_motor[0], r.omega_load[0],
                                 r.torque_motor[0], r.torque_shaft[0],
                                 load_step_index=r.load_step_index, torque_limit=3.0, Ts=r.Ts)
            )  # fmt: skip
            sweep = stability_sweep(1, gains, t2_scales=(scale,), plant=plant)
            damping.append(sweep.full_loop.min_damping[0])
        expected = {
            "torque_peak": max(m["peak_torque_motor"] for m in rows),
            "shaft_torque_peak": max(m["peak_torque_shaft"] for m in rows),
            "overshoot": max(m["overshoot_pct"] for m in rows),
            # not settled before the load step: the whole window counts (limits.py)
            "settling_time": max(
                problem.scenario.load_time if m["settling_time"] is None else m["settling_time"]
                for m in rows
            ),
            "time_at_torque_limit": max(m["time_at_torque_limit"] for m in rows),
            "min_damping": min(damping),
        }
        violation = 0.0
        for name, bound in limits.items():
            assert values.values[name][i] == pytest.approx(expected[name], rel=1e-9, abs=1e-12)
            margin = bound - expected[name] if name != "min_damping" else expected[name] - bound
            assert values.margins[name][i] == pytest.approx(margin, rel=1e-9, abs=1e-9)
            violation += max(0.0, -margin) / bound
        assert values.violation[i] == pytest.approx(violation, rel=1e-9, abs=1e-12)


def test_limits_leave_j_alone_and_without_a_set_cover_eq_23s_pair() -> None:
    X = candidates(1)
    limited = Problem.from_dict({"structure": 1, "limits": {"shaft_torque_peak": 3.0}})
    scores = limited.evaluate(X)
    np.testing.assert_array_equal(scores.J, Problem(structure=1).evaluate(X).J)
    assert scores.limits is not None
    peaks = []
    for x in X:
        r = simulate(1, dict(zip(limited.gain_names, x, strict=True)), t2_scales=(1.0, 3.6))
        peaks.append(np.abs(r.torque_shaft).max())
    np.testing.assert_allclose(scores.limits.values["shaft_torque_peak"], peaks, rtol=1e-12)
    assert (scores.limits.feasible == (np.array(peaks) <= 3.0)).all()


@pytest.mark.parametrize(
    ("limits", "field"),
    [
        ({}, "limits"),
        ({"peak": 1.0}, "limits.peak"),
        ({"overshoot": -1.0}, "limits.overshoot"),
        ({"min_damping": "0.1"}, "limits.min_damping"),
    ],
)
def test_bad_limits_are_refused_naming_the_field(limits: dict, field: str) -> None:
    with pytest.raises(EngineError, match=f"^{field}:"):
        Problem.from_dict({"structure": 1, "limits": limits})


def test_plant_axes_are_refused_with_ideal_feedback() -> None:
    with pytest.raises(EngineError, match="^scenarios:"):
        Problem.from_dict(
            {"structure": 1, "ideal_feedback": True, "scenarios": {"plant.Tc": [0.002, 0.003]}}
        )


def test_a_mode_at_z_equal_1_has_damping_0_not_nan() -> None:
    """An integrator left open (ki = 0) puts an eigenvalue at z = 1 exactly: s = ln(z)/Ts = 0,
    whose damping ratio −Re(s)/|s| is 0/0. It was NaN, which a stored run's stability (and the
    min_damping limit) cannot hold; a mode that does not decay has damping 0."""
    from drivetune.engine.stability import damping_ratios_discrete

    ratios = damping_ratios_discrete(np.array([1.0 + 0j, 0.5, 0.0, np.exp(-0.01 + 0.02j)]), 5e-4)
    assert np.all(np.isfinite(ratios))
    np.testing.assert_allclose(ratios, [0.0, 1.0, 1.0, 0.01 / np.hypot(0.01, 0.02)], rtol=1e-12)


def test_the_robustness_map_is_each_plants_own_score_and_limits() -> None:
    from drivetune.engine.robustness import robustness_map

    problem = Problem.from_dict(
        {"structure": 1, "scenario": SHORT, "limits": {"shaft_torque_peak": 3.0}}
    )
    x = candidates(1, runs=(5,))[0]
    mapped = robustness_map(problem, x, (1.0, 3.0), (0.5, 1.0, 2.0))
    assert mapped.J.shape == (2, 3) and mapped.bounds == {"shaft_torque_peak": 3.0}
    for i, inertia in enumerate((1.0, 3.0)):
        for j, factor in enumerate((0.5, 1.0, 2.0)):
            one = Problem.from_dict(
                {"structure": 1, "scenario": SHORT,
                 "scenarios": {"inertia": [inertia], "plant.Tc": [factor * 0.0026]},
                 "limits": {"shaft_torque_peak": 3.0, "min_damping": 0.0}}
            )  # fmt: skip
            scored = one.evaluate(x[None, :])
            assert scored.limits is not None
            assert mapped.J[i, j] == scored.J[0] and mapped.stable[i, j] == scored.stable[0]
            for name in ("shaft_torque_peak", "min_damping"):
                assert mapped.limits[name][i, j] == scored.limits.values[name][0]
            margin = 3.0 - scored.limits.values["shaft_torque_peak"][0]
            assert mapped.margins["shaft_torque_peak"][i, j] == margin
            assert mapped.feasible[i, j] == (scored.stable[0] and margin >= 0.0)
    assert set(mapped.margins) == {"shaft_torque_peak"}  # the problem's limits only
    assert mapped.feasible.any() and not mapped.feasible.all()  # run 5 breaks 3.0 somewhere
    assert set(mapped.to_dict()["limits"]) == {
        "torque_peak", "shaft_torque_peak", "overshoot", "settling_time",
        "time_at_torque_limit", "min_damping",
    }  # fmt: skip


def test_an_ideal_feedback_map_is_over_inertia_alone() -> None:
    # the true derivatives of ideal feedback are eq. (1)'s at the problem's plant, so its map
    # cannot vary Tc: the factor 1 alone maps each inertia (it was refused naming "scenarios",
    # a field nobody gave, for every grid)
    from drivetune.engine.robustness import robustness_map

    problem = Problem.from_dict({"structure": 1, "scenario": SHORT, "ideal_feedback": True})
    x = candidates(1, runs=(5,))[0]
    mapped = robustness_map(problem, x, (1.0, 3.0), (1.0,))
    assert mapped.J.shape == (2, 1)
    for i, inertia in enumerate((1.0, 3.0)):
        one = Problem.from_dict(
            {"structure": 1, "scenario": SHORT, "ideal_feedback": True,
             "scenarios": {"inertia": [inertia]}, "limits": {"min_damping": 0.0}}
        )  # fmt: skip
        scored = one.evaluate(x[None, :])
        assert mapped.J[i, 0] == scored.J[0] and mapped.stable[i, 0] == scored.stable[0]
    with pytest.raises(EngineError) as refused:
        robustness_map(problem, x, (1.0,), (0.5, 1.0))
    assert refused.value.field == "tc" and "ideal_feedback" in refused.value.detail


def test_a_set_without_limits_skips_the_limits_statistics_and_keeps_its_terms() -> None:
    from drivetune.engine.simulation import run_batch

    problem = Problem.from_dict(
        {"structure": 1, "scenario": SHORT,
         "scenarios": {"inertia": [1.0, 3.0], "plant.Tc": [0.0013, 0.0026], "aggregate": "worst"}}
    )  # fmt: skip
    X = candidates(1)
    terms_only = run_batch(1, X, **problem.loop_arguments)
    both = run_batch(1, X, **problem.loop_arguments, per_lane=True)
    assert terms_only.lane_stats is None and both.lane_stats is not None
    assert terms_only.lane_sums is not None and both.lane_sums is not None
    assert np.array_equal(terms_only.lane_sums, both.lane_sums)
    assert np.array_equal(terms_only.sums, both.sums)
    assert both.lane_stats[0].max() > 0.0  # peak |me| was accumulated when asked
