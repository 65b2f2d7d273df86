"""The matrix exponential of the small matrices of the discretisation, the same bits everywhere.

Scaling and squaring with a Taylor polynomial (Moler & Van Loan, "Nineteen dubious ways to
compute the exponential of a matrix, twenty-five years later", SIAM Review 45(1), 2003, method 3
with squaring): ``exp(X) = exp(X / 2^s)^(2^s)`` with ``s`` the least power that brings the
1-norm of ``X / 2^s`` to at most 1/2, where a Taylor polynomial of degree 18 is exact to double
precision (truncation error below ``0.5^19 / 19! ≈ 1.6e-23``, relative to a norm of at least
``exp(-1/2)``). The polynomial is evaluated in Horner form (the smallest terms summed first).

Everything is plain Python floating point — one IEEE-754 rounding per operation, in a fixed
order, no fused multiply-adds, no BLAS — so every machine computes the same bits (a test says so
against different OpenBLAS kernels). The matrices here are at most 6 × 6: about 0.3 ms a call.
"""

from __future__ import annotations

import math

import numpy as np

#: Degree of the Taylor polynomial.
TAYLOR_DEGREE = 18
#: Largest 1-norm of the scaled matrix.
SCALED_NORM = 0.5
#: Balancing sweeps at most (it converges in a few; the bound only guarantees an end).
MAX_BALANCING_SWEEPS = 64

Matrix = list[list[float]]


def _sum(values: list[float]) -> float:
    """The correctly rounded sum (``math.fsum``), or, when that overflows or meets ``inf − inf``,
    the left-to-right IEEE sum: non-finite in, non-finite out, as plain arithmetic has it."""
    try:
        return math.fsum(values)
    except (OverflowError, ValueError):
        total = 0.0
        for value in values:
            total += value
        return total


def _product(a: Matrix, b: Matrix) -> Matrix:
    columns = list(zip(*b, strict=True))
    return [[_sum([x * y for x, y in zip(row, col, strict=True)]) for col in columns] for row in a]


def _balance(a: Matrix) -> list[int]:
    """Exponents ``e`` of a diagonal ``D = diag(2^e)`` that make the rows and columns of
    ``D⁻¹·A·D`` of similar norms (Parlett & Reinsch's balancing, with powers of two, so the
    scaling is exact). The observer's states differ in scale by ``ω⁴``: unbalanced, its norm
    needs a dozen more squarings, and each costs accuracy."""
    n = len(a)
    exponents = [0] * n
    changed = True
    for _ in range(MAX_BALANCING_SWEEPS):
        if not changed:
            break
        changed = False
        for i in range(n):
            column = _sum([abs(a[k][i]) for k in range(n) if k != i])
            row = _sum([abs(a[i][k]) for k in range(n) if k != i])
            if column == 0.0 or row == 0.0:
                continue
            step = 0
            while math.ldexp(column, step + 1) < math.ldexp(row, -(step + 1)):
                step += 1
            while math.ldexp(column, step - 1) > math.ldexp(row, -(step - 1)):
                step -= 1
            if step == 0 or abs(step) == 1:
                continue
            # a ← D_i⁻¹·a·D_i with D_i = 2^step at i: column i times 2^step, row i over it.
            for k in range(n):
                a[k][i] = math.ldexp(a[k][i], step)
                a[i][k] = math.ldexp(a[i][k], -step)
            exponents[i] += step
            changed = True
    return exponents


def expm(matrix: np.ndarray) -> np.ndarray:
    """``exp(matrix)`` of a small square float64 matrix.

    A matrix whose exponential overflows (or with non-finite entries) gives non-finite entries,
    as ``scipy.linalg.expm`` does; the problem's checks refuse or penalise them.

    Raises
    ------
    ValueError
        For a matrix that is not square.
    """
    a = np.asarray(matrix, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"matrix: must be square, got shape {a.shape}")
    n = a.shape[0]
    balanced = [[float(v) for v in row] for row in a]
    exponents = _balance(balanced)
    norm = max((_sum([abs(balanced[i][j]) for i in range(n)]) for j in range(n)), default=0.0)
    squarings = 0
    while math.ldexp(norm, -squarings) > SCALED_NORM:  # exact: powers of two only
        squarings += 1
    scaled = [[math.ldexp(v, -squarings) for v in row] for row in balanced]  # exact
    identity = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    result = identity
    for k in range(TAYLOR_DEGREE, 0, -1):  # I + X/1·(I + X/2·(… (I + X/m)))
        step = _product(scaled, result)
        result = [[identity[i][j] + step[i][j] / k for j in range(n)] for i in range(n)]
    for _ in range(squarings):
        result = _product(result, result)
    # exp(A) = D·exp(D⁻¹·A·D)·D⁻¹
    unbalanced = [
        [math.ldexp(result[i][j], exponents[i] - exponents[j]) for j in range(n)] for i in range(n)
    ]
    return np.array(unbalanced, dtype=np.float64)
