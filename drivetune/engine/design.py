"""Pole placement (eqs. 9-16) and the reduced characteristic polynomials (eqs. 6-8).

The reduced model ignores the observer, the torque limit and Structure 3's delay, as the paper
does (MODEL.md section 2). Coefficients are returned highest power first (``numpy.roots`` order).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import Plant, check_finite, check_structure


def pole_placement_gains(
    structure: int, omega: float, xi: float, plant: Plant | None = None, t2_scale: float = 1.0
) -> dict[str, float]:
    """Gains that place the four reduced closed-loop poles at a double pair (eqs. 9-16).

    Parameters
    ----------
    structure : int
        1, 2 or 3. Structure 3 gets Structure 2's gains and ``td`` = 0 (the delay is ignored).
    omega, xi : float
        Resonant frequency ωrf (s⁻¹) and damping ξr of the desired polynomial (8),
        ``(s² + 2·ξr·ωrf·s + ωrf²)²``.
    plant : Plant
        Time constants; ``T2 = t2_scale·T2n``.
    """
    structure = check_structure(structure)
    omega = check_finite("omega", omega, positive=True)
    xi = check_finite("xi", xi, positive=True)
    plant = plant or Plant()
    try:
        gains = _placed(structure, omega, xi, plant, t2_scale)
    except (OverflowError, ZeroDivisionError):  # ``omega**4``, or T2 rounded to zero
        gains = {"kp": math.inf}
    if not all(math.isfinite(value) for value in gains.values()):
        T2 = plant.T2(t2_scale)
        field = "t2_scale" if T2 == 0.0 or not math.isfinite(1.0 / T2) else "omega"
        field = "xi" if field == "omega" and xi > omega else field
        raise EngineError(
            field,
            f"omega = {omega:g}, xi = {xi:g} at t2_scale = {t2_scale:g} place the poles with "
            "gains that are not finite numbers (beyond the float range)",
        )
    return gains


def _placed(
    structure: int, omega: float, xi: float, plant: Plant, t2_scale: float
) -> dict[str, float]:
    """Eqs. (9)-(16) as written (may overflow)."""
    T1, T2, Tc = plant.T1, plant.T2(t2_scale), plant.Tc
    kp = 4.0 * xi * omega**3 * T1 * T2 * Tc  # eq. (9)
    ki = omega**4 * T1 * T2 * Tc  # eq. (10)
    if structure == 1:
        return {
            "kp": kp,
            "ki": ki,
            "k1": (2.0 + 4.0 * xi**2) * omega**2 * T1 * Tc - ki * Tc - T1 / T2 - 1.0,  # eq. (11)
            "k4": 4.0 * xi * omega * T1 * Tc - kp * Tc,  # eq. (12)
        }
    gains = {
        "kp": kp,
        "ki": ki,
        "k1": (1.0 + 4.0 * xi**2) * omega**2 * T1 * Tc - T1 / T2 - 1.0,  # eq. (15)
        "k7": 1.0 / (omega**2 * T2) - Tc,  # eq. (16)
    }
    if structure == 3:
        gains["td"] = 0.0
    return gains


def characteristic_polynomial(
    structure: int, gains: Mapping[str, float], plant: Plant | None = None, t2_scale: float = 1.0
) -> np.ndarray:
    """Coefficients of the reduced closed-loop polynomial (6) (Structure 1) or (7) (2 and 3)."""
    structure = check_structure(structure)
    plant = plant or Plant()
    T1, T2, Tc = plant.T1, plant.T2(t2_scale), plant.Tc
    d = T1 * T2 * Tc
    kp, ki, k1 = gains["kp"], gains["ki"], gains["k1"]
    if structure == 1:
        k4 = gains["k4"]
        s3 = (kp * T2 * Tc + T2 * k4) / d
        s2 = (ki * T2 * Tc + T1 + T2 + T2 * k1) / d
    else:
        k7 = gains["k7"]
        s3 = kp * T2 * (Tc + k7) / d
        s2 = (ki * T2 * (Tc + k7) + T1 + T2 + T2 * k1) / d
    return np.array([1.0, s3, s2, kp / d, ki / d])


def desired_polynomial(omega: float, xi: float) -> np.ndarray:
    """Eq. (8): ``(s² + 2·ξr·ωrf·s + ωrf²)²``, highest power first."""
    quadratic = np.array([1.0, 2.0 * xi * omega, omega**2])
    return np.polymul(quadratic, quadratic)
