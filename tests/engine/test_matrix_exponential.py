"""The discretisation's matrix exponential: accurate against a 60-digit reference (that it gives
the same bits whatever BLAS kernel OpenBLAS picks is ``tests/test_machine_independence.py``)."""

from __future__ import annotations

import itertools
import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

from drivetune.engine.discretize import observer_matrices, plant_matrices
from drivetune.engine.matrix_exponential import expm
from drivetune.engine.parameters import Observer

EPS = np.finfo(np.float64).eps


def reference_expm(matrix: np.ndarray, digits: int = 60) -> np.ndarray:
    """Slow and obvious: Taylor series of degree 40 in 60-digit decimals, scaled to a norm of
    at most 0.01 and squared back."""
    n = matrix.shape[0]
    with localcontext() as context:
        context.prec = digits
        a = [[Decimal(float(v)) for v in row] for row in matrix]
        norm = max((sum(abs(a[i][j]) for i in range(n)) for j in range(n)), default=Decimal(0))
        squarings = 0
        while norm / 2**squarings > Decimal("0.01"):
            squarings += 1
        x = [[v / 2**squarings for v in row] for row in a]

        def product(p: list, q: list) -> list:
            return [[sum(p[i][k] * q[k][j] for k in range(n)) for j in range(n)] for i in range(n)]

        identity = [[Decimal(int(i == j)) for j in range(n)] for i in range(n)]
        result = identity
        for k in range(40, 0, -1):
            step = product(x, result)
            result = [[identity[i][j] + step[i][j] / k for j in range(n)] for i in range(n)]
        for _ in range(squarings):
            result = product(result, result)
        return np.array([[float(v) for v in row] for row in result])


def augmented(A: np.ndarray, B: np.ndarray, Ts: float) -> np.ndarray:
    n, m = B.shape
    matrix = np.zeros((n + m, n + m))
    matrix[:n, :n], matrix[:n, n:] = A, B
    return matrix * Ts


ENGINE_MATRICES = {
    **{
        f"plant T2={T2} Ts={Ts}": augmented(*plant_matrices(0.203, T2, 0.0026), Ts)
        for T2, Ts in itertools.product((0.203, 0.609), (1e-5, 5e-4, 1e-2))
    },
    **{
        f"observer xi={xi} omega={omega} Ts={Ts}": augmented(
            *observer_matrices(0.203, Observer(xi=xi, omega=omega)), Ts
        )
        for (xi, omega), Ts in itertools.product(((1.0, 90.0), (0.7, 500.0)), (1e-4, 5e-4))
    },
}


@pytest.mark.parametrize("name", ENGINE_MATRICES)
def test_every_entry_of_the_engines_exponentials_is_within_a_few_ulps(name: str) -> None:
    """The observer's states differ in scale by ω⁴; without balancing, scipy's result and an
    unbalanced scaling-and-squaring were off by 1e-12 relative in its entries."""
    matrix = ENGINE_MATRICES[name]
    exact = reference_expm(matrix)
    ours = expm(matrix)
    error = np.abs(ours - exact)
    assert np.all(error <= 4 * EPS * np.abs(exact)), (error / np.abs(exact)).max()


@pytest.mark.parametrize("seed", range(8))
def test_random_matrices_agree_with_the_reference_to_their_norm(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    matrix = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-2, 1.5)
    exact = reference_expm(matrix)
    error = np.abs(expm(matrix) - exact).max() / np.abs(exact).max()
    assert error <= 1e-13


def test_simple_exponentials_are_exact_or_within_a_few_ulps() -> None:
    """Exact where the series ends (zero, nilpotent); each squaring can double a rounding
    error, so exp(−3) (three squarings) is allowed 8 ulps."""
    np.testing.assert_array_equal(expm(np.zeros((4, 4))), np.eye(4))
    diagonal = expm(np.diag([-3.0, 0.25, 1.0]))
    for value, x in zip(np.diag(diagonal), (-3.0, 0.25, 1.0), strict=True):
        assert math.isclose(value, math.exp(x), rel_tol=8 * EPS)
    assert np.count_nonzero(diagonal - np.diag(np.diag(diagonal))) == 0
    nilpotent = expm(np.array([[0.0, 2.0], [0.0, 0.0]]))
    np.testing.assert_array_equal(nilpotent, [[1.0, 2.0], [0.0, 1.0]])


def test_an_overflowing_exponential_is_non_finite_and_a_non_square_matrix_refused() -> None:
    assert not np.all(np.isfinite(expm(np.array([[1e300, -1e300], [1e300, 1e300]]))))
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))
