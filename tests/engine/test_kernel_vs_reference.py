"""The compiled kernel against the slow reference (testsupport/reference.py): max |Δ| ≤ 1e-6 p.u.

Every case runs at three inertias (T2 = 1, 3, 5·T2n) in one engine call, and each inertia
against its own reference run (solve_ivp between samples), on all five recorded signals.
"""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.parameters import Observer, Scenario
from drivetune.engine.simulation import LoopOptions, scenario_signals, simulate
from testsupport.engine_cases import PP1, PP2, PP3, s1, s2, s3
from testsupport.reference import reference_response

TOLERANCE = 1e-6  # p.u., the acceptance bound (measured: below 1e-12)
INERTIAS = (1.0, 3.0, 5.0)
SIGNALS = (
    ("omega_motor", "w1"),
    ("omega_load", "w2"),
    ("torque_motor", "me"),
    ("torque_shaft", "ms"),
    ("torque_shaft_estimate", "ms_hat"),
)


def short(wref: float = 1.0, noise_seed: int | None = None, horizon: float = 0.3) -> Scenario:
    """A shortened scenario (load step half-way) so the reference stays quick."""
    if noise_seed is None:
        return Scenario(horizon=horizon, load_time=horizon / 2, wref=wref)
    return Scenario(
        horizon=horizon, load_time=horizon / 2, wref=wref, noise_sigma=0.01, noise_seed=noise_seed
    )


def deviations(
    structure: int,
    gains: dict[str, float],
    scenario: Scenario,
    *,
    delay: str = "lag",
    ideal: bool = False,
    observer: Observer | None = None,
    inertias: tuple[float, ...] = INERTIAS,
) -> dict[str, float]:
    """Max |kernel − reference| per signal over all inertias; also checks the sample grid."""
    observer = observer or Observer()
    response = simulate(
        structure,
        gains,
        t2_scales=inertias,
        scenario=scenario,
        observer=observer,
        options=LoopOptions(delay=delay, ideal_feedback=ideal),
    )
    _, _, noise = scenario_signals(scenario, len(inertias))
    worst = {name: 0.0 for name, _ in SIGNALS}
    for lane, scale in enumerate(inertias):
        ref = reference_response(
            structure,
            gains,
            scale,
            scenario,
            noise[lane],
            delay=delay,
            ideal=ideal,
            observer_xi=observer.xi,
            observer_omega=observer.omega,
            observer_euler=observer.discretisation == "euler",
        )
        np.testing.assert_array_equal(response.load, ref["load"])
        np.testing.assert_allclose(response.t, ref["t"], rtol=0, atol=1e-15)
        for name, key in SIGNALS:
            signal = getattr(response, name)
            assert signal.shape == (len(inertias), scenario.steps)
            assert np.all(np.isfinite(signal))
            worst[name] = max(worst[name], float(np.max(np.abs(signal[lane] - ref[key]))))
    return worst


CASES = [
    # id, structure, gains, scenario, options
    ("s1-run5", 1, s1(5), short(1.0), {}),
    ("s1-run1-noise", 1, s1(1), short(0.25, noise_seed=1), {}),
    ("s1-poleplace-slow", 1, PP1, short(0.05, noise_seed=2), {}),
    ("s1-saturating", 1, {"kp": 30.0, "ki": 300.0, "k1": -0.5, "k4": 0.0}, short(1.0), {}),
    ("s1-ideal-noise", 1, s1(5), short(0.25, noise_seed=3), {"ideal": True}),
    (
        "s1-euler-observer",
        1,
        s1(5),
        short(1.0, noise_seed=4),
        {"observer": Observer(discretisation="euler")},
    ),
    ("s1-load-from-start", 1, s1(5), Scenario(horizon=0.3, load_time=0.0), {}),
    ("s1-load-off-grid", 1, s1(5), Scenario(horizon=0.3, load_time=0.10025, load=-0.7), {}),
    ("s1-load-after-end", 1, s1(5), Scenario(horizon=0.3, load_time=5.0), {}),
    ("s1-ts-1ms", 1, s1(5), Scenario(horizon=0.3, load_time=0.15, Ts=1e-3), {}),
    ("s2-poleplace", 2, PP2, short(1.0), {}),
    ("s2-run5-noise", 2, s2(5), short(0.25, noise_seed=5), {}),
    ("s2-run1-slow", 2, s2(1), short(0.05), {}),
    ("s2-unstable-run3", 2, s2(3), short(1.0), {}),
    ("s2-ideal-noise", 2, PP2, short(1.0, noise_seed=6), {"ideal": True}),
    ("s3-run5", 3, s3(5), short(1.0), {}),
    ("s3-run10-noise", 3, s3(10), short(0.25, noise_seed=7), {}),
    ("s3-run3-noise-slow", 3, s3(3), short(0.05, noise_seed=8), {}),
    ("s3-poleplace", 3, PP3, short(1.0), {}),
    ("s3-ideal-noise", 3, s3(5), short(0.25, noise_seed=9), {"ideal": True}),
    (
        "s3-observer-60",
        3,
        s3(5),
        short(1.0, noise_seed=10),
        {"observer": Observer(xi=0.8, omega=60.0)},
    ),
    ("s3-transport-20", 3, {**s3(5), "td": 0.01}, short(1.0), {"delay": "transport"}),
    (
        "s3-transport-160-noise",
        3,
        s3(10),
        short(0.25, noise_seed=11, horizon=0.5),
        {"delay": "transport"},
    ),
    ("s3-transport-406-unstable", 3, s3(5), short(1.0, horizon=1.0), {"delay": "transport"}),
    (
        "s3-transport-ideal",
        3,
        {**s3(5), "td": 0.01},
        short(1.0, noise_seed=12),
        {"delay": "transport", "ideal": True},
    ),
]


