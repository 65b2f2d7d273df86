"""Unstable and diverging gains: finite penalties and flags (MODEL.md sections 6 and 10).

The stability oracle is the reference's own linearised sampled-data loop
(``testsupport.reference.reference_loop_matrix``), first checked against the compiled loop.
"""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.parameters import GAIN_LIMITS, GAIN_NAMES, Plant, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import simulate
from drivetune.engine.stability import stability_sweep
from tests.helpers.engine import score_gains
from testsupport.engine_cases import PP1, PP2, PP3, TABLE1_S1, TABLE1_S3, gains, s1, s2, s3
from testsupport.reference import reference_loop_matrix, spectral_radius


def row(structure: int, g: dict[str, float]) -> np.ndarray:
    return np.array([[g[name] for name in GAIN_NAMES[structure]]])


@pytest.mark.parametrize(
    ("structure", "g", "ideal"),
    [(1, PP1, False), (2, PP2, False), (3, PP3, False), (1, s1(5), True), (3, s3(5), True)],
    ids=["s1", "s2", "s3", "s1-ideal", "s3-ideal"],
)
def test_reference_loop_matrix_reproduces_the_unsaturated_kernel(structure, g, ideal):
    """x[k] = x_eq + F^k·(x[0] − x_eq) for a small step (no saturation, no load)."""
    from drivetune.engine.simulation import LoopOptions

    wr, scale = 0.01, 3.0
    scenario = Scenario(horizon=0.5, wref=wr, load=0.0)
    r = simulate(
        structure,
        g,
        t2_scales=(scale,),
        scenario=scenario,
        options=LoopOptions(ideal_feedback=ideal),
    )
    assert np.abs(r.torque_motor).max() < 3.0
    F = reference_loop_matrix(structure, g, scale, ideal=ideal)
    x_eq = np.array([wr, wr, 0.0, wr, 0.0, 0.0, 0.0, 0.0, wr, 0.0])
    deviation = -x_eq
    worst = 0.0
    for k in range(scenario.steps):
        x = x_eq + deviation
        deviation = F @ deviation
        me_k = (x_eq + deviation)[7]  # the torque decided at sample k is the next state's me
        got = [r.omega_motor[0, k], r.omega_load[0, k], r.torque_shaft[0, k]]
        got += [r.torque_shaft_estimate[0, k], r.torque_motor[0, k]]
        want = [x[0], x[1], x[2], x[4], me_k]
        worst = max(worst, float(np.max(np.abs(np.subtract(got, want)))))
    assert worst <= 1e-12


TABLE1_ROWS = [(1, gains(1, r)) for r in TABLE1_S1] + [(3, gains(3, r)) for r in TABLE1_S3]


def test_designed_gains_are_linearly_stable_and_scored_stable():
    cases = TABLE1_ROWS + [(1, PP1), (2, PP2), (3, PP3)]
    for structure, g in cases:
        for scale in (1.0, 3.6):
            assert spectral_radius(structure, g, scale) < 1.0, (structure, g, scale)
        J, stable = score_gains(Problem(structure=structure), g)
        assert stable and 0.0 < J < 1.0, (structure, g, J)


def test_engine_full_loop_eigenvalues_match_the_reference():
    """stability_sweep's full-loop spectral radius equals the reference matrix's."""
    for structure, g in [(1, s1(5)), (2, PP2), (3, s3(5)), (1, {**PP1, "kp": 0.0})]:
        sweep = stability_sweep(structure, g, t2_scales=(1.0, 3.0, 5.0))
        expected = [spectral_radius(structure, g, s) for s in (1.0, 3.0, 5.0)]
        np.testing.assert_allclose(sweep.full_loop.max_abs_eigenvalue, expected, atol=1e-9)
        assert sweep.stable == all(e < 1.0 for e in expected)


def assert_penalised(problem: Problem, x: np.ndarray) -> float:
    result = problem.evaluate(x)
    J = float(result.J[0])
    assert np.isfinite(J)
    assert not result.stable[0]
    assert problem.penalty <= J <= 2.0 * problem.penalty
    return J


UNSTABLE = [
    # id, structure, gains (all with spectral radius > 1 + 1e-6, except the first: |z| = 1)
    ("s1-no-kp-undamped", 1, {"kp": 0.0, "ki": 300.0, "k1": 0.0, "k4": 0.0}),
    ("s1-no-kp-k1", 1, {"kp": 0.0, "ki": 300.0, "k1": 0.2, "k4": 0.0}),
    ("s1-neg-k1-neg-k4", 1, {"kp": 5.0, "ki": 300.0, "k1": -0.5, "k4": -0.05}),
    ("s1-neg-k4", 1, {"kp": 30.0, "ki": 157.0, "k1": 0.2, "k4": -0.05}),
    ("s1-k1-minus10", 1, {"kp": 30.0, "ki": 157.0, "k1": -10.0, "k4": 0.0}),
    ("s2-table1-run3", 2, s2(3)),
    ("s2-table1-run6", 2, s2(6)),
]


@pytest.mark.parametrize(
    ("structure", "g"), [c[1:] for c in UNSTABLE], ids=[c[0] for c in UNSTABLE]
)
def test_linearly_unstable_gains_are_penalised(structure, g):
    radius = max(spectral_radius(structure, g, s) for s in (1.0, 3.6))
    if all(g[name] == 0.0 for name in GAIN_NAMES[structure] if name != "ki"):
        assert radius >= 1.0 - 1e-12  # pure integral control of a lossless plant: undamped
    else:
        assert radius > 1.0 + 1e-6
    assert_penalised(Problem(structure=structure), row(structure, g))


