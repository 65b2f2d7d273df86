"""Mantegna's Lévy steps: the scale of u, the step formula and the tail index of |s|."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import gamma

from drivetune.optimizers import OptimizerError
from drivetune.optimizers.levy import levy_steps, mantegna_draws, mantegna_sigma_u


def hill_tail_index(samples: np.ndarray, k: int) -> float:
    """Hill's estimator of the tail index from the ``k`` largest of ``samples`` (> 0)."""
    top = np.sort(samples)[::-1][: k + 1]
    return 1.0 / float(np.mean(np.log(top[:k] / top[k])))


def test_sigma_u_matches_the_closed_form_and_known_values() -> None:
    assert mantegna_sigma_u(1.5) == pytest.approx(0.696575, abs=5e-7)
    assert mantegna_sigma_u(1.0) == pytest.approx(1.0, abs=1e-15)  # Γ(2)·sin(π/2)/(Γ(1)·1·1)
    for beta in (0.5, 1.2, 1.8):
        expected = (
            gamma(1 + beta)
            * math.sin(math.pi * beta / 2)
            / (gamma((1 + beta) / 2) * beta * 2 ** ((beta - 1) / 2))
        ) ** (1 / beta)
        assert mantegna_sigma_u(beta) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("beta", [1.5, 1.0])
def test_empirical_scale_of_u_matches_sigma_u(beta: float) -> None:
    u, v = mantegna_draws(np.random.default_rng(11), (100_000,), beta)
    assert np.std(u) == pytest.approx(mantegna_sigma_u(beta), rel=0.01)
    assert np.std(v) == pytest.approx(1.0, rel=0.01)


def test_steps_are_u_over_v_to_the_one_over_beta_from_the_passed_rng() -> None:
    steps = levy_steps(np.random.default_rng(3), (4, 5), 1.5)
    u, v = mantegna_draws(np.random.default_rng(3), (4, 5), 1.5)
    # the C library's pow, as levy_steps takes it (numpy's SIMD power differs on AVX-512 hosts)
    scale = np.array([[math.pow(abs(x), 1 / 1.5) for x in row] for row in v.tolist()])
    np.testing.assert_array_equal(steps, u / scale)
    assert not np.array_equal(steps, levy_steps(np.random.default_rng(4), (4, 5), 1.5))


@pytest.mark.parametrize("beta", [1.5, 1.0])
def test_hill_tail_index_of_abs_steps_is_beta(beta: float) -> None:
    # 2e5 draws, k = 2000 order statistics: the estimator's standard error is β/√k ≈ 0.03.
    steps = np.abs(levy_steps(np.random.default_rng(5), (200_000,), beta))
    assert hill_tail_index(steps, 2000) == pytest.approx(beta, abs=0.15)


@pytest.mark.parametrize("beta", [1.5, 1.0])
def test_tail_constant_matches_the_standard_stable_law(beta: float) -> None:
    """With Mantegna's σu, P(|s| > x)·x^β → (2/π)·Γ(β)·sin(πβ/2), the stable law's constant.

    (P(|u|/|v|^(1/β) > x) ≈ P(|v| < (|u|/x)^β) = 2φ(0)·σu^β·E|z|^β·x^(−β), which equals the
    constant above exactly for Mantegna's σu.) A wrong σu scales the constant by its β-th power.
    """
    steps = np.abs(levy_steps(np.random.default_rng(9), (1_000_000,), beta))
    x = 20.0
    expected = 2 / math.pi * math.gamma(beta) * math.sin(math.pi * beta / 2)
    assert np.mean(steps > x) * x**beta == pytest.approx(expected, rel=0.06)


@pytest.mark.parametrize("beta", [0.0, 2.0, -1.0, 2.5])
def test_beta_outside_zero_two_is_rejected(beta: float) -> None:
    with pytest.raises(OptimizerError, match="levy_beta"):
        mantegna_sigma_u(beta)
