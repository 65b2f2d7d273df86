"""Physical sanity of the closed loop: settling after the load step, the torque limit, limits
of Structure 3, zero inputs, linearity, and the observer's error dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine.discretize import discrete_observer, observer_matrices
from drivetune.engine.parameters import Observer, Plant, Scenario
from drivetune.engine.simulation import LoopOptions, simulate
from testsupport.engine_cases import (
    PP1,
    PP2,
    PP3,
    STRUCTURE2_STABLE_RUNS,
    TABLE1_S1,
    TABLE1_S3,
    gains,
    s1,
    s2,
    s3,
)

SIGNALS = ("omega_motor", "omega_load", "torque_motor", "torque_shaft", "torque_shaft_estimate")

TABLE1 = [(1, gains(1, row), f"s1-run{i + 1}") for i, row in enumerate(TABLE1_S1)] + [
    (3, gains(3, row), f"s3-run{i + 1}") for i, row in enumerate(TABLE1_S3)
]


def end_errors(response):
    """End-of-horizon deviations from the loaded steady state ω1 = ω2 = ωr, me = ms = mL."""
    wr, mL = response.wref[-1], response.load[-1]
    return {
        "w2": np.abs(response.omega_load[:, -1] - wr).max(),
        "torsion": np.abs(response.omega_motor[:, -1] - response.omega_load[:, -1]).max(),
        "me": np.abs(response.torque_motor[:, -1] - mL).max(),
        "ms": np.abs(response.torque_shaft[:, -1] - mL).max(),
        "estimate": np.abs(
            response.torque_shaft_estimate[:, -1] - response.torque_shaft[:, -1]
        ).max(),
    }


@pytest.mark.parametrize(("structure", "g"), [c[:2] for c in TABLE1], ids=[c[2] for c in TABLE1])
def test_table1_gains_recover_from_the_load_step(structure, g):
    """Default scenario (load 1 p.u. at 1 s, 2 s horizon) at T2 = 1, 3, 5·T2n.

    Measured worst over the 24 runs: ω2 2.7e-4, ω1 − ω2 2.2e-4, me 4.7e-3, ms 3.9e-3 (all at
    5·T2n, Structure 3), m̂s − ms 7.2e-5; the speed dip after the step is at least 0.052 p.u.
    """
    r = simulate(structure, g, t2_scales=(1.0, 3.0, 5.0))
    assert r.load[0] == 0.0 and r.load[-1] == 1.0
    err = end_errors(r)
    assert err["w2"] <= 1e-3, err
    assert err["torsion"] <= 1e-3, err
    assert err["me"] <= 1e-2, err
    assert err["ms"] <= 1e-2, err
    assert err["estimate"] <= 1e-3, err
    # the load step did disturb the speed (so the recovery above is not vacuous)
    after = r.omega_load[:, r.load_step_index :]
    assert np.all(after.min(axis=1) < r.wref[-1] - 0.03)
    # and just before the step the drive ran unloaded near the reference speed (measured: ω2 off
    # by at most 4.7e-3, |me| at most 0.20, both at 5·T2n)
    before = r.load_step_index - 1
    assert np.all(np.abs(r.omega_load[:, before] - r.wref[before]) < 1e-2)
    assert np.all(np.abs(r.torque_motor[:, before]) < 0.5)


@pytest.mark.parametrize(
    ("structure", "g"),
    [(2, s2(run + 1)) for run in STRUCTURE2_STABLE_RUNS] + [(1, PP1), (2, PP2)],
    ids=[f"s2-run{run + 1}" for run in STRUCTURE2_STABLE_RUNS] + ["s1-poleplace", "s2-poleplace"],
)
def test_other_stable_gains_recover_at_nominal_inertia(structure, g):
    """Measured at T2n: ω2 1.3e-4, ω1 − ω2 1.2e-4, me 4.3e-3, m̂s − ms 1.3e-4."""
    err = end_errors(simulate(structure, g, t2_scales=(1.0,)))
    assert err["w2"] <= 1e-3 and err["torsion"] <= 1e-3, err
    assert err["me"] <= 1e-2 and err["ms"] <= 1e-2 and err["estimate"] <= 1e-3, err


def test_recovery_at_other_speeds():
    """The load step is rejected at ωr = 0.05 and 0.25 p.u. as well (Table 1 run 5)."""
    for wref in (0.05, 0.25):
        for structure, g in ((1, s1(5)), (3, s3(5))):
            r = simulate(structure, g, t2_scales=(1.0, 3.0), scenario=Scenario(wref=wref))
            err = end_errors(r)
            assert err["w2"] <= 1e-3 and err["me"] <= 1e-2, (wref, structure, err)


AGGRESSIVE = [
    (1, {"kp": 30.0, "ki": 300.0, "k1": -0.5, "k4": 0.05}),
    (1, {"kp": 0.0, "ki": 300.0, "k1": 0.0, "k4": 0.0}),  # unstable: never settles
    (1, {"kp": 1000.0, "ki": 1e5, "k1": -10.0, "k4": -1.0}),
    (2, s2(3)),  # unstable without the lag
    (3, {"kp": 30.0, "ki": 300.0, "k1": 0.5, "k7": -0.01, "td": 0.001}),
]


@pytest.mark.parametrize("noise", (0.0, 0.02), ids=["clean", "noisy"])
def test_torque_never_exceeds_the_limit(noise):
    scenario = Scenario(noise_sigma=noise, noise_seed=1)
    every = [(1, g) for _, g, _ in TABLE1[:12]] + [(3, g) for _, g, _ in TABLE1[12:]] + AGGRESSIVE
    reached = 0
    for structure, g in every:
        r = simulate(structure, g, t2_scales=(1.0, 3.6, 5.0), scenario=scenario)
        peak = np.abs(r.torque_motor).max()
        assert peak <= 3.0, (structure, g, peak)
        reached += peak == 3.0
    assert reached >= len(AGGRESSIVE)  # the limit is really hit, and held exactly


def test_a_lower_torque_limit_is_respected():
    r = simulate(1, s1(5), t2_scales=(1.0, 3.6), plant=Plant(torque_limit=1.5))
    assert np.abs(r.torque_motor).max() == 1.5
    assert r.torque_limit == 1.5


@pytest.mark.parametrize("delay", ("lag", "transport"))
@pytest.mark.parametrize("ideal", (False, True), ids=["observer", "ideal"])
def test_structure3_without_delay_is_structure2(delay, ideal):
    """td = 1e-9 s: the lag passes ṁs through, the transport delay is 0 samples."""
    scenario = Scenario(noise_sigma=0.01, noise_seed=4)
    options = LoopOptions(delay=delay, ideal_feedback=ideal)
    for g2 in (s2(5), PP2, s2(10)):
        three = simulate(
            3, {**g2, "td": 1e-9}, t2_scales=(1.0, 3.0, 5.0), scenario=scenario, options=options
        )
        two = simulate(
            2,
            g2,
            t2_scales=(1.0, 3.0, 5.0),
            scenario=scenario,
            options=LoopOptions(ideal_feedback=ideal),
        )
        for name in SIGNALS:
            assert np.max(np.abs(getattr(three, name) - getattr(two, name))) <= 1e-12, name
    # while a real delay does change the response
    lagged = simulate(3, s3(5), scenario=scenario, options=options)
    plain = simulate(2, s2(5), scenario=scenario, options=LoopOptions(ideal_feedback=ideal))
    assert np.max(np.abs(lagged.torque_motor - plain.torque_motor)) > 1e-3


@pytest.mark.parametrize("structure", (1, 2, 3))
@pytest.mark.parametrize(
    "options",
    [LoopOptions(), LoopOptions(ideal_feedback=True), LoopOptions(delay="transport")],
    ids=["observer", "ideal", "transport"],
)
def test_zero_reference_and_zero_load_give_all_zero_signals(structure, options):
    g = {1: s1(5), 2: s2(5), 3: s3(10)}[structure]
    r = simulate(
        structure,
        g,
        t2_scales=(1.0, 3.6),
        scenario=Scenario(wref=0.0, load=0.0),
        options=options,
    )
    for name in SIGNALS:
        assert np.all(getattr(r, name) == 0.0), name


@pytest.mark.parametrize(("structure", "g"), [(1, PP1), (3, PP3)], ids=["s1", "s3"])
def test_unsaturated_response_is_linear_in_reference_and_load(structure, g):
    """Below the torque limit the loop is linear: doubling ωr and mL doubles every signal."""
    small = simulate(structure, g, t2_scales=(1.0, 3.0), scenario=Scenario(wref=0.01, load=0.01))
    double = simulate(structure, g, t2_scales=(1.0, 3.0), scenario=Scenario(wref=0.02, load=0.02))
    assert np.abs(double.torque_motor).max() < 3.0
    for name in SIGNALS:
        a, b = getattr(small, name), getattr(double, name)
        assert np.max(np.abs(b - 2.0 * a)) <= 1e-12 * np.max(np.abs(b)), name


@pytest.mark.parametrize(("xi", "omega"), [(1.0, 90.0), (0.7, 50.0), (1.0, 300.0)])
def test_observer_error_dynamics_have_the_design_poles(xi, omega):
    """Error polynomial (s² + 2ξo·ωo·s + ωo²)² (MODEL.md section 3), and its exact ZOH image."""
    observer = Observer(xi=xi, omega=omega)
    A, _ = observer_matrices(0.203, observer)
    quadratic = np.array([1.0, 2.0 * xi * omega, omega**2])
    np.testing.assert_allclose(np.poly(A), np.polymul(quadratic, quadratic), rtol=1e-9)
    # the discrete observer's eigenvalues are exp(p·Ts) of the continuous poles p
    Ts = 0.5e-3
    phi, _ = discrete_observer(0.203, observer, Ts)
    poles = np.roots(quadratic)
    expected = np.poly(np.exp(np.concatenate([poles, poles]) * Ts))
    np.testing.assert_allclose(np.poly(phi), expected.real, rtol=0, atol=1e-9)
    # Euler: I + A·Ts
    phi_euler, _ = discrete_observer(
        0.203, Observer(xi=xi, omega=omega, discretisation="euler"), Ts
    )
    np.testing.assert_allclose(phi_euler, np.eye(4) + A * Ts, rtol=0, atol=0)
