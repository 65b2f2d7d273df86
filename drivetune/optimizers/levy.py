"""Lévy-stable steps by Mantegna's algorithm.

Mantegna, R. N. (1994). Fast, accurate algorithm for numerical simulation of Lévy stable
stochastic processes. *Physical Review E*, 49(5), 4677–4683.

A step is ``s = u / |v|**(1/β)`` with ``u ~ N(0, σu²)`` and ``v ~ N(0, 1)``, where

    σu(β) = [Γ(1+β)·sin(πβ/2) / (Γ((1+β)/2)·β·2^((β−1)/2))]^(1/β),

so that ``|s|`` has a power-law tail ``P(|s| > x) ~ x^(−β)`` (tail index β).
"""

from __future__ import annotations

import math

import numpy as np

from drivetune.optimizers.errors import OptimizerError

__all__ = ["mantegna_sigma_u", "mantegna_draws", "levy_steps"]


def _check_beta(beta: float) -> float:
    beta = float(beta)
    if not 0.0 < beta < 2.0:
        raise OptimizerError("levy_beta", f"must be in (0, 2), got {beta!r}")
    return beta


def mantegna_sigma_u(beta: float) -> float:
    """Standard deviation σu of the numerator ``u`` of Mantegna's step.

    Parameters
    ----------
    beta
        Stability index β, ``0 < β < 2``.

    Returns
    -------
    float
        σu(β); ``mantegna_sigma_u(1.5) = 0.696575…``.
    """
    beta = _check_beta(beta)
    numerator = math.gamma(1.0 + beta) * math.sin(math.pi * beta / 2.0)
    denominator = math.gamma((1.0 + beta) / 2.0) * beta * 2.0 ** ((beta - 1.0) / 2.0)
    sigma: float = (numerator / denominator) ** (1.0 / beta)
    return sigma


def mantegna_draws(
    rng: np.random.Generator, shape: tuple[int, ...], beta: float
) -> tuple[np.ndarray, np.ndarray]:
    """The two Gaussian draws of Mantegna's step: ``u ~ N(0, σu(β)²)``, then ``v ~ N(0, 1)``.

    Parameters
    ----------
    rng
        Source of the draws: first all of ``u``, then all of ``v``.
    shape
        Shape of each.
    beta
        Stability index β, ``0 < β < 2``.

    Returns
    -------
    u, v : numpy.ndarray
        Float64 arrays of ``shape``.
    """
    u = rng.normal(0.0, mantegna_sigma_u(beta), size=shape)
    v = rng.normal(0.0, 1.0, size=shape)
    return u, v


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], beta: float) -> np.ndarray:
    """Draw Lévy steps ``s = u / |v|**(1/β)`` of the given shape.

    Parameters
    ----------
    rng
        Source of the draws, consumed as by :func:`mantegna_draws`.
    shape
        Output shape.
    beta
        Stability index β, ``0 < β < 2``.

    Returns
    -------
    numpy.ndarray
        Float64 steps of ``shape``; ``|s|`` has tail index β.
    """
    u, v = mantegna_draws(rng, shape, beta)
    exponent = 1.0 / float(beta)
    # the C library's pow, one value at a time: numpy's SIMD power (AVX-512 hosts) differs in the
    # last bit of some values, and a seeded run must be the same bits on every machine
    scale = np.array([math.pow(a, exponent) for a in np.abs(v).ravel().tolist()])
    steps: np.ndarray = u / scale.reshape(v.shape)
    return steps