@pytest.mark.parametrize(
    ("structure", "gains", "scenario", "options"),
    [case[1:] for case in CASES],
    ids=[case[0] for case in CASES],
)
def test_kernel_matches_reference_short(structure, gains, scenario, options):
    worst = deviations(structure, gains, scenario, **options)
    assert max(worst.values()) <= TOLERANCE, worst


FULL_CASES = [
    ("s1-run5-noise", 1, s1(5), Scenario(noise_sigma=0.01, noise_seed=21)),
    ("s2-poleplace", 2, PP2, Scenario()),
    ("s3-run5-noise", 3, s3(5), Scenario(noise_sigma=0.01, noise_seed=23)),
]


@pytest.mark.parametrize(
    ("structure", "gains", "scenario"),
    [case[1:] for case in FULL_CASES],
    ids=[case[0] for case in FULL_CASES],
)
def test_kernel_matches_reference_full_horizon(structure, gains, scenario):
    """The default 2 s scoring scenario (load step at 1 s), 4,000 samples per inertia."""
    worst = deviations(structure, gains, scenario)
    assert max(worst.values()) <= TOLERANCE, worst


@pytest.mark.slow
@pytest.mark.parametrize("run", range(1, 13))
@pytest.mark.parametrize("structure", (1, 2, 3))
def test_kernel_matches_reference_every_table1_run(structure, run):
    """Every run of Table 1 at full horizon, with noise, at T2n and 3.6·T2n."""
    gains = {1: s1, 2: s2, 3: s3}[structure](run)
    scenario = Scenario(noise_sigma=0.01, noise_seed=100 + run)
    worst = deviations(structure, gains, scenario, inertias=(1.0, 3.6))
    assert max(worst.values()) <= TOLERANCE, worst


def test_reference_detects_a_small_model_change():
    """The comparison has teeth: a 0.1 % change of the observer bandwidth shows up above 1e-6."""
    scenario = short(1.0)
    response = simulate(1, s1(5), scenario=scenario, observer=Observer(omega=90.0))
    ref = reference_response(1, s1(5), 1.0, scenario, observer_omega=90.09)
    assert np.max(np.abs(response.torque_motor[0] - ref["me"])) > 10 * TOLERANCE


def test_noise_is_the_documented_seeded_gaussian():
    """scenario_signals draws lane-major N(0, σ²) noise from default_rng(noise_seed)."""
    scenario = Scenario(horizon=0.3, load_time=0.15, noise_sigma=0.01, noise_seed=42)
    _, _, noise = scenario_signals(scenario, 3)
    expected = np.random.default_rng(42).normal(0.0, 0.01, size=(3, scenario.steps))
    np.testing.assert_array_equal(noise, expected)
    # Lane 0 of a one-inertia run gets the same noise as lane 0 of a three-inertia run.
    one = simulate(1, s1(5), t2_scales=(1.0,), scenario=scenario)
    three = simulate(1, s1(5), t2_scales=(1.0, 3.0, 5.0), scenario=scenario)
    np.testing.assert_array_equal(one.torque_motor[0], three.torque_motor[0])
