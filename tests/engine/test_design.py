"""Pole placement (eqs. 9-16), characteristic polynomials (6)-(8) and the observer's poles."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine import (
    Observer,
    Plant,
    characteristic_polynomial,
    desired_polynomial,
    pole_placement_gains,
)
from drivetune.engine.discretize import discrete_observer, observer_matrices


@pytest.mark.parametrize("structure", [1, 2, 3])
@pytest.mark.parametrize(
    ("omega", "xi", "t2_scale"), [(30.0, 0.7, 1.0), (45.0, 1.0, 2.0), (20.0, 0.5, 3.6)]
)
def test_pole_placement_reproduces_desired_polynomial(structure, omega, xi, t2_scale):
    gains = pole_placement_gains(structure, omega, xi, t2_scale=t2_scale)
    actual = characteristic_polynomial(structure, gains, t2_scale=t2_scale)
    desired = desired_polynomial(omega, xi)
    np.testing.assert_allclose(actual, desired, rtol=1e-12)
    # Every root sits on the desired pair. A root of multiplicity m computed from coefficients is
    # only accurate to about eps**(1/m) relative (m = 4 when xi = 1), hence 1e-3·omega.
    pair = np.roots([1.0, 2.0 * xi * omega, omega**2])
    for root in np.roots(actual):
        assert np.min(np.abs(pair - root)) < 1e-3 * omega


def test_pole_placement_check_values_of_model_md():
    s1 = pole_placement_gains(1, 30.0, 0.7)
    s2 = pole_placement_gains(2, 30.0, 0.7)
    assert s1["kp"] == pytest.approx(11.37198, rel=1e-6)
    assert s1["ki"] == pytest.approx(121.84263, rel=1e-6)
    assert s1["k1"] == pytest.approx(-0.147992, abs=1e-6)
    assert s1["k4"] == pytest.approx(0.014768, abs=1e-6)
    assert s2["k1"] == pytest.approx(-0.306222, abs=1e-6)
    assert s2["k7"] == pytest.approx(0.0012986, abs=1e-7)
    poles = np.roots(characteristic_polynomial(1, s1))
    np.testing.assert_allclose(np.sort(poles.real), [-21.0] * 4, atol=1e-5)
    np.testing.assert_allclose(np.sort(np.abs(poles.imag)), [21.42428] * 4, atol=1e-4)


@pytest.mark.parametrize(("xi", "omega"), [(1.0, 90.0), (0.8, 50.0), (1.2, 200.0)])
def test_observer_error_dynamics_have_the_design_poles(xi, omega):
    """e = x − x̂ obeys ė = A·e (A of the observer with the measurement fed back): its
    characteristic polynomial is (s² + 2ξo·ωo·s + ωo²)² (eq. 18)."""
    T1 = Plant().T1
    A, _ = observer_matrices(T1, Observer(xi=xi, omega=omega))
    np.testing.assert_allclose(np.poly(A), desired_polynomial(omega, xi), rtol=1e-9)


def test_observer_discretisations_map_the_poles():
    """ZOH maps the quadruple pole −ωo to exp(−ωo·Ts); forward Euler to 1 − ωo·Ts."""
    T1, Ts = Plant().T1, 0.5e-3
    exact_a, _ = discrete_observer(T1, Observer(omega=90.0), Ts)
    euler_a, _ = discrete_observer(T1, Observer(omega=90.0, discretisation="euler"), Ts)
    np.testing.assert_allclose(np.poly(exact_a), np.poly([np.exp(-90.0 * Ts)] * 4), atol=1e-12)
    np.testing.assert_allclose(np.poly(euler_a), np.poly([1.0 - 90.0 * Ts] * 4), atol=1e-12)


def test_pole_placement_rejects_bad_input():
    with pytest.raises(ValueError, match="structure"):
        pole_placement_gains(4, 30.0, 0.7)
    with pytest.raises(ValueError, match="omega"):
        pole_placement_gains(1, -1.0, 0.7)
    with pytest.raises(ValueError, match="xi"):
        pole_placement_gains(1, 30.0, float("nan"))


@pytest.mark.parametrize(
    ("structure", "omega", "xi", "t2_scale"),
    [
        (1, 1e100, 0.7, 1.0),
        (1, 30.0, 1e200, 1.0),
        (2, 1e80, 0.7, 1.0),
        (2, 30.0, 0.7, 1e-320),
        (1, 30.0, 0.7, 5e-324),
    ],
)
def test_pole_placement_refuses_gains_beyond_the_float_range(structure, omega, xi, t2_scale):
    """``omega ** 3`` overflowed as an OverflowError (the CLI's "internal error"), or gave gains
    of infinity without a word: gains that are not finite numbers are refused."""
    with pytest.raises(ValueError, match="finite") as refused:
        pole_placement_gains(structure, omega, xi, t2_scale=t2_scale)
    assert getattr(refused.value, "field", None) in ("omega", "xi", "t2_scale")