def test_transport_delay_of_run5_is_unstable_as_model_md_says():
    """MODEL.md section 2: a 0.203 s transport delay destabilises run 5 (the lag does not)."""
    x = row(3, s3(5))
    assert_penalised(Problem(structure=3, delay="transport"), x)
    assert Problem(structure=3).evaluate(x).stable[0]


def test_diverging_run_is_flagged_and_finite():
    """k4 = −1: the speeds run away past the divergence limit (|w1| + |w2| > 10 p.u.)."""
    g = {"kp": 30.0, "ki": 157.0, "k1": 0.0, "k4": -1.0}
    r = simulate(1, g, t2_scales=(1.0, 3.6))
    assert (np.abs(r.omega_motor) + np.abs(r.omega_load)).max() > 10.0
    problem = Problem(structure=1)
    assert_penalised(problem, row(1, g))
    # with a looser divergence limit the same run is still caught by its saturated tail
    assert_penalised(problem.with_changes(divergence_limit=1e6), row(1, g))


def test_a_low_divergence_limit_flags_an_otherwise_stable_run():
    problem = Problem(structure=1, divergence_limit=1.5)  # the speeds reach about 2 p.u.
    assert_penalised(problem, row(1, s1(5)))
    assert Problem(structure=1).evaluate(row(1, s1(5))).stable[0]


def _unchecked(dataclass_type, **values):  # test helper
    """An engine parameter object built around its own range checks (they refuse these values
    since issue 13), to reach the kernel's defence against non-finite runs."""
    obj = object.__new__(dataclass_type)
    for name, value in {**dataclass_type().to_dict(), **values}.items():
        object.__setattr__(obj, name, value)
    return obj


def test_overflowing_problems_are_refused_when_built():
    with pytest.raises(ValueError, match="^scenario.load"):
        Problem(structure=1, scenario=Scenario(load=1e300))
    with pytest.raises(ValueError, match="^plant.Tc"):
        Problem(structure=1, plant=Plant(Tc=1e-300))


@pytest.mark.parametrize(
    "changes",
    [
        {"scenario": _unchecked(Scenario, load=1e300)},
        {"plant": _unchecked(Plant, Tc=1e-300)},
    ],
    ids=["overflowing-load", "overflowing-plant"],
)
def test_non_finite_runs_score_twice_the_penalty(changes):
    problem = Problem(structure=1)
    for name, value in changes.items():
        object.__setattr__(problem, name, value)
    result = problem.evaluate(np.vstack([row(1, s1(5)), row(1, s1(1))]))
    assert np.all(np.isfinite(result.J))
    np.testing.assert_array_equal(result.J, 2.0 * problem.penalty)
    assert not result.stable.any()


def test_custom_penalty_is_used():
    problem = Problem(structure=2, penalty=50.0)
    J = assert_penalised(problem, row(2, s2(3)))
    assert J < 1000.0


@pytest.mark.parametrize("structure", (1, 2, 3))
def test_scores_are_finite_over_the_whole_admissible_box(structure):
    """Random gains anywhere inside GAIN_LIMITS: every J finite; flags and penalties consistent."""
    problem = Problem(structure=structure)
    names = GAIN_NAMES[structure]
    lo = np.array([GAIN_LIMITS[n][0] for n in names])
    hi = np.array([GAIN_LIMITS[n][1] for n in names])
    rng = np.random.default_rng(structure)
    # log-uniform magnitudes, so that small gains are sampled as well as huge ones
    X = lo + (hi - lo) * rng.random((64, len(names))) ** 4
    result = problem.evaluate(X)
    assert np.all(np.isfinite(result.J))
    assert np.all(result.J[~result.stable] >= problem.penalty)
    assert np.all(result.J[result.stable] < problem.penalty)
    assert (~result.stable).sum() > 10


# Linearly unstable gains that Problem.evaluate scores as stable (bug; found by a random scan of
# the default box against the reference's linearised loop). Their saturated limit cycle happens
# not to touch the torque limit in the last 5 % of the horizon and the speeds stay below the
# divergence limit, so neither heuristic fires.
MISSED = [
    # id, structure, candidate, spectral radius at (T2n, 3.6·T2n)
    ("s1", 1, (5.8783, 2.5463, -0.0391, 0.0466)),  # 1.00157, 1.00056; J = 0.837
    ("s2", 2, (1.3939, 1.7163, 0.4256, 0.0047)),  # 1.00165, 1.00107; J = 0.859
    ("s3", 3, (1.9843, 162.9682, -0.0882, -0.0099, 0.0567)),  # 1.00281, 1.00304; J = 1.316
]


@pytest.mark.parametrize(("structure", "x"), [c[1:] for c in MISSED], ids=[c[0] for c in MISSED])
def test_linearly_unstable_limit_cycles_are_flagged(structure, x):
    g = dict(zip(GAIN_NAMES[structure], x, strict=True))
    radius = max(spectral_radius(structure, g, s) for s in (1.0, 3.6))
    assert radius > 1.0015  # grows by more than e^6 over the 4,000 samples, if unsaturated
    # (tail max |me| of these: 2.69, 1.97, 2.74 — well clear of the 3 p.u. limit)
    assert_penalised(Problem(structure=structure), np.array([x]))


def test_undamped_oscillation_is_flagged():
    """kp = k1 = k4 = 0: the loop is undamped (|z| = 1); ω2 swings ±0.19 p.u. to the end."""
    g = {"kp": 0.0, "ki": 3e4, "k1": 0.0, "k4": 0.0}
    assert spectral_radius(1, g, 1.0) >= 1.0 - 1e-12
    r = simulate(1, g, t2_scales=(1.0,))
    tail = r.omega_load[0, -400:]
    assert tail.max() - tail.min() > 0.2  # still oscillating at the end of the horizon
    assert_penalised(Problem(structure=1), row(1, g))
