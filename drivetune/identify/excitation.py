"""An identification experiment's reference: a step with a pseudo-random binary sequence on it.

The step moves the drive to its operating speed; the binary sequence (±amplitude, each bit held
for ``bit_time``) excites the shaft's resonance and anti-resonance so that T1, T2 and Tc are
separable in one experiment. The bits come from the caller's generator.
"""

from __future__ import annotations

import math

import numpy as np

from drivetune.identify.errors import IdentificationError


def step_with_prbs(
    steps: int,
    Ts: float,
    *,
    level: float,
    amplitude: float,
    bit_time: float,
    rng: np.random.Generator,
) -> list[float]:
    """One reference value per sample: ``level + amplitude·b(t)`` with ``b`` random ±1 bits."""
    if steps < 1:
        raise IdentificationError("steps", f"must be at least 1, got {steps}")
    if not (math.isfinite(bit_time) and bit_time >= Ts > 0):
        raise IdentificationError("bit_time", f"must be at least Ts = {Ts!r}, got {bit_time!r}")
    per_bit = max(1, int(round(bit_time / Ts)))
    bits = rng.choice(np.array([-1.0, 1.0]), size=math.ceil(steps / per_bit))
    sequence = np.repeat(bits, per_bit)[:steps]
    values: list[float] = (level + amplitude * sequence).tolist()
    return values
